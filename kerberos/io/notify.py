"""The sd_notify protocol: tell systemd how the daemon is, over ``$NOTIFY_SOCKET``.

systemd (``Type=notify``) hands the service the address of a datagram socket in
``NOTIFY_SOCKET``: a file system path, or ``@name`` for the abstract namespace. Every
datagram is newline-separated ``KEY=VALUE`` assignments: ``READY=1`` once the service is
up, ``WATCHDOG=1`` to keep the watchdog fed, ``STATUS=...`` for ``systemctl status``,
``STOPPING=1`` when shutting down. ``WATCHDOG_USEC`` (and ``WATCHDOG_PID``, the process
meant to ping) say whether a watchdog is armed. This is the protocol of
``sd_notify(3)``/``sd_watchdog_enabled(3)``, without libsystemd.

Outside systemd (``NOTIFY_SOCKET`` unset) every call is a no-op returning False.

Error handling
--------------
Nothing here raises on a failed send: the socket is non-blocking (a busy service manager
never stalls the event loop), and an error (no listener, full queue, an address of a
kind we do not speak) is counted in ``send_errors``, kept in ``last_error`` and logged
once. A missed ``WATCHDOG=1`` is what the watchdog exists to notice, so there is no retry.
"""

from __future__ import annotations

import logging
import os
import socket
from collections.abc import Mapping

log = logging.getLogger(__name__)

# Variables systemd sets for the main process; a child process started by the daemon
# should not inherit them (with NotifyAccess=main systemd ignores, and logs, its messages).
NOTIFY_ENV = ("NOTIFY_SOCKET", "WATCHDOG_USEC", "WATCHDOG_PID")
# systemd reads at most PIPE_BUF (4096) bytes per datagram; a status line is kept far below.
STATUS_MAX_BYTES = 1024


class Notifier:
    """An sd_notify client for one process; build it with :meth:`from_environ`.

    ``address`` is the ``NOTIFY_SOCKET`` value (None: not under systemd, all calls are
    no-ops). ``watchdog_usec`` is ``WATCHDOG_USEC``; ``watchdog_pid`` is ``WATCHDOG_PID``,
    and when given the watchdog is ours only if it equals ``pid`` (default: our pid).
    """

    def __init__(self, address: str | None, watchdog_usec: str | None = None,
                 watchdog_pid: str | None = None, pid: int | None = None) -> None:
        self.address = address or None
        self.sent = 0
        self.send_errors = 0
        self.last_error: str | None = None
        self._watchdog_s = _watchdog_period(watchdog_usec, watchdog_pid, os.getpid() if pid is None else pid)
        self._sock: socket.socket | None = None

    @classmethod
    def from_environ(cls, environ: Mapping[str, str] | None = None) -> Notifier:
        """The notifier systemd set up for this process (``os.environ`` by default)."""
        env = os.environ if environ is None else environ
        return cls(env.get("NOTIFY_SOCKET"), env.get("WATCHDOG_USEC"), env.get("WATCHDOG_PID"))

    @property
    def enabled(self) -> bool:
        """True when running under a service manager that listens for notifications."""
        return self.address is not None

    def watchdog_period_s(self) -> float | None:
        """How often to send ``WATCHDOG=1``: half of ``WatchdogSec=``; None if no watchdog is ours."""
        return self._watchdog_s if self.enabled else None

    def ready(self, status: str | None = None) -> bool:
        """``READY=1``: start-up is complete (with an optional status line)."""
        return self.notify("READY=1", *_status_field(status))

    def watchdog(self) -> bool:
        """``WATCHDOG=1``: the service is alive; systemd restarts it if these stop."""
        return self.notify("WATCHDOG=1")

    def status(self, text: str) -> bool:
        """``STATUS=text``: one line shown by ``systemctl status``."""
        return self.notify(*_status_field(text))

    def stopping(self, status: str | None = None) -> bool:
        """``STOPPING=1``: shutdown has begun."""
        return self.notify("STOPPING=1", *_status_field(status))

    def notify(self, *assignments: str) -> bool:
        """Send ``KEY=VALUE`` assignments in one datagram; True if it was sent."""
        if self.address is None or not assignments:
            return False
        try:
            self._socket().sendto("\n".join(assignments).encode(), _sockaddr(self.address))
        except (OSError, ValueError) as exc:  # ValueError: an address we cannot use
            self._failed(exc)
            return False
        self.sent += 1
        return True

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def __enter__(self) -> Notifier:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _socket(self) -> socket.socket:
        if self._sock is None:
            self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM | socket.SOCK_CLOEXEC)
            self._sock.setblocking(False)
        return self._sock

    def _failed(self, exc: Exception) -> None:
        if self.send_errors == 0:
            log.warning("sd_notify to %s failed: %s (further failures are only counted)", self.address, exc)
        self.send_errors += 1
        self.last_error = f"{type(exc).__name__}: {exc}"


def without_notify_env(environ: Mapping[str, str]) -> dict[str, str]:
    """``environ`` minus systemd's notify variables: the environment for a child process."""
    return {k: v for k, v in environ.items() if k not in NOTIFY_ENV}


def _sockaddr(address: str) -> bytes:
    """``/path`` or ``@abstract`` as an AF_UNIX address; ValueError for anything else."""
    if address.startswith("/"):
        return os.fsencode(address)
    if address.startswith("@") and len(address) > 1:
        return b"\0" + os.fsencode(address[1:])
    raise ValueError(f"unsupported NOTIFY_SOCKET address {address!r} (expected /path or @name)")


def _status_field(text: str | None) -> tuple[str, ...]:
    """``STATUS=`` with the text on one line and at most STATUS_MAX_BYTES long."""
    if text is None:
        return ()
    line = " ".join(text.split())
    data = line.encode()[:STATUS_MAX_BYTES].decode(errors="ignore")
    return (f"STATUS={data}",)


def _watchdog_period(usec: str | None, pid: str | None, our_pid: int) -> float | None:
    """Half the watchdog timeout in seconds, as sd_watchdog_enabled(3) reads the variables."""
    if not usec:
        return None
    try:
        timeout_us = int(usec)
        if pid and int(pid) != our_pid:
            return None  # armed for another process (e.g. our parent)
    except ValueError:
        log.warning("ignoring malformed WATCHDOG_USEC=%r / WATCHDOG_PID=%r", usec, pid)
        return None
    return timeout_us / 2e6 if timeout_us > 0 else None
