"""The bus: typed msgpack messages over an eclipse-zenoh session, bridged into asyncio.

zenoh-python is not async and calls subscriber callbacks on its own threads. A callback
here only copies the payload out and hands it to the event loop with
``call_soon_threadsafe``: it never blocks, never decodes, never calls zenoh. Decoding and
validation happen on the loop, where bad payloads are counted and dropped.

Sessions are always closed (zenoh-python hangs at exit otherwise); ``Bus`` is an async
context manager and closing undeclares every subscriber first. Multicast scouting is off
unless configured: peers find each other through ``listen``/``connect`` endpoints.

A session that connects with UDP companions (``kerberos.io.link``) may open its transport on
the UDP link when, under loss, that handshake wins the race with TCP's. What zenoh sends on a
new transport (each side's interest in the other's declarations, and the declarations) then
goes best effort and may be lost for good: the peer would never send what we subscribed to,
nor we what it did (seen: a coach started during 30% loss heard nothing in 3-4 of 10 tries).
Two cures, measured in docs/network.md:

- a side that may start over (``reopen_lossy_first``: the coach, a watcher) closes such a
  session at once and opens a new one, up to ``REOPEN_TRIES`` times, its subscriptions and
  liveliness tokens declared again on the new one;
- a side that must not (the robot), or one out of tries, declares its subscriptions again
  when a reliable link joins (``redeclarations`` counts it): undeclared and declared anew, as
  zenoh sends nothing for a second subscriber on a key the session already has.
"""

from __future__ import annotations

import asyncio
import logging
import os
from collections import deque
from dataclasses import dataclass

import zenoh

from kerberos.errors import UserError
from kerberos.io import codec, keys
from kerberos.io.link import BusConfig, check_endpoint, free_tcp_endpoint  # noqa: F401 (the bus's config)
from kerberos.io.ratelog import RateLimitedLog

log = logging.getLogger(__name__)
_rlog = RateLimitedLog(log)

_PRIORITY = {
    "real_time": zenoh.Priority.REAL_TIME,
    "interactive_high": zenoh.Priority.INTERACTIVE_HIGH,
    "data_high": zenoh.Priority.DATA_HIGH,
    "data": zenoh.Priority.DATA,
    "data_low": zenoh.Priority.DATA_LOW,
    "background": zenoh.Priority.BACKGROUND,
}


class BusError(UserError):
    """The bus cannot be opened as configured (a port in use, an endpoint zenoh refuses)."""


@dataclass
class Counters:
    received: int = 0
    dropped_bad: int = 0
    dropped_overflow: int = 0
    published: int = 0


class Inbox:
    """Messages for one actor in arrival order, with a policy per topic.

    Sensor topics keep only the newest ``depth`` samples: an older one is dropped (and
    counted) when a newer one arrives. Command topics keep every message in order up to
    ``depth``; a command arriving at a full inbox is dropped and counted, never silently.
    """

    def __init__(self) -> None:
        self._items: deque[list] = deque()  # [alive, topic, key, msg]
        self._per_topic: dict[str, deque[list]] = {}
        self._event = asyncio.Event()
        self.counters = Counters()

    def push(self, topic: keys.Topic, key: str, msg) -> None:
        q = self._per_topic.setdefault(topic.name, deque())
        if len(q) >= topic.depth:
            self.counters.dropped_overflow += 1
            if topic.kind == "command":
                _rlog.warning(f"full:{key}", "inbox full: command on %s dropped", key)
                return
            q.popleft()[0] = False  # newest wins for sensors
        item = [True, topic.name, key, msg]
        q.append(item)
        self._items.append(item)
        self._event.set()

    async def get(self) -> tuple[str, str, object]:
        while True:
            while self._items:
                alive, topic, key, msg = item = self._items.popleft()
                if alive:
                    self._per_topic[topic].remove(item)
                    return topic, key, msg
            self._event.clear()
            await self._event.wait()

    def __len__(self) -> int:
        return sum(len(q) for q in self._per_topic.values())

    def clear(self) -> int:
        """Drop everything waiting (stale after a device came back); returns how many."""
        n = len(self)
        self._items.clear()
        self._per_topic.clear()
        self.counters.dropped_overflow += n
        return n


class _Subscription:
    """One subscription of the bus: what it is, so it can be declared again."""

    __slots__ = ("key_expr", "on_sample", "liveliness", "zsub")

    def __init__(self, key_expr: str, on_sample, liveliness: bool) -> None:
        self.key_expr, self.on_sample, self.liveliness, self.zsub = key_expr, on_sample, liveliness, None

    def declare(self, session: zenoh.Session) -> None:
        # the old one goes first: zenoh sends nothing for a second subscriber on the same key
        # of a session, nor for the first one leaving while the second remains
        self.undeclare()
        if self.liveliness:
            self.zsub = session.liveliness().declare_subscriber(self.key_expr, self.on_sample, history=True)
        else:
            self.zsub = session.declare_subscriber(self.key_expr, self.on_sample)

    def undeclare(self) -> None:
        if self.zsub is not None:
            self.zsub.undeclare()
            self.zsub = None


class _Token:
    """A liveliness token of the bus, kept so it can be declared again on a new session."""

    __slots__ = ("key_expr", "ztoken")

    def __init__(self, key_expr: str) -> None:
        self.key_expr, self.ztoken = key_expr, None

    def declare(self, session: zenoh.Session) -> None:
        self.undeclare()
        self.ztoken = session.liveliness().declare_token(self.key_expr)

    def undeclare(self) -> None:
        if self.ztoken is not None:
            self.ztoken.undeclare()
            self.ztoken = None


REOPEN_TRIES = 5  # sessions opened over UDP started over, then the reliable link's redeclaration


class Bus:
    """One zenoh session of this process, shared by its actors."""

    def __init__(self, cfg: BusConfig) -> None:
        self.cfg = cfg
        self.robot = cfg.robot
        self._session: zenoh.Session | None = None
        self._subs: list[_Subscription] = []
        self._links = None  # the link events listener, for sessions with a lossy side
        self.redeclarations = 0
        self.reopens = 0  # sessions started over because their transport opened over UDP
        self._seen_zids: set = set()  # peers whose transport's first link we have seen
        self._tokens: list[_Token] = []
        self._pubs: dict[str, zenoh.Publisher] = {}
        self._loop: asyncio.AbstractEventLoop | None = None
        self.counters = Counters()

    async def __aenter__(self) -> "Bus":
        self.open()
        return self

    async def __aexit__(self, *exc) -> None:
        self.close()

    def open(self) -> None:
        """Open the session. Raises BusError (a UserError) naming the endpoint zenoh refused."""
        self._loop = asyncio.get_running_loop()
        if os.environ.get("RUST_LOG"):  # zenoh's own log, to stderr, only when asked for
            zenoh.init_log_from_env_or("error")
        self._open_session()

    def _open_session(self) -> None:
        try:
            self._session = zenoh.open(self.cfg.zenoh_config())
        except zenoh.ZError as exc:
            raise BusError(_bus_error_text(str(exc), self.cfg)) from None
        self._seen_zids = set()
        if self.cfg.udp_companions and (self.cfg.connect or self.cfg.listen):  # either end may see it
            self._links = self._session.info.declare_link_events_listener(self._on_link_event, history=True)

    def _on_link_event(self, event) -> None:  # zenoh thread
        link = event.link
        log.info("link %s: %s -> %s (%s)", "up" if event.kind == zenoh.SampleKind.PUT else "down",
                 link.src, link.dst, link.reliability)
        if event.kind != zenoh.SampleKind.PUT:
            return
        first = link.zid not in self._seen_zids
        self._seen_zids.add(link.zid)
        if link.reliability != zenoh.Reliability.RELIABLE:
            if first and self.cfg.reopen_lossy_first and self.reopens < REOPEN_TRIES:
                self._loop.call_soon_threadsafe(self._reopen, self._session)
            return
        session = self._session
        if session is None:
            return
        try:
            lossy_first = any(other.zid == link.zid and other.reliability == zenoh.Reliability.BEST_EFFORT
                              for other in session.info.links())
            if lossy_first:
                self._loop.call_soon_threadsafe(self._redeclare, session)
        except (RuntimeError, zenoh.ZError):
            pass  # closing

    def _redeclare(self, session) -> None:
        if self._session is not session or session is None:
            return  # closed, or started over since
        for sub in self._subs:
            sub.declare(self._session)
        self.redeclarations += 1
        log.info("a reliable link joined a transport opened over UDP: %d subscriptions declared again",
                 len(self._subs))

    def _reopen(self, session) -> None:
        """Start over on a new session (its transport opened over UDP); everything declared again."""
        if self._session is not session or session is None:
            return  # closed, or started over already
        self.reopens += 1
        log.info("the link opened over UDP, where its declarations may be lost: session started over (%d of %d)",
                 self.reopens, REOPEN_TRIES)
        self.start_over()

    def start_over(self) -> None:
        """Close the session and open a new one, every subscription and token declared again.

        For a side that may (the coach): its transports, links and declarations all new.
        """
        if self._session is None:
            return
        self._close_session()
        self._open_session()
        for decl in (*self._subs, *self._tokens):
            decl.declare(self._session)

    def _close_session(self) -> None:
        for decl in (*self._subs, *self._tokens, *((self._links,) if self._links is not None else ())):
            try:
                decl.undeclare()
            except zenoh.ZError:
                pass
        self._links = None
        self._pubs.clear()
        self._session.close()
        self._session = None

    def close(self) -> None:
        """Undeclare everything and close the session; safe to call twice."""
        if self._session is None:
            return
        self._close_session()
        self._subs.clear()
        self._tokens.clear()

    @property
    def session(self) -> zenoh.Session:
        if self._session is None:
            raise RuntimeError("bus is not open")
        return self._session

    def publish(self, topic: str, msg, robot: str | None = None, **parts: str) -> None:
        """Encode and publish ``msg`` on the concrete key of ``topic`` (of this robot, or ``robot``)."""
        k = keys.key(topic, robot or self.robot, **parts)
        pub = self._pubs.get(k) or self._publisher(topic, k)
        if not isinstance(msg, keys.TOPICS[topic].type):
            raise TypeError(f"{topic} carries {keys.TOPICS[topic].type.__name__}, not {type(msg).__name__}")
        pub.put(codec.encode(msg))
        self.counters.published += 1

    def _publisher(self, topic: str, k: str):
        t = keys.TOPICS[topic]
        block = t.kind == "command" and not t.lossy  # a lossy link must never hold the sender
        pub = self.session.declare_publisher(
            k, priority=_PRIORITY[t.priority], express=True,
            congestion_control=zenoh.CongestionControl.BLOCK if block else zenoh.CongestionControl.DROP,
            reliability=zenoh.Reliability.BEST_EFFORT if t.lossy else zenoh.Reliability.RELIABLE)
        self._pubs[k] = pub
        return pub

    def has_subscribers(self, topic: str, robot: str | None = None, **parts: str) -> bool:
        """Does anyone listen on ``topic`` now (zenoh's matching status)? To send only when asked."""
        k = keys.key(topic, robot or self.robot, **parts)
        return (self._pubs.get(k) or self._publisher(topic, k)).matching_status.matching

    def subscribe(self, topic: str, inbox: Inbox, robot: str | None = None, **parts: str):
        """Deliver decoded ``topic`` messages (wildcards for missing parts) into ``inbox``.

        ``robot``: this bus's robot by default; ``keys.ANY_ROBOT`` hears every robot.
        Returns the subscriber, for ``unsubscribe``.
        """
        t = keys.TOPICS[topic]
        loop = self._loop
        deliver = self._deliverer(t, inbox)

        def on_sample(sample: zenoh.Sample) -> None:  # zenoh thread: copy out, hand over
            try:
                loop.call_soon_threadsafe(deliver, str(sample.key_expr), sample.payload.to_bytes())
            except RuntimeError:
                pass  # loop already closed during shutdown

        return self._subscribe(keys.subscription(topic, robot or self.robot, **parts), on_sample)

    def _subscribe(self, key_expr: str, on_sample, liveliness: bool = False) -> _Subscription:
        sub = _Subscription(key_expr, on_sample, liveliness)
        sub.declare(self.session)
        self._subs.append(sub)
        return sub

    def unsubscribe(self, sub) -> None:
        if sub in self._subs:
            self._subs.remove(sub)
            sub.undeclare()

    def _deliverer(self, t: keys.Topic, inbox: Inbox):
        def deliver(key: str, payload: bytes) -> None:
            self.counters.received += 1
            try:
                msg = codec.decode(t.type, payload)
            except codec.DecodeError as exc:
                self.counters.dropped_bad += 1
                inbox.counters.dropped_bad += 1
                _rlog.warning(f"bad:{key}", "dropped bad payload on %s: %s", key, exc)
                return
            inbox.counters.received += 1
            inbox.push(t, key, msg)

        return deliver

    def declare_alive(self, name: str):
        """A liveliness token ``kerberos/<robot>/alive/<name>``, gone with ``undeclare`` or the session."""
        token = _Token(keys.key("alive", self.robot, actor=name))
        token.declare(self.session)
        self._tokens.append(token)
        return token

    def undeclare(self, token) -> None:
        """Withdraw a liveliness token (no-op once the bus is closed)."""
        if token in self._tokens:
            self._tokens.remove(token)
            token.undeclare()

    def subscribe_alive(self, on_change) -> None:
        """``on_change(name, alive)`` on the loop for every token of this robot, current ones first."""
        loop = self._loop

        def on_sample(sample: zenoh.Sample) -> None:
            name = str(sample.key_expr).rsplit("/", 1)[-1]
            alive = sample.kind == zenoh.SampleKind.PUT
            try:
                loop.call_soon_threadsafe(on_change, name, alive)
            except RuntimeError:
                pass

        self._subscribe(keys.subscription("alive", self.robot), on_sample, liveliness=True)

    def subscribe_raw(self, key_expr: str, on_sample) -> None:
        """A raw zenoh subscription kept until close (for services such as the sim clock)."""
        self._subscribe(key_expr, on_sample)

    def put_raw(self, key_expr: str, payload: bytes) -> None:
        """Publish raw bytes (tests and tools that inject traffic)."""
        self.session.put(key_expr, payload)


def _bus_error_text(err: str, cfg: BusConfig) -> str:
    """zenoh's error as one line a user can act on (no source locations)."""
    first = err.split(" at /")[0].split(" at src/")[0].strip()
    if "Address already in use" in err:
        ep = next((e for e in cfg.listen if e.split("/", 1)[-1].split("?")[0] in err), ", ".join(cfg.listen))
        return f"bus: cannot listen on {ep}: address already in use"
    return f"bus: {first}"
