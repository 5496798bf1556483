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
new transport (the declarations) then goes best effort and may be lost: the peer would never
send what we subscribed to, nor we what it did. Cures, measured in docs/network.md:

- a side that listens for a stream (``start_over_if_unheard``: the coach) declares its
  subscriptions again every ``REDECLARE_S`` until a robot's sample arrives (what robots
  publish can reach it only from a peer), up to ``REDECLARE_TRIES`` times, and then starts
  its session over (``start_over``: a new session, everything declared on it again):
  redeclaring alone left 2 of 16 coaches deaf for good. Keeping the UDP transport is what makes a coach
  join fast under loss: starting over at once whenever UDP won (this module's first cure)
  threw away working transports, and a new TCP connect waits out SYN retransmissions (1 s,
  then 3 s): 16 coaches started during 30 % loss joined in median 2.9 s, max 8.6 s that way;
  1.3 s, max 3.4 s this way;
- a side that must not start over (the robot) declares its subscriptions again when a
  reliable link joins a transport that UDP alone carried (opened over UDP, or its TCP link
  closed under loss; ``redeclarations`` counts it): undeclared and declared anew, as zenoh
  sends nothing for a second subscriber on a key the session already has. Only then: a
  subscription redeclared loses what is published until the peer hears it again (seen: the
  first second of a coach's views on a busy machine, when every join redeclared).
"""

from __future__ import annotations

import asyncio
import logging
import os
import threading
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

    __slots__ = ("key_expr", "on_sample", "liveliness", "zsub", "from_peers", "heard", "session")

    def __init__(self, key_expr: str, on_sample, liveliness: bool, from_peers: bool = False) -> None:
        self.key_expr, self.on_sample, self.liveliness, self.zsub = key_expr, on_sample, liveliness, None
        self.from_peers = from_peers  # only a peer publishes it here: hearing it means a peer hears us
        self.heard = 0  # samples through the current session (counted on zenoh's thread)
        self.session = None

    def declare(self, session: zenoh.Session) -> None:
        # the old one goes first: zenoh sends nothing for a second subscriber on the same key
        # of a session, nor for the first one leaving while the second remains
        self.undeclare()
        if session is not self.session:
            self.session, self.heard = session, 0
        self.zsub = self.declare_on(session)

    def declare_on(self, session: zenoh.Session, on_peer=None):
        """The zenoh subscriber on ``session`` (this one's, or a spare's while a join races:
        ``on_peer()`` then hears of each sample of a peer); counted once it is this one's."""

        def on(sample, session=session) -> None:
            if self.session is session:
                self.heard += 1
            elif on_peer is not None and self.from_peers:
                on_peer()
            self.on_sample(sample)

        if self.liveliness:
            return session.liveliness().declare_subscriber(self.key_expr, on, history=True)
        return session.declare_subscriber(self.key_expr, on)

    def adopt(self, session: zenoh.Session, zsub) -> None:
        """Take a spare's subscriber as this one's (the spare session won the join)."""
        self.undeclare()
        self.session, self.zsub, self.heard = session, zsub, 1 if self.from_peers else 0

    def detach(self):
        """The zenoh subscriber of the current session, left declared (for ``Bus.start_over``)."""
        zsub, self.zsub = self.zsub, None
        return zsub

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

    def detach(self):
        ztoken, self.ztoken = self.ztoken, None
        return ztoken

    def undeclare(self) -> None:
        if self.ztoken is not None:
            self.ztoken.undeclare()
            self.ztoken = None


REDECLARE_S = 0.3  # a session opened over UDP that has heard nothing declares its subscriptions again this often
REDECLARE_TRIES = 6  # ... this many times; then it starts over (redeclaring does not cure every deaf session)
RACE_POLL_S = 0.05  # a racing join looks this often whether a session has heard a peer
RACE_MAX_S = 15.0  # ... and ends after this long with none heard (no robot up yet): the first session goes on alone
RACE_PREFER_UDP_S = 3.0  # ... waiting this long after the first heard for one that hears over UDP


def _undeclare_quietly(decls) -> None:
    """Undeclare each (None skipped): at shutdown or on a dead session zenoh may refuse."""
    for d in decls:
        if d is not None:
            try:
                d.undeclare()
            except zenoh.ZError:
                pass


def _has_best_effort_link(session: zenoh.Session) -> bool:
    try:
        return any(link.reliability == zenoh.Reliability.BEST_EFFORT for link in session.info.links())
    except zenoh.ZError:
        return False


class _Spare:
    """A session opened beside the bus's own to race it to a peer (``BusConfig.join_race``),
    with a subscriber for each of the bus's subscriptions; the first of them to hear a peer wins."""

    __slots__ = ("session", "zsubs", "heard")

    def __init__(self, session: zenoh.Session) -> None:
        self.session, self.zsubs, self.heard = session, {}, False

    def on_peer(self) -> None:  # zenoh thread
        self.heard = True

    def close(self) -> None:
        _undeclare_quietly(self.zsubs.values())
        self.zsubs.clear()
        self.session.close()


class Bus:
    """One zenoh session of this process, shared by its actors."""

    def __init__(self, cfg: BusConfig) -> None:
        self.cfg = cfg
        self.robot = cfg.robot
        self._session: zenoh.Session | None = None
        self._subs: list[_Subscription] = []
        self._links = None  # the link events listener, for sessions with a lossy side
        self.redeclarations = 0
        self.start_overs = 0  # sessions started over (nothing heard over UDP, or asked by the actor)
        self._links_of: dict = {}  # peer zid -> [reliable links, best-effort links] up now
        self._tokens: list[_Token] = []
        self._pubs: dict[str, zenoh.Publisher] = {}
        self._retiring = None  # (session, its declarations) kept after a start over until the new one hears
        self._spares: list[_Spare] = []  # sessions racing this one to the first peer (join_race)
        self._closers: list[threading.Thread] = []  # closing sessions that lost the race, joined by close()
        self.joined_by_spare = 0  # joins a spare session won (it became the bus's session)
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
        if self.cfg.start_over_if_unheard and self.cfg.connect and self.cfg.join_race > 1:
            self._race()

    def _race(self) -> None:
        """Open ``join_race - 1`` more sessions to race this one to the first peer.

        Under loss a session's join is slow when its own handshakes keep losing packets (a UDP
        one needs four datagrams through), and sessions lose theirs independently: measured
        under 30 % loss, one session's first view came after 5 s for 8 of 130 coaches, the first
        of three's for none (docs/network.md). Each session delivers from the start (duplicates
        are dropped by the views' sequence numbers); ``_watch_race`` picks the one kept.
        """
        config = self.cfg.zenoh_config()
        config.insert_json5("scouting/delay", "0")
        for _ in range(self.cfg.join_race - 1):
            try:
                self._spares.append(_Spare(zenoh.open(config)))
            except zenoh.ZError as exc:  # the first session opened with the same config: not expected
                log.warning("a racing session did not open: %s", _bus_error_text(str(exc), self.cfg))
                break
        if self._spares:
            self._loop.call_later(RACE_POLL_S, self._watch_race, self._session, self._loop.time())

    def _watch_race(self, session, since: float, heard_at: float | None = None) -> None:
        """The winner: the first session to hear a peer over a best-effort (UDP) link, or, when
        none has one ``RACE_PREFER_UDP_S`` after the first heard, the first that heard. A
        transport opened over TCP alone carries the views behind TCP's retransmissions (up to
        1 s old under 30 % loss) until its UDP side joins; meanwhile every session delivers."""
        if self._session is not session or not self._spares:
            return  # closed, started over, or ended
        now = self._loop.time()
        heard = ([None] if self._heard_from_peers() > 0 else []) + [sp for sp in self._spares if sp.heard]
        if heard:
            heard_at = now if heard_at is None else heard_at
            lossy = [h for h in heard if _has_best_effort_link(session if h is None else h.session)]
            if lossy or not self.cfg.udp_companions or now - heard_at >= RACE_PREFER_UDP_S:
                winner = (lossy or heard)[0]
                if winner is None:
                    self._end_race()
                else:
                    self._adopt(winner)
                return
        elif now - since >= RACE_MAX_S:
            self._end_race()
            return
        self._loop.call_later(RACE_POLL_S, self._watch_race, session, since, heard_at)

    def _end_race(self, closing: tuple = ()) -> None:
        """Close the racing sessions left (and ``closing``), off the loop."""
        spares, self._spares = self._spares, []
        self._close_off_loop([sp.close for sp in spares] + [s.close for s in closing])

    def _close_off_loop(self, closers: list) -> None:
        """Run ``closers`` in a thread of their own (joined by ``close``): zenoh's close of a
        session whose handshakes are under way took 0.5 s, and of one kept from a start over
        under loss once 10 s (then it raised, out of a loop callback), and the coach's loop
        must not wait."""
        if not closers:
            return

        def close_all() -> None:
            for close in closers:
                try:
                    close()
                except zenoh.ZError as exc:
                    log.info("a session closed off the loop: %s", exc)

        self._closers = [t for t in self._closers if t.is_alive()]
        t = threading.Thread(target=close_all, name="bus-close")
        t.start()
        self._closers.append(t)

    def _adopt(self, winner: _Spare) -> None:
        """The spare that heard a peer first becomes the bus's session; the others close."""
        self._spares.remove(winner)
        self.joined_by_spare += 1
        old = self._session
        self._drop_links()
        for tok in self._tokens:
            tok.undeclare()
        self._pubs.clear()
        self._session = winner.session
        for sub in self._subs:
            sub.adopt(winner.session, winner.zsubs.pop(sub))
        for tok in self._tokens:
            tok.declare(winner.session)
        # the winner's links as they are, not replayed as events: a replay would take its TCP
        # link for one joining a UDP-only transport and declare every subscription again,
        # and a redeclared subscription misses what comes before the robot hears it again
        self._links_of = {}
        for link in winner.session.info.links():
            self._count_link(link, 1)
        if self.cfg.udp_companions:
            self._links = winner.session.info.declare_link_events_listener(self._on_link_event, history=False)
        log.info("a racing session heard a peer first: it is the bus's session now")
        self._end_race(closing=(old,))

    def _open_session(self, again: bool = False) -> None:
        config = self.cfg.zenoh_config()
        if again:  # zenoh.open waits out its scouting delay (500 ms), on the loop: not when starting over
            config.insert_json5("scouting/delay", "0")
        try:
            self._session = zenoh.open(config)
        except zenoh.ZError as exc:
            raise BusError(_bus_error_text(str(exc), self.cfg)) from None
        self._links_of = {}
        if self.cfg.udp_companions and (self.cfg.connect or self.cfg.listen):  # either end may see it
            self._links = self._session.info.declare_link_events_listener(self._on_link_event, history=True)

    def _on_link_event(self, event) -> None:  # zenoh thread
        link = event.link
        up = event.kind == zenoh.SampleKind.PUT
        log.info("link %s: %s -> %s (%s)", "up" if up else "down", link.src, link.dst, link.reliability)
        reliable = link.reliability == zenoh.Reliability.RELIABLE
        first = link.zid not in self._links_of
        counts = self._links_of.get(link.zid, [0, 0])
        lossy_only = counts[0] == 0 and counts[1] > 0  # the transport has had only best-effort links
        self._count_link(link, 1 if up else -1)
        if not up:
            return
        session = self._session
        if not reliable:
            if first and self.cfg.start_over_if_unheard:
                self._loop.call_soon_threadsafe(self._until_heard, session, self._heard_from_peers(), 0)
        elif lossy_only:  # what was declared while only UDP carried the transport may be lost
            self._loop.call_soon_threadsafe(self._redeclare, session)

    def _count_link(self, link, step: int) -> None:
        """Links up now per peer: [reliable, best effort]."""
        counts = self._links_of.setdefault(link.zid, [0, 0])
        counts[0 if link.reliability == zenoh.Reliability.RELIABLE else 1] += step

    def _drop_links(self) -> None:
        """Stop hearing the current session's link events (before it is replaced or closed)."""
        _undeclare_quietly((self._links,))
        self._links = None

    def _redeclare(self, session) -> None:
        if self._session is not session or session is None:
            return  # closed, or started over since
        for sub in self._subs:
            sub.declare(self._session)
        self.redeclarations += 1
        log.info("a reliable link joined a transport opened over UDP: %d subscriptions declared again",
                 len(self._subs))

    def _heard_from_peers(self) -> int:
        """Samples of peers through the current session."""
        return sum(sub.heard for sub in self._subs if sub.from_peers)

    def _until_heard(self, session, heard: int, tries: int) -> None:
        """Declare the subscriptions again until a peer's sample arrives; then start over."""
        if self._session is not session or session is None or self._heard_from_peers() > heard:
            if tries > 1:
                log.info("heard over a transport opened over UDP after %d redeclarations", tries - 1)
            return
        if not any(sub.from_peers for sub in self._subs):
            return  # nothing to wait for
        if tries >= REDECLARE_TRIES and not self._spares:  # while a join races, the spares are the next try
            log.info("nothing heard over a transport opened over UDP in %.1f s: session started over",
                     tries * REDECLARE_S)
            self.start_over()
            return
        if tries:
            for sub in self._subs:
                sub.declare(session)
        self._loop.call_later(REDECLARE_S, self._until_heard, session, heard, tries + 1)

    def start_over(self) -> None:
        """Open a new session and declare every subscription and token on it: new transports,
        links and declarations (for a side that may: the coach).

        Make before break: the old session stays, still delivering what it hears, until the new
        one has heard a peer (or ``2 * REDECLARE_TRIES * REDECLARE_S`` passed); then it is
        closed. A start over under loss costs no gap in what arrives (duplicates may: views
        carry sequence numbers).
        """
        if self._session is None:
            return
        self.start_overs += 1
        self._end_race()
        self._retire()
        old = self._session
        held = [d for d in (decl.detach() for decl in (*self._subs, *self._tokens)) if d is not None]
        self._drop_links()  # its link events would be taken for the new session's
        self._pubs.clear()
        self._open_session(again=True)
        self._retiring = (old, held)
        for decl in (*self._subs, *self._tokens):
            decl.declare(self._session)
        self._loop.call_later(REDECLARE_S, self._retire_when_heard, self._session, 1)

    def _retire_when_heard(self, session, tries: int) -> None:
        if self._session is not session or self._retiring is None:
            return  # closed, or started over again (which retired the old one)
        if self._heard_from_peers() > 0 or tries >= 2 * REDECLARE_TRIES:
            self._retire()
            return
        self._loop.call_later(REDECLARE_S, self._retire_when_heard, session, tries + 1)

    def _retire(self) -> None:
        """Close the session kept from before a start over."""
        if self._retiring is None:
            return
        old, held = self._retiring
        self._retiring = None
        self._close_off_loop([lambda: _undeclare_quietly(held), old.close])

    def _close_session(self) -> None:
        _undeclare_quietly((*self._subs, *self._tokens))
        self._drop_links()
        self._pubs.clear()
        self._session.close()
        self._session = None

    def close(self) -> None:
        """Undeclare everything and close the session (and one kept from a start over); safe twice."""
        self._end_race()
        self._retire()
        for t in self._closers:
            t.join()
        self._closers.clear()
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

        # a side that may start over is never a robot: what robots publish comes from a peer
        from_peers = self.cfg.start_over_if_unheard and t.producer == "robot"
        return self._subscribe(keys.subscription(topic, robot or self.robot, **parts), on_sample, from_peers=from_peers)

    def _subscribe(self, key_expr: str, on_sample, liveliness: bool = False, from_peers: bool = False) -> _Subscription:
        sub = _Subscription(key_expr, on_sample, liveliness, from_peers)
        sub.declare(self.session)
        for sp in self._spares:
            sp.zsubs[sub] = sub.declare_on(sp.session, sp.on_peer)
        self._subs.append(sub)
        return sub

    def unsubscribe(self, sub) -> None:
        if sub in self._subs:
            self._subs.remove(sub)
            sub.undeclare()
            for sp in self._spares:
                z = sp.zsubs.pop(sub, None)
                if z is not None:
                    z.undeclare()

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
