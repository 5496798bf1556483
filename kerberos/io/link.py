"""How a process joins the zenoh network: endpoints, the lossy link's two sides, authentication.

``BusConfig`` is the ``[bus]`` section. Its ``zenoh_config()`` is the one place a zenoh
configuration is written:

- **Two links to every peer across the wireless**: each TCP endpoint gets a UDP companion on
  the same address (``udp_companions``): reliable traffic (declarations, liveliness, health)
  takes the TCP link (``?rel=1``), best-effort traffic (the coach's topics, ``lossy`` in the
  key table) the UDP link (``?rel=0``), so a lost packet delays nothing behind it. Both sides
  allow several links per session (``max_links``). Connection attempts are retried fast
  (``connect_retry_ms``) and give up a handshake quickly (``open_timeout_ms``), so a session
  opened while the link loses packets gets through; a short lease (``lease_ms``) ends a session
  over a dead link while it is dead, and keep-alives three times zenoh's rate
  (``keep_alives_per_lease``) keep a quiet UDP link from dying of the loss alone.
  docs/network.md has the measurements.
- **Authentication**: ``user``/``password`` (or ``password_file``) are this session's
  credentials; ``users_file`` (lines ``user:password``) makes its listeners refuse any session
  without valid ones; ``acl`` installs the access rules of ``kerberos.io.acl``.
"""

from __future__ import annotations

import json
import socket
from dataclasses import dataclass, replace
from pathlib import Path

import zenoh

from kerberos.errors import UserError
from kerberos.io import acl as acl_mod
from kerberos.io import keys

LINK_PROTOCOLS = ("tcp", "udp", "tls", "quic", "ws", "unixsock-stream", "unixpipe", "serial", "vsock")


def free_tcp_endpoint() -> str:
    """A loopback TCP endpoint on a port the kernel says is free now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def check_endpoint(ep: str) -> None:
    """Raise ValueError unless ``ep`` is zenoh endpoint syntax: ``proto/address[?params]``."""
    proto, sep, address = ep.partition("/")
    if not sep or proto not in LINK_PROTOCOLS or not address.split("?")[0].split("#")[0]:
        raise ValueError(f"bus endpoint {ep!r} is not a zenoh endpoint: use PROTO/ADDRESS with PROTO one of "
                         f"{', '.join(LINK_PROTOCOLS)} (e.g. tcp/127.0.0.1:7447)")


def with_udp_companions(endpoints: tuple[str, ...], tag: bool, udp_only: bool = False) -> list[str]:
    """Each plain ``tcp/ADDR`` also as ``udp/ADDR``; with ``tag``, marked reliable and best effort;
    with ``udp_only``, as ``udp/ADDR`` alone."""
    out = []
    for ep in endpoints:
        proto, _, address = ep.partition("/")
        if proto != "tcp" or "?" in address or "#" in address:
            out.append(ep)
        elif udp_only:
            out.append(f"udp/{address}")
        else:
            out += [f"tcp/{address}?rel=1", f"udp/{address}?rel=0"] if tag else [ep, f"udp/{address}"]
    return out


@dataclass(frozen=True, slots=True)
class BusConfig:
    """How this process joins the zenoh network (the ``[bus]`` section)."""

    robot: str = "kerberos"
    mode: str = "peer"
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    multicast_scouting: bool = False
    user: str = ""  # this session's zenoh usrpwd credentials; empty: none
    password: str = ""
    password_file: str = ""  # or read the password from this file (kept out of configs)
    users_file: str = ""  # "user:password" lines: listeners then refuse sessions without them
    acl: bool = False  # install the access rules of kerberos.io.acl (with users_file)
    open: bool = False  # serve without authentication (for generic zenoh tools): anyone may command
    udp_companions: bool = True  # every TCP endpoint gets a UDP side for best-effort traffic
    # Connect to each TCP endpoint's UDP side alone (with udp_companions). Tried for the coach
    # and not kept: no view ever waited behind TCP, but the robot's declarations went best
    # effort, and in a CI run a coach joining during loss was deaf for 14 s (docs/network.md).
    connect_udp_only: bool = False
    start_over_if_unheard: bool = False  # redeclare, then start over, a session opened over UDP that hears nothing (kerberos.io.bus)
    # A side that may start over (the coach) opens this many sessions at once and keeps the first
    # to hear a peer (kerberos.io.bus): under 30 % loss one session's first view came after 5 s
    # for 8 of 130 coaches (its handshakes losing packets again and again), the first of three's
    # for none of 130 (docs/network.md).
    join_race: int = 3
    max_links: int = 4
    # A peer silent this long is gone. Short, so a blackout of seconds (wavelan "often drops
    # down to zero", 2.3.3) ends both sides' sessions while it lasts and the link is made anew
    # the moment it is back. With zenoh's 10 s, a 10 s blackout sat on the edge: mostly the
    # session lived through it, but in 2 of 6 runs the coach heard nothing for the 6 s after it.
    lease_ms: int = 3_000
    # Keep-alives a link sends per lease when it has nothing else to send. zenoh's 4 (one every
    # 750 ms here) let a UDP link that carries little else die under 30 % loss (four in a row
    # lost, 0.8 %: 1-7 times a minute, measured), and the views then went over TCP and waited
    # behind its retransmissions (a clean-clone CI run: 17 views at once, 1.08 s old). 12 in a
    # row lost: 5e-7 (never in 9 minutes).
    keep_alives_per_lease: int = 12
    connect_retry_ms: int = 50  # the first retry of a connection; doubling up to ...
    connect_retry_max_ms: int = 250
    open_timeout_ms: int = 500  # a handshake not done by then is tried again (250 joined faster under loss; see docs/network.md)

    def __post_init__(self) -> None:
        if not keys.NAME_RE.match(self.robot):
            raise ValueError(f"bus.robot {self.robot!r} must be lower_snake_case (it is part of every key)")
        if self.mode not in ("peer", "client", "router"):
            raise ValueError(f"bus.mode must be peer, client or router, got {self.mode!r}")
        for ep in (*self.listen, *self.connect):
            check_endpoint(ep)
        if not 1 <= self.join_race <= 4:
            raise ValueError(f"bus.join_race must be 1 to 4 sessions, got {self.join_race}")
        if self.connect_udp_only and not self.udp_companions:
            raise ValueError("bus.connect_udp_only needs bus.udp_companions: the UDP side is the TCP endpoint's companion")
        if self.keep_alives_per_lease < 1:
            raise ValueError(f"bus.keep_alives_per_lease must be at least 1, got {self.keep_alives_per_lease}")
        if self.acl and not self.users_file:
            raise ValueError("bus.acl needs bus.users_file: access rules go by authenticated user names")
        if self.acl and self.connect:
            # zenoh's usrpwd authenticates the side that connects, never the one it connects to:
            # here a team router would match no user, and every message through it be denied
            raise ValueError("bus.acl with bus.connect: the router this connects to cannot authenticate to it, "
                             "so all its traffic would be denied; the router's own access rules hold (acl = false)")

    def secret(self) -> str:
        """This session's password, read from ``password_file`` when one is named: a file with
        the password alone, or a users file (``user:password`` lines) with a line for ``user``."""
        if not self.password_file:
            return self.password
        try:
            text = Path(self.password_file).expanduser().read_text().strip()
        except OSError as exc:
            raise UserError(f"bus.password_file {self.password_file}: {exc.strerror or exc}") from None
        if ":" not in text:
            return text
        for line in text.splitlines():
            user, _, password = line.strip().partition(":")
            if user == self.user and password:
                return password
        raise UserError(f"bus.password_file {self.password_file}: no line for user {self.user!r}")

    def for_child(self, endpoint: str) -> "BusConfig":
        """A session of this robot that joins ``endpoint``, this session's router, only: with this
        session's credentials where the router authenticates (it has a users file), without else."""
        creds = {} if self.users_file else {"user": "", "password": "", "password_file": ""}
        return replace(self, mode="client", listen=(), connect=(endpoint,), users_file="", acl=False,
                       udp_companions=False, **creds)

    def zenoh_config(self) -> zenoh.Config:
        c = zenoh.Config()
        put = lambda k, v: c.insert_json5(k, json.dumps(v))  # noqa: E731
        put("mode", self.mode)
        put("transport/shared_memory/enabled", False)  # frames travel in our rings; zenoh's would leave files
        put("scouting/multicast/enabled", self.multicast_scouting)
        put("listen/endpoints", with_udp_companions(self.listen, False) if self.udp_companions else list(self.listen))
        put("connect/endpoints", with_udp_companions(self.connect, True, self.connect_udp_only)
                                 if self.udp_companions else list(self.connect))
        put("connect/retry", {"period_init_ms": self.connect_retry_ms, "period_max_ms": self.connect_retry_max_ms,
                              "period_increase_factor": 2})
        put("transport/unicast/open_timeout", self.open_timeout_ms)
        put("transport/unicast/max_links", self.max_links)
        put("transport/link/tx/lease", self.lease_ms)
        put("transport/link/tx/keep_alive", self.keep_alives_per_lease)
        if self.user:
            put("transport/auth/usrpwd/user", self.user)
            put("transport/auth/usrpwd/password", self.secret())
        if self.users_file:
            if not Path(self.users_file).expanduser().is_file():
                raise UserError(f"bus.users_file {self.users_file}: no such file")
            put("transport/auth/usrpwd/dictionary_file", str(Path(self.users_file).expanduser()))
        if self.acl:
            put("access_control", acl_mod.rules())
        return c
