"""A simulated match: the hall's devices with the real stack on them, shot by shot.

``run_match`` (``kerberos sim``) opens the hall and runs the stack on its devices, in this
process or one process per actor; ``run_hall`` (``kerberos hall``) opens the hall alone and
plays once an outside stack (``kerberos run`` on the hall's deploy file) has come up.

Clock modes:

- ``lockstep``: simulation time advances only when the stack has answered a frame. Each
  right-camera frame (completing a stereo pair) and each fisheye frame is answered by one
  ``Decision``; the hall waits for it, for the board commands it caused and for the
  controllers' state messages, then applies the commands ``latency_ms`` after the capture.
  A seed gives the same match on a busy or an idle machine.
- ``realtime``: simulation time is the host's monotonic clock; nothing waits.
"""

from __future__ import annotations

import asyncio
import dataclasses
import logging
import time
from typing import Callable

from kerberos.errors import UserError
from kerberos.io.bus import Bus, Inbox
from kerberos.io.clock import LockstepClock
from kerberos.io.frames import cleanup_stale
from kerberos.io.protocol import MsgType
from kerberos.sim.hall import Hall
from kerberos.sim.referee import ShotReferee, on_target
from kerberos.sim.results import MatchResult, ShotRecord
from kerberos.sim.scoring import Scorer
from kerberos.stack import registry
from kerberos.stack.launch import LocalStack, ProcessStack, make_clock
from kerberos.stack.runtime import RestartLimitExceeded

log = logging.getLogger(__name__)

PATH_SAMPLE_NS = 40_000_000  # the report's ball and keeper paths, one point per this
CLOCK_WHILE_WAITING_S = 0.2  # lockstep: the start time is repeated this often while the stack starts


class StackFailed(UserError):
    """The stack did not come up, or stopped working, so the match cannot be played."""


class Traffic:
    """The stack's traffic as the hall sees it: decisions, controller answers, ball observations, health."""

    TOPICS = ("decision", "odometry", "pan_state", "ball_stereo", "ball_fisheye", "health", "world_state")

    def __init__(self, bus: Bus, scorer: Scorer, result: MatchResult) -> None:
        self.scorer, self.result = scorer, result
        self.decisions: dict[tuple[str, int], object] = {}  # (source, t_obs) -> Decision
        self.last_decision = None  # the newest Decision, whichever frame it answered
        self.states_seen = {"odometry": 0, "pan_state": 0}  # controllers' answers, counted
        self.health: dict[str, object] = {}
        self.changed = asyncio.Event()
        self._inbox = Inbox()
        for topic in self.TOPICS:
            bus.subscribe(topic, self._inbox)

    async def run(self) -> None:
        while True:
            topic, _, msg = await self._inbox.get()
            if topic == "decision":
                self.decisions[(msg.obs_source, msg.t_ns)] = msg
                self.last_decision = msg
                self.result.situations[msg.situation] = self.result.situations.get(msg.situation, 0) + 1
            elif topic in self.states_seen:
                self.states_seen[topic] += 1
                if topic == "odometry":
                    self.result.drive_steps_s.append(msg.t_ns / 1e9)
                if topic == "pan_state":
                    self.result.pan_latency_ms = msg.latency_ms
            elif topic == "health":
                self.health[msg.actor] = msg
            elif topic == "world_state":
                self.scorer.on_world_state(msg)
            else:
                self.scorer.on_observation(msg)
            self.changed.set()

    async def until(self, cond: Callable[[], bool], timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while not cond():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            self.changed.clear()
            try:  # not asyncio.wait_for: on 3.11 it swallows a cancel that meets the event (Ctrl-C ignored)
                async with asyncio.timeout(left):
                    await self.changed.wait()
            except TimeoutError:
                return cond()
        return True


class MatchPlay:
    """Plays shots on an open hall: the cameras' schedule, the lockstep barrier, the referee."""

    def __init__(self, hall: Hall, traffic: Traffic, scorer: Scorer, result: MatchResult,
                 local_clock: LockstepClock | None = None) -> None:
        self.hall, self.traffic, self.scorer, self.result = hall, traffic, scorer, result
        self.cfg, self.world = hall.cfg, hall.world
        self.local_clock = local_clock  # actors in this process share the hall's clock (lockstep)
        self.period_ns = self.cfg.vision.frame_period_ns
        t = self.world.t_ns + self.period_ns
        self.next_capture = {"left": t, "right": t + int(self.period_ns * hall.rng.uniform(0.2, 0.9)),
                             "fisheye": t + self.period_ns // 2}
        self.last_left_ns = 0

    async def wait_for_stack(self, names: list[str], failed: Callable[[], str | None] = lambda: None) -> None:
        """Until every actor reports running; the hall's clock is announced meanwhile."""
        deadline = time.monotonic() + self.cfg.sim.stack_wait_s
        while not all(getattr(self.traffic.health.get(n), "state", "") == "running" for n in names):
            why = failed()
            if why:
                raise StackFailed(why)
            if time.monotonic() > deadline:
                waiting = sorted(n for n in names if getattr(self.traffic.health.get(n), "state", "") != "running")
                raise StackFailed(f"the stack's actors never all ran: {', '.join(waiting)}")
            if self.hall.lockstep:
                self.hall.publish_clock(self.world.t_ns)
            await self.traffic.until(lambda: False, CLOCK_WHILE_WAITING_S)

    async def play(self, shots, progress=None) -> MatchResult:
        wall0 = time.monotonic()
        for i, shot in enumerate(shots):
            self.result.shots.append(await self._play_shot(i, shot))
            if progress:
                progress(i + 1, len(shots), self.result)
        self.result.wall_s = time.monotonic() - wall0
        return self.result

    async def _play_shot(self, index: int, shot) -> ShotRecord:
        w, cfg = self.world, self.cfg
        end = w.t_ns + int(cfg.sim.pause_between_shots_s * 1e9)
        while w.t_ns < end:
            await self._next_capture()
        with self.hall.world_lock:
            w.place_shot(shot)
            statics = w.obstacles()[1:]  # the oracle replays the shot without the keeper
            t0 = w.t_ns
        on = on_target(shot, cfg.field, statics, cfg.sim.shot_timeout_s)
        ref = ShotReferee(shot, t0, cfg.field, statics, target=on, timeout_s=cfg.sim.shot_timeout_s)
        rec = ShotRecord(index=index, kind=shot.kind, from_m=tuple(shot.from_m),
                         velocity_mps=tuple(shot.velocity_mps), on_target=on)
        outcome = None
        while outcome is None:
            events = await self._next_capture()
            with self.hall.world_lock:
                t, ball, (kx, ky, _) = w.t_ns, w.ball, self.hall.keeper.pose()
            if not rec.ball_path or t - rec.ball_path[-1][0] >= PATH_SAMPLE_NS:
                rec.ball_path.append((t, ball.x_m, ball.y_m, ball.z_m))
                rec.keeper_path.append((t, kx, ky))
            outcome = ref.update(t, ball, events)
        rec.end, rec.outcome, rec.duration_s = outcome.reason, outcome.result, outcome.duration_s
        with self.hall.world_lock:
            w.park_ball()
        return rec

    async def _next_capture(self):
        cam = min(self.next_capture, key=self.next_capture.get)
        t = self.next_capture[cam]
        self.next_capture[cam] += self.period_ns
        if not self.hall.lockstep:
            await asyncio.sleep(max(0.0, (t - time.monotonic_ns()) / 1e9))
            t = max(t, self.world.t_ns)  # the boards may have moved the world on meanwhile
        with self.hall.world_lock:
            self.world.advance_to(t)
        await self._capture(cam, t)
        with self.hall.world_lock:
            return self.world.take_events()

    async def _capture(self, cam: str, t: int) -> None:
        stamp = self.hall.stamp(cam, t)  # the camera's clock, not the hall's
        answer = {"right": ("stereo", self.last_left_ns), "fisheye": ("fisheye", stamp)}.get(cam)
        if cam == "left":
            self.last_left_ns = stamp
        with self.hall.world_lock:
            self.scorer.remember(cam, stamp, self.world.truth())
        boards = self.hall.boards
        counts = {"wheel": boards["wheel"].rx_counts[MsgType.SET_WHEEL_SPEEDS],
                  "pan": boards["pan"].rx_counts[MsgType.SET_PAN_TARGET],
                  "kicker": boards["kicker"].rx_counts[MsgType.FIRE]}
        states_before = dict(self.traffic.states_seen)
        if self.hall.lockstep:
            if self.local_clock is not None:
                # actors in this process read the hall's clock: set directly, before the
                # exposure, so that no actor can see a frame before its time
                self.local_clock.advance(t)
            else:  # actor processes follow the clock on the bus (in one process nobody reads it)
                self.hall.publish_clock(t)
        if self.hall.lockstep:
            wall = self.hall.expose(cam, t, stamp)
        else:
            wall = await self.hall.expose_off_loop(cam, t, stamp)
        if answer is not None and self.hall.lockstep:
            await self._barrier(answer, t, wall, counts, states_before)

    async def _barrier(self, answer, t: int, wall_ns: int, counts: dict[str, int],
                       states_before: dict[str, int]) -> None:
        """Lockstep: wait until the stack answered this frame and its commands reached the boards."""
        timeout = self.cfg.sim.barrier_timeout_s
        traffic = self.traffic
        if not await traffic.until(lambda: answer in traffic.decisions, timeout):
            self.result.lockstep_timeouts += 1
            log.warning("no decision for the %s frame at t=%d within %.1f s", answer[0], answer[1], timeout)
            return
        decision = traffic.decisions.pop(answer)
        wheel, pan, kicker = (self.hall.boards[k] for k in ("wheel", "pan", "kicker"))
        waits = [("wheel command", wheel.wait_rx(MsgType.SET_WHEEL_SPEEDS, counts["wheel"], timeout)),
                 ("pan command", pan.wait_rx(MsgType.SET_PAN_TARGET, counts["pan"], timeout))]
        if decision.kick != "none":
            waits.append(("kick command", kicker.wait_rx(MsgType.FIRE, counts["kicker"], timeout)))
        waits.append(("odometry and pan state", traffic.until(
            lambda: all(traffic.states_seen[k] > states_before[k] for k in states_before), timeout)))
        try:
            for what, wait in waits:
                if not await wait:
                    self.result.lockstep_timeouts += 1
                    log.warning("lockstep: no %s for the %s frame at t=%d within %.1f s", what, answer[0], t, timeout)
                elif what == "wheel command":
                    self.result.latencies_ms.append((wheel.last_rx_wall_ns - wall_ns) / 1e6)
        finally:  # a stop while one waits: the waits after it never run (no "never awaited" warning at exit)
            for _, wait in waits:
                wait.close()
        # the decisions of frames that were answered late are of no more use
        traffic.decisions = {k: v for k, v in traffic.decisions.items() if k[1] >= answer[1]}


def _collect(result: MatchResult, hall: Hall, traffic: Traffic) -> None:
    result.exposed.update(hall.exposed)
    result.health = {k: {**dataclasses.asdict(v), "figures": dict(v.figures)} for k, v in traffic.health.items()}
    result.board_errors = {k: b.parser.counters.crc_errors for k, b in hall.boards.items()}
    result.command_latency = {k: {"p50": round(v.latency_p50_ms, 3), "p99": round(v.latency_p99_ms, 3),
                                  "n": v.latency_n}
                              for k, v in traffic.health.items() if v.latency_n}
    result.kicks_fired = hall.keeper.kicks_fired()
    result.wheel_writes_s = [t / 1e9 for t in hall.boards["wheel"].set_wall_ns]
    result.robot_build = {"tolerances": hall.cfg.sim.tolerances, "pan_lost_steps": hall.keeper.lost_steps(),
                          **hall.body.describe()}


async def _settle_health(traffic: Traffic, cfg) -> None:
    """The actors' last counters: one more health period after the last shot."""
    await traffic.until(lambda: False, min(1.5, cfg.launch.health_period_s * 1.5))


async def run_match(cfg, shots, progress=None, log_dir=None, verbose: bool = False,
                    play: Callable[..., MatchPlay] = MatchPlay) -> MatchResult:
    """``kerberos sim``: the hall and the stack on it, until every shot is played.

    ``play(hall, traffic, scorer, result, local_clock)`` makes what plays the shots (a bench
    passes one that plays its suite).
    """
    lockstep = cfg.launch.clock == "lockstep"
    hall = Hall(cfg, lockstep)
    result = MatchResult(clock=cfg.launch.clock, processes=cfg.launch.processes, seed=cfg.sim.seed)
    try:
        hall.open()  # inside: what a failed open made is closed again
        stack_cfg = hall.stack_config()
        names = [s.name for s in registry.resolve(stack_cfg.launch.actors)]
        scorer = Scorer(cfg, result, hall.body)
        traffic = Traffic(hall.bus, scorer, result)
        local_clock = None
        if cfg.launch.processes:
            stack = ProcessStack(stack_cfg, names, log_dir=log_dir, verbose=verbose)
        else:
            clock = make_clock(stack_cfg)
            local_clock = clock if isinstance(clock, LockstepClock) else None
            stack = LocalStack(stack_cfg, hall.bus, clock, names)
        match = play(hall, traffic, scorer, result, local_clock)
        try:
            async with asyncio.TaskGroup() as tg:
                stack_task = tg.create_task(stack.run(), name="stack")
                traffic_task = tg.create_task(traffic.run(), name="traffic")
                await match.wait_for_stack(names)
                await match.play(shots, progress)
                await _settle_health(traffic, cfg)
                _collect(result, hall, traffic)
                scorer.finish()
                stack_task.cancel()
                traffic_task.cancel()
        except BaseExceptionGroup as eg:
            _raise_plain(eg)
    finally:
        hall.close()
        cleanup_stale(prefix=f"kerberos-{cfg.bus.robot}-")
    return result


async def run_hall(cfg, shots, on_ready: Callable[[Hall], None], progress=None) -> MatchResult:
    """``kerberos hall``: the hall alone; an outside stack plays on its devices (realtime)."""
    hall = Hall(cfg, lockstep=False)
    result = MatchResult(clock="realtime", processes=cfg.launch.processes, seed=cfg.sim.seed)
    try:
        hall.open()
        names = [s.name for s in registry.resolve(cfg.launch.actors)]
        scorer = Scorer(cfg, result, hall.body)
        traffic = Traffic(hall.bus, scorer, result)
        match = MatchPlay(hall, traffic, scorer, result)
        try:
            async with asyncio.TaskGroup() as tg:
                traffic_task = tg.create_task(traffic.run(), name="traffic")
                on_ready(hall)
                await match.wait_for_stack(names)
                await match.play(shots, progress)
                await _settle_health(traffic, cfg)
                _collect(result, hall, traffic)
                scorer.finish()
                traffic_task.cancel()
        except BaseExceptionGroup as eg:
            _raise_plain(eg)
    finally:
        hall.close()
    return result


def _raise_plain(eg: BaseExceptionGroup) -> None:
    """The one exception a user should see from a failed match."""
    for kind in (StackFailed, RestartLimitExceeded, UserError):
        sub = eg.subgroup(kind)
        if sub is not None:
            leaf = sub.exceptions[0]
            while isinstance(leaf, BaseExceptionGroup):
                leaf = leaf.exceptions[0]
            if isinstance(leaf, RestartLimitExceeded):
                raise StackFailed(str(leaf)) from None
            raise leaf from None
    raise eg
