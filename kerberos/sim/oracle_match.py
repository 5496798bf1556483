"""A match played by the oracle keeper: no stack, no cameras, only the hall's physics.

``run_oracle`` plays suite shots (or plain shots, each wrapped as a suite shot of its own
kind) with ``kerberos.sim.oracle.OracleKeeper``, each in a world of its own that starts
with the keeper on its start pose, and returns the same ``MatchResult`` a stack match does
(without perception figures, which the oracle has none of).
"""

from __future__ import annotations

import time

from kerberos.sim.oracle import OracleKeeper, OracleShot, oracle_world
from kerberos.sim.replay import replay
from kerberos.sim.results import MatchResult, ShotRecord
from kerberos.sim.suite import SuiteShot
from kerberos.world.base_line import BaseLine


def oracle_keeper(cfg, reaction_s: float = 0.0, deflection_blind: bool = False) -> OracleKeeper:
    """The oracle on the seed's straight base line of ``cfg.planner`` (where it stands before a
    shot); ``reaction_s``: how long it holds still after the shot; ``deflection_blind``: it
    learns a deflection only when the ball meets the robot (``OracleKeeper``)."""
    p, f = cfg.planner, cfg.field
    line = BaseLine(f.our_goal_line_x_m, p.base_line_dist_m, f.half_goal_width_m - p.base_end_margin_m)
    return OracleKeeper(f, cfg.robot, line, reaction_s, deflection_blind)


def as_suite(shots) -> list[SuiteShot]:
    """Plain ``Shot``\\ s as suite shots of their own kind; suite shots pass through."""
    return [s if isinstance(s, SuiteShot) else SuiteShot(i, s.kind, s) for i, s in enumerate(shots)]


def play_oracle(cfg, shot: SuiteShot, oracle: OracleKeeper | None = None,
                on_target: bool | None = None) -> tuple[OracleShot, bool]:
    """One shot by the oracle: what it did, and whether the shot was on target."""
    oracle = oracle or oracle_keeper(cfg)
    if on_target is None:
        on_target = replay(shot, cfg.field, cfg.robot, timeout_s=cfg.sim.shot_timeout_s).goal
    world = oracle_world(cfg.field, cfg.robot, oracle, shot, physics_dt_ns=int(cfg.sim.physics_dt_ms * 1e6))
    return oracle.play(world, shot, on_target, cfg.sim.shot_timeout_s), on_target


def run_oracle(cfg, shots, progress=None, on_target: dict[int, bool] | None = None) -> MatchResult:
    """Every shot by the oracle; ``progress(done, total, result)`` after each."""
    result = MatchResult(clock="lockstep", processes=False, seed=cfg.sim.seed)
    oracle, wall0 = oracle_keeper(cfg), time.monotonic()
    suite = as_suite(shots)
    for i, shot in enumerate(suite):
        done, on = play_oracle(cfg, shot, oracle, (on_target or {}).get(shot.index))
        result.kicks_fired += done.kicks
        rec = ShotRecord(index=i, kind=shot.cls, from_m=tuple(shot.shot.from_m),
                         velocity_mps=tuple(shot.shot.velocity_mps), on_target=on,
                         outcome=done.outcome.result, end=done.outcome.reason,
                         duration_s=done.outcome.duration_s, ball_path=done.ball_path,
                         keeper_path=done.keeper_path)
        result.shots.append(rec)
        if progress:
            progress(i + 1, len(suite), result)
    result.wall_s = time.monotonic() - wall0
    return result
