"""The bus: typed msgpack messages over an eclipse-zenoh session, bridged into asyncio.

zenoh-python is not async and calls subscriber callbacks on its own threads. A callback
here only copies the payload out and hands it to the event loop with
``call_soon_threadsafe``: it never blocks, never decodes, never calls zenoh. Decoding and
validation happen on the loop, where bad payloads are counted and dropped.

Sessions are always closed (zenoh-python hangs at exit otherwise); ``Bus`` is an async
context manager and closing undeclares every subscriber first. Multicast scouting is off
unless configured: peers find each other through ``listen``/``connect`` endpoints.
"""

from __future__ import annotations

import asyncio
import json
import logging
from collections import deque
from dataclasses import dataclass

import zenoh

from kerberos.io import codec, keys

log = logging.getLogger(__name__)

_PRIORITY = {
    "real_time": zenoh.Priority.REAL_TIME,
    "interactive_high": zenoh.Priority.INTERACTIVE_HIGH,
    "data_high": zenoh.Priority.DATA_HIGH,
    "data": zenoh.Priority.DATA,
    "data_low": zenoh.Priority.DATA_LOW,
    "background": zenoh.Priority.BACKGROUND,
}


@dataclass(frozen=True, slots=True)
class BusConfig:
    """How this process joins the zenoh network."""

    robot: str = "kerberos"
    mode: str = "peer"
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    multicast_scouting: bool = False
    user: str = ""  # zenoh usrpwd credentials; empty: no authentication
    password: str = ""

    def __post_init__(self) -> None:
        if self.mode not in ("peer", "client", "router"):
            raise ValueError(f"bus.mode must be peer, client or router, got {self.mode!r}")
        for ep in (*self.listen, *self.connect):
            if "/" not in ep:
                raise ValueError(f"bus endpoint {ep!r} is not zenoh endpoint syntax (e.g. tcp/127.0.0.1:7447)")

    def zenoh_config(self) -> zenoh.Config:
        c = zenoh.Config()
        c.insert_json5("mode", json.dumps(self.mode))
        c.insert_json5("scouting/multicast/enabled", json.dumps(self.multicast_scouting))
        c.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
        c.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
        if self.user:
            c.insert_json5("transport/auth/usrpwd/user", json.dumps(self.user))
            c.insert_json5("transport/auth/usrpwd/password", json.dumps(self.password))
        return c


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
                log.warning("inbox full: command on %s dropped", key)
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


class Bus:
    """One zenoh session of this process, shared by its actors."""

    def __init__(self, cfg: BusConfig) -> None:
        self.cfg = cfg
        self.robot = cfg.robot
        self._session: zenoh.Session | None = None
        self._subs: list = []
        self._pubs: dict[str, zenoh.Publisher] = {}
        self._loop: asyncio.AbstractEventLoop | None = None
        self.counters = Counters()

    async def __aenter__(self) -> "Bus":
        self.open()
        return self

    async def __aexit__(self, *exc) -> None:
        self.close()

    def open(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._session = zenoh.open(self.cfg.zenoh_config())

    def close(self) -> None:
        """Undeclare everything and close the session; safe to call twice."""
        if self._session is None:
            return
        for sub in self._subs:
            try:
                sub.undeclare()
            except zenoh.ZError:
                pass
        self._subs.clear()
        self._pubs.clear()
        self._session.close()
        self._session = None

    @property
    def session(self) -> zenoh.Session:
        if self._session is None:
            raise RuntimeError("bus is not open")
        return self._session

    def publish(self, topic: str, msg, **parts: str) -> None:
        """Encode and publish ``msg`` on the concrete key of ``topic``."""
        k = keys.key(topic, self.robot, **parts)
        pub = self._pubs.get(k)
        if pub is None:
            t = keys.TOPICS[topic]
            cc = zenoh.CongestionControl.BLOCK if t.kind == "command" else zenoh.CongestionControl.DROP
            pub = self.session.declare_publisher(k, priority=_PRIORITY[t.priority],
                                                 congestion_control=cc, express=True)
            self._pubs[k] = pub
        if not isinstance(msg, keys.TOPICS[topic].type):
            raise TypeError(f"{topic} carries {keys.TOPICS[topic].type.__name__}, not {type(msg).__name__}")
        pub.put(codec.encode(msg))
        self.counters.published += 1

    def subscribe(self, topic: str, inbox: Inbox, **parts: str):
        """Deliver decoded ``topic`` messages (wildcards for missing parts) into ``inbox``.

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

        sub = self.session.declare_subscriber(keys.subscription(topic, self.robot, **parts), on_sample)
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
                log.warning("dropped bad payload on %s: %s", key, exc)
                return
            inbox.counters.received += 1
            inbox.push(t, key, msg)

        return deliver

    def subscribe_raw(self, key_expr: str, on_sample) -> None:
        """A raw zenoh subscription kept until close (for services such as the sim clock)."""
        self._subs.append(self.session.declare_subscriber(key_expr, on_sample))

    def put_raw(self, key_expr: str, payload: bytes) -> None:
        """Publish raw bytes (tests and tools that inject traffic)."""
        self.session.put(key_expr, payload)
