"""Playing the saves suite on the hall with the stack (``kerberos bench saves``).

Like ``MatchPlay`` (the cameras' schedule, the lockstep barrier), with three differences:

- **staging**: before each shot the ball lies still on its spot, the shooter behind it,
  until the keeper has stood still for ``STILL_S`` (at least ``STAGE_MIN_S``, at most
  ``STAGE_MAX_S``): every shot starts from where the keeper puts itself for that ball, not
  from wherever the last shot left it. The kickers' tank is filled again (each shot is a
  trial of its own). A ball that is not moving is where oscillation shows: the sign
  changes of the keeper's target, motion, heading and head are counted here, from the first
  world state in which the stack has the placed ball (``on_placed_ball``: before it the stack
  is still on the last shot's ball, which it sees moving), and over the whole staging beside;
- the suite's shots: robots standing for one shot, a dribbler (``kerberos.sim.replay``);
- a shot ends as soon as its outcome is certain: besides the referee's rules, once the
  keeper has touched the ball and it moves away and would not score even without a keeper
  (``kerberos.sim.oracle.cleared``).
"""

from __future__ import annotations

import math

from kerberos.io.bus import Inbox
from kerberos.sim.match import PATH_SAMPLE_NS, MatchPlay
from kerberos.sim.oracle import EARLY_CHECK_NS, cleared, settled
from kerberos.sim.referee import ShotReferee
from kerberos.sim.replay import replay, start_shot
from kerberos.sim.results import ShotRecord
from kerberos.world.geometry import wrap_angle

STAGE_MIN_S = 0.25
STAGE_MAX_S = 3.0
STILL_S = 0.15
STILL_MPS = 0.04
STILL_RADPS = 0.1
# dead bands of the sign-change counts: smaller changes have no sign
# (the target: a keeper this near its target does not move, the drive's resume_m)
DEAD_BANDS = {"target": 0.04, "motion": 0.02, "heading": math.radians(1.0), "pan": math.radians(0.5)}
WHOLE_STAGING_KEYS = ("target", "heading")  # also counted from the placing on (the stack not yet on the ball)


class SignWatch:
    """Sign changes of a signal with a dead band (inside it the signal has no sign)."""

    def __init__(self, dead_band: float) -> None:
        self.dead_band = dead_band
        self._last = 0
        self.changes: list[int] = []  # t_ns of each change

    def add(self, t_ns: int, value: float) -> None:
        sign = 0 if abs(value) <= self.dead_band else (1 if value > 0 else -1)
        if sign and self._last and sign != self._last:
            self.changes.append(t_ns)
        if sign:
            self._last = sign

    def most_in_a_second(self) -> int:
        """The most changes inside any one-second window."""
        best, j = 0, 0
        for i, t in enumerate(self.changes):
            while t - self.changes[j] >= 1_000_000_000:
                j += 1
            best = max(best, i - j + 1)
        return best


def on_placed_ball(ws, placed_ns: int) -> bool:
    """Has the stack, in world state ``ws``, the ball placed at ``placed_ns`` (a staging)? A state
    about a frame captured after the placing whose ball is not moving, or lies on a track begun
    after it. Until then the stack follows the last shot's ball, moving, and a target that moves
    with it is no oscillation on a still ball (in a match a ball is not carried off in no time)."""
    if not ws.ball_valid or ws.t_ns < placed_ns:
        return False
    return not ws.ball_moving or ws.t_ns - int(ws.ball_track_age_s * 1e9) >= placed_ns


class Reaction:
    """How soon after a shot the stack knew and acted, in the hall's time (seconds from the shot):

    - ``moving_s``: the first world state about a frame captured after the shot that calls the
      ball moving arrived;
    - ``sent_s``: the first decision about such a frame that sends the keeper more than the
      drive's hold (4 cm) from where the last decision before the shot sent it.

    None when it never came during the shot (a shot into the corner the keeper already covers).
    """

    def __init__(self, t0_ns: int, before) -> None:
        self.t0_ns = t0_ns
        self._before = None if before is None else (before.target_x_m, before.target_y_m)
        self.moving_s: float | None = None
        self.sent_s: float | None = None

    def state(self, now_ns: int, ws) -> None:
        if self.moving_s is None and ws.t_ns > self.t0_ns and ws.ball_valid and ws.ball_moving:
            self.moving_s = (now_ns - self.t0_ns) / 1e9

    def decision(self, now_ns: int, d) -> None:
        if self.sent_s is not None or d is None or d.t_ns <= self.t0_ns:
            return
        if self._before is None or math.hypot(d.target_x_m - self._before[0],
                                              d.target_y_m - self._before[1]) > DEAD_BANDS["target"]:
            self.sent_s = (now_ns - self.t0_ns) / 1e9

    def figures(self) -> dict:
        return {"moving_s": None if self.moving_s is None else round(self.moving_s, 3),
                "sent_s": None if self.sent_s is None else round(self.sent_s, 3)}


class SuitePlay(MatchPlay):
    """Plays suite shots (``kerberos.sim.suite.SuiteShot``); ``shot_stats`` holds what each did."""

    def __init__(self, hall, traffic, scorer, result, local_clock=None,
                 on_target: dict[int, bool] | None = None) -> None:
        super().__init__(hall, traffic, scorer, result, local_clock)
        self.on_target = dict(on_target or {})
        self.shot_stats: dict[int, dict] = {}
        self._states = Inbox()  # the stack's world states: its idea of where the keeper is
        hall.bus.subscribe("world_state", self._states)

    async def _play_shot(self, index: int, shot) -> ShotRecord:
        stage = await self._stage(shot)
        rec, stats = await self._shot(index, shot)
        odo = {k: stage.pop(k) for k in ("pose_error_m", "pose_error_deg") if k in stage}
        whole = {k: stage.pop(f"whole_{k}") for k in WHOLE_STAGING_KEYS}
        self.shot_stats[shot.index] = {**stats, **odo, "staged_s": stage.pop("staged_s"),
                                       "placed_seen_s": stage.pop("placed_seen_s"), "sign_changes_per_s": stage,
                                       "sign_changes_per_s_whole_staging": whole}
        return rec

    async def _stage(self, shot) -> dict:
        w, keeper, lock = self.world, self.hall.keeper, self.hall.world_lock
        with lock:
            w.stage(shot.spot_m, shot.heading_rad, shot.robots)
            keeper.refill_tank()
            t0 = w.t_ns
        # counted from when the stack has the placed ball, and over the whole staging
        watches = {k: SignWatch(v) for k, v in DEAD_BANDS.items()}
        whole = {k: SignWatch(DEAD_BANDS[k]) for k in WHOLE_STAGING_KEYS}
        still_since, last_pan, t, last, taken_ns = None, None, t0, None, None
        while True:
            await self._next_capture()
            while len(self._states):
                last = (await self._states.get())[2]
                if taken_ns is None and on_placed_ball(last, t0):
                    taken_ns = last.t_ns
            with lock:
                t, (x, y, th), (vx, vy, om) = w.t_ns, keeper.pose(), keeper.velocity()
                wheels = keeper.wheel_speeds_mps()
            d = self.traffic.last_decision
            on = taken_ns is not None and (d is None or d.t_ns >= taken_ns)
            heading = wrap_angle(th - math.pi / 2)
            if d is not None:
                whole["target"].add(t, d.target_y_m - y)
                if on:
                    watches["target"].add(t, d.target_y_m - y)
                    if last_pan is not None:
                        watches["pan"].add(t, d.pan_target_rad - last_pan)
                    last_pan = d.pan_target_rad
            whole["heading"].add(t, heading)
            if on:
                watches["motion"].add(t, 0.5 * (wheels[0] + wheels[1]))
                watches["heading"].add(t, heading)
            still = math.hypot(vx, vy) < STILL_MPS and abs(om) < STILL_RADPS
            still_since = (still_since or t) if still else None
            age = (t - t0) / 1e9
            if age >= STAGE_MAX_S or (age >= STAGE_MIN_S and still_since and (t - still_since) / 1e9 >= STILL_S):
                break
        while len(self._states):
            last = (await self._states.get())[2]
        return {**{k: v.most_in_a_second() for k, v in watches.items()},
                **{f"whole_{k}": v.most_in_a_second() for k, v in whole.items()},
                "placed_seen_s": None if taken_ns is None else round((taken_ns - t0) / 1e9, 3),
                "staged_s": round((t - t0) / 1e9, 3), **self._pose_error(last, x, y, th)}

    @staticmethod
    def _pose_error(last, x: float, y: float, th: float) -> dict:
        """How far the stack's keeper (its last world state: odometry corrected by the lines) is from where it is (7.1, 7.2.1)."""
        if last is None:
            return {}
        return {"pose_error_m": round(math.hypot(last.self_x_m - x, last.self_y_m - y), 4),
                "pose_error_deg": round(math.degrees(abs(wrap_angle(last.self_theta_rad - th))), 2)}

    async def _shot(self, index: int, shot) -> tuple[ShotRecord, dict]:
        w, cfg, lock, keeper = self.world, self.cfg, self.hall.world_lock, self.hall.keeper
        on = self.on_target.get(shot.index)
        if on is None:
            on = replay(shot, cfg.field, cfg.robot, w.opponents, cfg.sim.shot_timeout_s).goal
        with lock:
            start_shot(w, shot)
            t0, kicks0 = w.t_ns, keeper.kicks_fired()
        while len(self._states):  # the stack's states from before the shot
            await self._states.get()
        reaction = Reaction(t0, self.traffic.last_decision)
        ref = ShotReferee(shot.shot, t0, cfg.field, target=on, timeout_s=cfg.sim.shot_timeout_s)
        rec = ShotRecord(index=index, kind=shot.cls, from_m=tuple(shot.shot.from_m),
                         velocity_mps=tuple(shot.shot.velocity_mps), on_target=on)
        outcome, next_check, hits = None, 0, 0
        while outcome is None:
            events = await self._next_capture()
            hits += sum(e.kind == "kick" for e in events)
            while len(self._states):
                reaction.state(self.world.t_ns, (await self._states.get())[2])
            reaction.decision(self.world.t_ns, self.traffic.last_decision)
            with lock:
                t, ball, (kx, ky, _) = w.t_ns, w.ball, keeper.pose()
                if not rec.ball_path or t - rec.ball_path[-1][0] >= PATH_SAMPLE_NS:
                    rec.ball_path.append((t, ball.x_m, ball.y_m, ball.z_m))
                    rec.keeper_path.append((t, kx, ky))
                outcome = ref.update(t, ball, events)
                if outcome is None and t >= next_check and settled(w, ref):
                    outcome, next_check = cleared(w, ref), t + EARLY_CHECK_NS
        rec.end, rec.outcome, rec.duration_s = outcome.reason, outcome.result, outcome.duration_s
        script = w.script
        stats = {"kicks_fired": keeper.kicks_fired() - kicks0, "kicks_hit": hits,
                 "kicks_on_stuck_ball": script.wasted_kicks if script is not None else 0,
                 "stuck_s": round(script.stuck_s, 3) if script is not None else 0.0, **reaction.figures()}
        with lock:
            w.park_ball()
        return rec, stats
