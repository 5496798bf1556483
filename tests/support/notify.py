"""A stand-in for systemd's notify socket, for tests of anything that calls sd_notify.

:class:`FakeNotifySocket` binds an AF_UNIX datagram socket (a path in a directory, or a
name in the abstract namespace) and collects every datagram on a background thread, each
stamped with ``time.monotonic()`` on arrival and the sender's pid (``SO_PASSCRED``), so a
test can ask what was sent, when, and by which process::

    with FakeNotifySocket(tmp_path) as fake:
        env = fake.environ(watchdog_sec=3.0)        # NOTIFY_SOCKET, WATCHDOG_USEC
        ...start the daemon with env...
        fake.wait_for("READY")
        fake.wait_for_count("WATCHDOG", 3)          # periodic pings...
        times = fake.times("WATCHDOG")              # ...their receive times, in order
        ...freeze the control loop...
        fake.expect_none("WATCHDOG", for_s=3.0)     # ...and they stop
        fake.wait_for("STOPPING", timeout_s=5)

The pytest fixture ``fake_notify`` (tests/io/conftest.py) gives one bound in ``tmp_path``.
"""

from __future__ import annotations

import os
import select
import socket
import struct
import threading
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

RECV_BYTES = 4096  # systemd's own limit (PIPE_BUF)
POLL_S = 0.05  # how often the reader thread looks at the stop flag
_UCRED = struct.Struct("3i")  # pid, uid, gid


@dataclass(frozen=True, slots=True)
class NotifyMessage:
    """One datagram: its fields in order, when it arrived (monotonic s) and who sent it."""

    t_s: float
    fields: dict[str, str]
    pid: int | None
    raw: bytes


class FakeNotifySocket:
    """Listens where ``NOTIFY_SOCKET`` points and records each message.

    ``directory`` given: the socket is ``directory/notify``; None: an abstract-namespace
    name (``@kerberos-test-...``). Use as a context manager, or call ``close()``.
    """

    def __init__(self, directory: str | Path | None = None) -> None:
        self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM | socket.SOCK_CLOEXEC)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_PASSCRED, 1)
        if directory is None:
            name = f"kerberos-test-{uuid.uuid4().hex}"
            self._sock.bind(b"\0" + name.encode())
            self.address = "@" + name
        else:
            path = Path(directory) / "notify"
            self._sock.bind(os.fsencode(path))
            self.address = str(path)
        self._lock = threading.Condition()
        self._messages: list[NotifyMessage] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, name="fake-notify", daemon=True)
        self._thread.start()

    def environ(self, watchdog_sec: float | None = None, watchdog_pid: int | None = None) -> dict[str, str]:
        """The variables systemd would set: ``NOTIFY_SOCKET`` and, if asked, the watchdog's."""
        env = {"NOTIFY_SOCKET": self.address}
        if watchdog_sec is not None:
            env["WATCHDOG_USEC"] = str(round(watchdog_sec * 1e6))
        if watchdog_pid is not None:
            env["WATCHDOG_PID"] = str(watchdog_pid)
        return env

    @property
    def messages(self) -> list[NotifyMessage]:
        """Every message received so far, oldest first (a copy)."""
        with self._lock:
            return list(self._messages)

    def with_key(self, key: str, value: str | None = None) -> list[NotifyMessage]:
        """The messages that assign ``key`` (to ``value``, if given)."""
        return [m for m in self.messages if key in m.fields and (value is None or m.fields[key] == value)]

    def times(self, key: str) -> list[float]:
        """Receive times (monotonic s) of the messages assigning ``key``."""
        return [m.t_s for m in self.with_key(key)]

    def wait_for(self, key: str, value: str | None = None, timeout_s: float = 5.0,
                 after_s: float | None = None) -> NotifyMessage:
        """The first message assigning ``key`` (=``value``) received after ``after_s``.

        Blocks up to ``timeout_s``; raises AssertionError, listing what did arrive, if none
        does. From asyncio code call it through ``asyncio.to_thread``.
        """
        def match() -> NotifyMessage | None:
            return next((m for m in self._messages if key in m.fields
                         and (value is None or m.fields[key] == value)
                         and (after_s is None or m.t_s > after_s)), None)

        with self._lock:
            if self._lock.wait_for(lambda: match() is not None or self._stop.is_set(), timeout_s):
                found = match()
                if found is not None:
                    return found
            seen = [m.fields for m in self._messages]
        want = key if value is None else f"{key}={value}"
        raise AssertionError(f"no {want} on {self.address} within {timeout_s} s; received {seen}")

    def wait_for_count(self, key: str, count: int, timeout_s: float = 5.0) -> list[NotifyMessage]:
        """Block until ``count`` messages assigning ``key`` have arrived; returns them.

        Raises AssertionError, saying how many did arrive, after ``timeout_s``.
        """
        def found() -> list[NotifyMessage]:
            return [m for m in self._messages if key in m.fields]

        with self._lock:
            self._lock.wait_for(lambda: len(found()) >= count or self._stop.is_set(), timeout_s)
            got = found()
        if len(got) < count:
            raise AssertionError(f"{len(got)} of {count} {key} messages on {self.address} within {timeout_s} s")
        return got

    def expect_none(self, key: str, for_s: float) -> None:
        """Wait ``for_s`` and raise AssertionError if a message assigning ``key`` arrives meanwhile.

        For "the pings stop": freeze the loop, then ``expect_none("WATCHDOG", 2 * period)``.
        """
        start = time.monotonic()
        with self._lock:
            self._lock.wait_for(lambda: any(key in m.fields and m.t_s > start for m in self._messages), for_s)
        late = [m for m in self.with_key(key) if m.t_s > start]
        if late:
            raise AssertionError(f"{key} arrived {late[0].t_s - start:.3f} s into a {for_s} s silence")

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self._sock.close()
        if not self.address.startswith("@"):
            Path(self.address).unlink(missing_ok=True)

    def __enter__(self) -> FakeNotifySocket:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _read(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self._sock], [], [], POLL_S)
            if not ready:
                continue
            data, ancdata, _, _ = self._sock.recvmsg(RECV_BYTES, socket.CMSG_SPACE(_UCRED.size))
            msg = NotifyMessage(time.monotonic(), _fields(data), _sender_pid(ancdata), data)
            with self._lock:
                self._messages.append(msg)
                self._lock.notify_all()
        with self._lock:
            self._lock.notify_all()


def _fields(data: bytes) -> dict[str, str]:
    """``KEY=VALUE`` lines as a dict (a line without ``=`` maps to '')."""
    out = {}
    for line in data.decode(errors="replace").split("\n"):
        if line:
            key, _, value = line.partition("=")
            out[key] = value
    return out


def _sender_pid(ancdata) -> int | None:
    for level, kind, payload in ancdata:
        if level == socket.SOL_SOCKET and kind == socket.SCM_CREDENTIALS and len(payload) >= _UCRED.size:
            return _UCRED.unpack(payload[:_UCRED.size])[0]
    return None
