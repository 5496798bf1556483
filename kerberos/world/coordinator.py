"""The coordinator level of the RPS (seed 5.1.2): what the coach knows of every robot and the game.

"The coordinator is no robot, so it has no sensors except for the information the players
are sending": for every robot it hears, the latest view (pose, ball with source and age,
where the planner sends it, the game state it plays), its recent path, each actor's health
and the link's quality (loss, latency, when last heard); and the game: phase, score, time.

Commands go out through an ``Outbox`` per robot: each gets the next sequence number of this
coach session and names the robot's boot; it is sent again every ``retry_s`` until the
robot's view acknowledges it. A robot that restarted (a new boot) gets the game state anew.
Team ball (5.1.7): each robot is sent the freshest ball another robot sees.

Pure: every call takes ``now_ns`` (the coach's monotonic clock). Views carry the robot's
publish time on the robot's clock: their age is receive time minus publish time, which is
true only on one host (the tests); ``clock_offset`` estimates the difference otherwise.
"""

from __future__ import annotations

import math
from collections import OrderedDict, deque
from dataclasses import dataclass, field

import numpy as np

from kerberos.world.messages import ActorHealth, CoachCommand, RobotView, TeamBall

_NS = 1_000_000_000
OWN_SOURCES = ("stereo", "fisheye")  # a robot's own sightings; "network" and predictions are not forwarded


@dataclass(frozen=True, slots=True)
class CoordinatorConfig:
    path_points: int = 150  # the recent path shown per robot
    retry_s: float = 0.2  # an unacknowledged command is sent again this often
    team_ball_hz: float = 10.0
    team_ball_max_age_s: float = 1.0  # an older sighting is not forwarded
    stale_s: float = 1.0  # a robot not heard this long is shown as stale
    stats_window_s: float = 5.0  # link loss and latency over this window
    stuck_s: float = 6.0  # a command unacknowledged this long while the robot's views come: not heard
    deaf_s: float = 2.0  # views come while the link knows no subscriber of the robot's commands: not heard
    start_over_every_s: float = 5.0  # the coach starts its session over for robots not hearing it, at most this often
    # a robot heard before, silent this long (longer than a link lease, 3 s): the link came back
    # after a blackout, or not; a session kept across it may stay deaf, a new one connects anew
    silent_s: float = 4.0
    silent_max_s: float = 60.0  # ... tried until it has been silent this long (a robot switched off)


@dataclass
class Game:
    """The game as the coordinator keeps it (5.1.2: "the state of the game (score, played time)")."""

    phase: str = "playing"
    our_score: int = 0
    their_score: int = 0
    played_ns: int = 0  # time in the playing phase
    since_ns: int | None = None  # when the current playing phase began
    commanded: bool = False  # the coach has set it: robots that (re)start get it

    def set_phase(self, phase: str, now_ns: int) -> None:
        if self.phase == "playing" and self.since_ns is not None:
            self.played_ns += now_ns - self.since_ns
        self.phase, self.since_ns, self.commanded = phase, (now_ns if phase == "playing" else None), True

    def played_s(self, now_ns: int) -> float:
        running = now_ns - self.since_ns if self.phase == "playing" and self.since_ns is not None else 0
        return (self.played_ns + running) / _NS


class Outbox:
    """This session's commands to one robot boot, sent until acknowledged."""

    def __init__(self, session: int, boot: int) -> None:
        self.session, self.boot = session, boot
        self.next_seq = 1
        self.pending: OrderedDict[int, tuple[CoachCommand, int]] = OrderedDict()  # seq -> (cmd, last sent)
        self.sent = self.acked = self.retries = 0
        self.ack_delays_s: list[float] = []  # first send to acknowledgement, every acknowledged command

    def add(self, command: str, our: int, their: int, now_ns: int) -> None:
        cmd = CoachCommand(t_ns=now_ns, session=self.session, seq=self.next_seq, boot=self.boot,
                           command=command, our_score=our, their_score=their)
        self.next_seq += 1
        self.sent += 1
        self.pending[cmd.seq] = (cmd, -1)

    def ack(self, acked_seq: int, now_ns: int) -> None:
        for seq in [s for s in self.pending if s <= acked_seq]:
            cmd, _ = self.pending.pop(seq)
            self.acked += 1
            self.ack_delays_s.append((now_ns - cmd.t_ns) / _NS)

    def due(self, now_ns: int, retry_ns: int) -> list[CoachCommand]:
        out = []
        for seq, (cmd, last) in self.pending.items():
            if last < 0 or now_ns - last >= retry_ns:
                self.retries += last >= 0
                self.pending[seq] = (cmd, now_ns)
                out.append(cmd)
        return out


@dataclass
class LinkStats:
    """What the coach can tell of one robot's link from its views alone."""

    window_ns: int
    arrivals: deque = field(default_factory=deque)  # (receive ns, seq, age s)
    ages_s: list = field(default_factory=list)  # every accepted view's age, for the whole run
    received_ns: list = field(default_factory=list)  # ... and when it came (the coach's clock)
    per_second: dict = field(default_factory=dict)  # whole second of the coach clock -> views
    offset_ns: float = math.inf  # min(receive - publish): the clock offset plus the fastest transit

    def add(self, now_ns: int, view: RobotView) -> None:
        raw = now_ns - view.t_ns
        self.offset_ns = min(self.offset_ns, raw)
        self.arrivals.append((now_ns, view.seq, raw / _NS))
        self.ages_s.append(raw / _NS)
        self.received_ns.append(now_ns)
        sec = now_ns // _NS
        self.per_second[sec] = self.per_second.get(sec, 0) + 1
        while self.arrivals and now_ns - self.arrivals[0][0] > self.window_ns:
            self.arrivals.popleft()

    def loss(self) -> float:
        if len(self.arrivals) < 2:
            return 0.0
        seqs = [a[1] for a in self.arrivals]
        expected = max(seqs) - min(seqs) + 1
        return max(0.0, 1.0 - len(set(seqs)) / expected)

    def latency_s(self) -> float:
        """Median of (receive - publish) - the clock offset estimate, over the window."""
        if not self.arrivals:
            return 0.0
        return max(0.0, float(np.median([a[2] for a in self.arrivals])) - self.offset_ns / _NS)


@dataclass
class RobotEntry:
    name: str
    view: RobotView
    heard_ns: int  # the last view; the first one is the join
    link: LinkStats
    outbox: Outbox
    path: deque = field(default_factory=deque)
    health: dict[str, tuple[ActorHealth, int]] = field(default_factory=dict)  # actor -> (health, heard)
    ball_heard_ns: int = 0
    joined_ns: int = 0
    start_overs: int = 0  # the coach's session started over because this robot did not hear it
    heard_since_ns: int = 0  # views have come with no gap over ``stale_s`` since then


class Coordinator:
    def __init__(self, cfg: CoordinatorConfig, session: int) -> None:
        self.cfg, self.session = cfg, session
        self.robots: dict[str, RobotEntry] = {}
        self.game = Game()
        self.ignored_views = 0
        self.started_ns: int | None = None  # the coach's first tick: how long robots took to join
        self._team_ball_ns: int | None = None
        self._unmatched: dict[str, int] = {}  # robot -> since when the link knows no subscriber of its commands
        self._started_over_ns: int | None = None

    # --- what the robots send -------------------------------------------------------------

    def on_view(self, view: RobotView, now_ns: int) -> bool:
        """Take one view; False for one older than what is shown (reordered, or late)."""
        r = self.robots.get(view.robot)
        if r is None:
            r = self.robots[view.robot] = RobotEntry(view.robot, view, now_ns, LinkStats(int(self.cfg.stats_window_s * _NS)),
                                                     Outbox(self.session, view.boot), deque(maxlen=self.cfg.path_points),
                                                     joined_ns=now_ns, heard_since_ns=now_ns)
            self._sync(r, now_ns)
        elif view.boot != r.view.boot:  # the robot restarted: its ledger is new, its game too
            r.outbox = Outbox(self.session, view.boot)
            self._sync(r, now_ns)
        elif view.seq <= r.view.seq:
            self.ignored_views += 1
            return False
        if now_ns - r.heard_ns > self.cfg.stale_s * _NS:
            r.heard_since_ns = now_ns  # heard again after a gap: what waited during it is not stuck
        r.view, r.heard_ns = view, now_ns
        r.link.add(now_ns, view)
        r.path.append((round(view.self_x_m, 3), round(view.self_y_m, 3)))
        if view.ball_valid and view.ball_source in OWN_SOURCES:
            r.ball_heard_ns = now_ns
        if view.coach_session == self.session:
            r.outbox.ack(view.acked_seq, now_ns)
        return True

    def on_health(self, health: ActorHealth, now_ns: int) -> None:
        r = self.robots.get(health.robot)
        if r is not None:
            r.health[health.actor] = (health, now_ns)

    # --- what the coach decides -----------------------------------------------------------

    def command(self, command: str, now_ns: int, robot: str | None = None) -> None:
        """start, stop or kickoff (robot: one, None: all), or score (this game's new score)."""
        if command in ("start", "stop", "kickoff") and robot is None:
            self.game.set_phase({"start": "playing", "stop": "stopped", "kickoff": "kickoff"}[command], now_ns)
        for r in self._targets(robot):
            r.outbox.add(command, self.game.our_score, self.game.their_score, now_ns)

    def set_score(self, our: int, their: int, now_ns: int) -> None:
        self.game.our_score, self.game.their_score, self.game.commanded = our, their, True
        self.command("score", now_ns)

    def due(self, now_ns: int) -> list[tuple[str, CoachCommand]]:
        """(robot, command) to send now: new ones, and those unacknowledged for ``retry_s``."""
        retry_ns = int(self.cfg.retry_s * _NS)
        return [(r.name, c) for r in self.robots.values() for c in r.outbox.due(now_ns, retry_ns)]

    def unheard(self, now_ns: int) -> dict[str, float]:
        """Robots that the coach hears but that do not hear it, with how long (s): their views
        have come all along (no gap over ``stale_s``) while a command went unacknowledged for
        at least ``stuck_s``, through ``stuck_s / retry_s`` tries. The link carries one way."""
        stale_ns = int(self.cfg.stale_s * _NS)
        out = {}
        for r in self.robots.values():
            if now_ns - r.heard_ns > stale_ns or not r.outbox.pending:
                continue
            oldest_ns = next(iter(r.outbox.pending.values()))[0].t_ns
            stuck_s = (now_ns - max(oldest_ns, r.heard_since_ns)) / _NS
            if stuck_s >= self.cfg.stuck_s:
                out[r.name] = stuck_s
        return out

    def start_over(self, now_ns: int, matched: dict[str, bool]) -> list[str]:
        """The robots that do not hear this coach, or that it no longer hears, for which its session
        should start over now (then they are counted): their views come while the link has known
        no subscriber of their commands (``matched``: zenoh's matching status per robot) for
        ``deaf_s``, or while a command has waited ``stuck_s``; or, heard before, none of their
        views has come for ``silent_s`` (up to ``silent_max_s``); at most every ``start_over_every_s``."""
        stale_ns = int(self.cfg.stale_s * _NS)
        deaf = [name for name, r in self.robots.items()
                if self.cfg.silent_s * _NS <= now_ns - r.heard_ns <= self.cfg.silent_max_s * _NS]
        for name, r in self.robots.items():
            if name in deaf:
                continue
            if now_ns - r.heard_ns > stale_ns or matched.get(name, True):
                self._unmatched.pop(name, None)
            elif now_ns - self._unmatched.setdefault(name, now_ns) >= self.cfg.deaf_s * _NS:
                deaf.append(name)
        deaf += [r for r in self.unheard(now_ns) if r not in deaf]
        if not deaf or (self._started_over_ns is not None
                        and now_ns - self._started_over_ns < self.cfg.start_over_every_s * _NS):
            return []
        self._started_over_ns = now_ns
        self._unmatched.clear()
        for name in deaf:
            self.robots[name].start_overs += 1
        return deaf

    def team_balls(self, now_ns: int) -> list[tuple[str, TeamBall]]:
        """At ``team_ball_hz``: to every robot, the freshest ball another robot sees."""
        if self._team_ball_ns is not None and now_ns - self._team_ball_ns < _NS / self.cfg.team_ball_hz:
            return []
        self._team_ball_ns = now_ns
        sightings = []
        for r in self.robots.values():
            v = r.view
            if v.ball_valid and v.ball_source in OWN_SOURCES:
                age = v.ball_age_s + (now_ns - r.heard_ns) / _NS
                if age <= self.cfg.team_ball_max_age_s:
                    sightings.append((age, r.name, v))
        out = []
        for r in self.robots.values():
            others = sorted(s for s in sightings if s[1] != r.name)
            if others:
                age, name, v = others[0]
                out.append((r.name, TeamBall(t_ns=now_ns, from_robot=name, x_m=v.ball_x_m, y_m=v.ball_y_m, age_s=age)))
        return out

    def _targets(self, robot: str | None) -> list[RobotEntry]:
        return [r for r in self.robots.values() if robot is None or r.name == robot]

    def _sync(self, r: RobotEntry, now_ns: int) -> None:
        """A robot heard for the first time in this boot gets the game the coach set."""
        if self.game.commanded:
            phase_cmd = {"playing": "start", "stopped": "stop", "kickoff": "kickoff"}[self.game.phase]
            r.outbox.add(phase_cmd, self.game.our_score, self.game.their_score, now_ns)
            r.outbox.add("score", self.game.our_score, self.game.their_score, now_ns)

    # --- what the coach shows -------------------------------------------------------------

    def snapshot(self, now_ns: int) -> dict:
        """Everything the page draws, as plain data."""
        return {"game": {"phase": self.game.phase, "our_score": self.game.our_score,
                         "their_score": self.game.their_score, "played_s": round(self.game.played_s(now_ns), 1)},
                "robots": [self._robot(r, now_ns) for r in sorted(self.robots.values(), key=lambda r: r.name)]}

    def _robot(self, r: RobotEntry, now_ns: int) -> dict:
        v, link = r.view, r.link
        heard_s = (now_ns - r.heard_ns) / _NS
        return {
            "name": r.name, "stale": heard_s > self.cfg.stale_s, "heard_s_ago": round(heard_s, 2),
            "pose": [v.self_x_m, v.self_y_m, v.self_theta_rad], "path": list(r.path),
            "ball": {"valid": v.ball_valid, "source": v.ball_source, "xyz": [v.ball_x_m, v.ball_y_m, v.ball_z_m],
                     "v": [v.ball_vx_mps, v.ball_vy_mps], "age_s": round(v.ball_age_s + heard_s, 2)},
            "target": [v.target_x_m, v.target_y_m], "intercept_t_s": v.intercept_t_s, "situation": v.situation,
            "obstacles": [list(p) for p in v.obstacles_xy_m],
            "wheels_mps": [v.left_mps, v.right_mps], "kicks_fired": v.kicks_fired,
            "phase": v.phase, "score": [v.our_score, v.their_score],
            "actors": {"running": v.actors_running, "total": v.actors_total,
                       "health": {a: {"state": h.state, "device": h.device, "restarts": h.restarts,
                                      "last_error": h.last_error, "heard_s_ago": round((now_ns - t) / _NS, 1)}
                                  for a, (h, t) in sorted(r.health.items())}},
            "link": {"loss": round(link.loss(), 3), "latency_ms": round(link.latency_s() * 1e3, 1),
                     "heard_s_ago": round(heard_s, 2)},
            "commands": {"sent": r.outbox.sent, "acked": r.outbox.acked, "pending": len(r.outbox.pending),
                         "applied_by_robot": v.applied},
        }

    def report(self) -> dict:
        """Per robot, what the coach saw over the whole run (``kerberos coach --headless --json``)."""
        out = {}
        for r in self.robots.values():
            ages = np.asarray(r.link.ages_s) if r.link.ages_s else np.asarray([math.nan])
            secs = sorted(r.link.per_second)
            # every whole second from the first view to the last, those without one included
            per_s = [r.link.per_second.get(s, 0) for s in range(secs[0] + 1, secs[-1])] if len(secs) > 2 else []
            out[r.name] = {
                "joined_s": None if self.started_ns is None else round((r.joined_ns - self.started_ns) / _NS, 3),
                "views": len(r.link.ages_s),
                "view_rate_hz": float(np.median(per_s)) if per_s else 0.0,
                "view_age_p50_s": round(float(np.nanpercentile(ages, 50)), 4),
                "view_age_p99_s": round(float(np.nanpercentile(ages, 99)), 4),
                "commands_sent": r.outbox.sent, "commands_acked": r.outbox.acked,
                "commands_applied": r.view.applied, "command_retries": r.outbox.retries,
                "start_overs": r.start_overs,
                "command_ack_p50_s": _percentile(r.outbox.ack_delays_s, 50),
                "command_ack_max_s": round(max(r.outbox.ack_delays_s), 3) if r.outbox.ack_delays_s else None,
                "link": {"loss": round(r.link.loss(), 3), "latency_ms": round(r.link.latency_s() * 1e3, 2)},
                # every view: when it came (the coach's monotonic clock, s) and how old it was (s)
                "views_t_age": [[round(t / _NS, 3), round(a, 4)] for t, a in zip(r.link.received_ns, r.link.ages_s)],
            }
        return out


def _percentile(values: list, q: float) -> float | None:
    return round(float(np.percentile(values, q)), 3) if values else None
