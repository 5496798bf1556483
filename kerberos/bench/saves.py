"""``kerberos bench saves``: the saves suite played by the seed's keeper, the project's and the oracle.

The suite (``kerberos.sim.suite``) is fixed by its seed; ``--shots N`` plays a stratified
part of it. The two stack keepers play it in lockstep matches of their own, in worker
processes (one each, with robot names of their own: these machines have two cores), the
oracle (``kerberos.sim.oracle``, no cameras, no stack) in this process meanwhile. Each
shot's "on target" is decided once, by a keeper-less replay, and handed to all three.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import queue
import resource
import signal
import tempfile
import time
import traceback
import uuid
from pathlib import Path
from typing import Callable

from kerberos import config as config_mod
from kerberos.sim.suite import build_suite, play_order, stratified
from kerberos.stack.signals import STOP_SIGNALS

STACK_KEEPERS = ("seed", "project")
# the oracle also plays the suite holding still this long after each shot: what a keeper that
# needs that long to see a shot and start could save at best (the stack's own: docs/decisions.md)
REACTIONS_S = (0.1, 0.2, 0.3)
KEEPERS = (*STACK_KEEPERS, "oracle")
POLL_S = 0.2
FLOOR_N = 300  # timings of the floor before and after the suite
STOP_GRACE_S = 5.0


VISION_FILES = ("stereo_calibration", "fisheye_calibration", "color_table")


def bench_config(seed: int, keeper: str | None = None, robot: str | None = None, base=None,
                 vision: dict[str, str] | None = None):
    """The config a bench match runs with: the suite's seed, no flank robots (the suite places its own).

    ``vision``: the team's vision files (``team_vision``), ``{name: path}`` of ``VISION_FILES``.
    """
    from kerberos.sim.keepers import stack_overrides

    over = {"sim.seed": seed, "sim.opponents": 0, **{f"vision.{k}": v for k, v in (vision or {}).items()}}
    if keeper is not None:
        over.update(stack_overrides(keeper))
    if robot is not None:
        over["bus.robot"] = robot
    cfg = base if base is not None else config_mod.load(None, {})
    data = config_mod.to_dict(cfg)
    for dotted, value in over.items():
        section, _, name = dotted.partition(".")
        data[section][name] = value
    return config_mod.build(config_mod.KerberosConfig, data, "")


def _shot_row(rec, suite_index: int, stats: dict | None = None) -> dict:
    return {"index": suite_index, "cls": rec.kind, "outcome": rec.outcome, "end": rec.end,
            "on_target": rec.on_target, "duration_s": round(rec.duration_s, 3),
            "ball_path": [tuple(round(v, 3) for v in p[1:]) for p in rec.ball_path],
            "keeper_path": [tuple(round(v, 3) for v in p[1:]) for p in rec.keeper_path], **(stats or {})}


def team_vision(seed: int, workdir: Path, say: Callable[[str], None] = lambda text: None) -> dict[str, str]:
    """The vision files a team has for the bench hall's robot and light, as ``kerberos sim`` gives
    its stack (``kerberos.sim.team_calibration``): without them a toleranced robot's stereo pair
    is uncalibrated (its rays pass apart) and the colour table is not the hall's."""
    from kerberos.sim.team_calibration import for_match

    v = for_match(bench_config(seed), workdir, say).vision
    return {k: getattr(v, k) for k in VISION_FILES if getattr(v, k)}


def _worker(keeper: str, seed: int, shots, on_target: dict, robot: str, vision: dict, out) -> None:
    """One stack keeper's match over ``shots`` (a worker process); reports on ``out``."""
    from kerberos.sim.match import run_match
    from kerberos.sim.suite_play import SuitePlay
    from kerberos.stack.signals import run_command

    try:
        cfg = bench_config(seed, keeper, robot, vision=vision)
        plays: list[SuitePlay] = []

        def make(*args):
            plays.append(SuitePlay(*args, on_target=on_target))
            return plays[-1]

        def progress(done, total, _result):
            out.put(("progress", keeper, done, total))

        async def play() -> int:
            t0, c0 = time.monotonic(), time.process_time()
            result = await run_match(cfg, shots, progress, play=make)
            summary, stats = result.summary(), plays[0].shot_stats
            out.put(("done", keeper, {
                "shots": [_shot_row(r, shots[r.index].index, stats[shots[r.index].index]) for r in result.shots],
                "wall_s": round(time.monotonic() - t0, 1), "cpu_s": round(time.process_time() - c0, 1),
                "stereo": summary["stereo"], "lockstep_timeouts": summary["lockstep_timeouts"],
                "line_fits": _line_fits(summary),
                "situations": summary["situations"], "robot": robot}))
            return 0

        run_command(play)
    except BaseException:  # noqa: BLE001 - the parent reports it
        out.put(("error", keeper, traceback.format_exc()))
    finally:
        # what it had to say is said: a stop from here on (the parent's, once it has every
        # result) ends the process at once and quietly, not by a KeyboardInterrupt raised from
        # the early handler run_command has put back, which multiprocessing prints
        for sig in STOP_SIGNALS:
            signal.signal(sig, signal.SIG_DFL)


def _line_fits(summary: dict) -> dict:
    """The self-localisation's counts (the RPS's health): fits used, refused, none; searches of a lost keeper."""
    figures = summary["health"].get("rps", {}).get("figures", {})
    return {k: int(figures[k]) for k in ("fits_used", "fits_refused", "fits_none", "reopened", "searches", "relocalised")
            if k in figures}


def _oracle(seed: int, shots, on_target: dict, poll: Callable[[], None], progress) -> dict:
    from kerberos.sim.oracle_match import play_oracle, oracle_keeper
    from kerberos.sim.results import ShotRecord

    cfg = bench_config(seed)
    oracle = oracle_keeper(cfg)
    rows, t0, c0 = [], time.monotonic(), time.process_time()
    for i, shot in enumerate(shots):
        done, on = play_oracle(cfg, shot, oracle, on_target[shot.index])
        rec = ShotRecord(index=i, kind=shot.cls, from_m=shot.shot.from_m, velocity_mps=shot.shot.velocity_mps,
                         on_target=on, outcome=done.outcome.result, end=done.outcome.reason,
                         duration_s=done.outcome.duration_s, ball_path=done.ball_path, keeper_path=done.keeper_path)
        rows.append(_shot_row(rec, shot.index, {"kicks_fired": done.kicks, "plans_tried": done.plans_tried}))
        progress("oracle", i + 1, len(shots))
        poll()
    reactions = {}
    for reaction in REACTIONS_S:
        late = oracle_keeper(cfg, reaction)
        saved = []
        for shot in shots:
            if on_target[shot.index]:
                done, _ = play_oracle(cfg, shot, late, True)
                if done.outcome.result == "saved":
                    saved.append(shot.index)
            poll()
        reactions[f"{reaction:g}"] = saved
    # the shots with robots standing in them, by an oracle that learns a deflection at the touch
    blind, blind_saved, blind_of = oracle_keeper(cfg, deflection_blind=True), [], []
    for shot in shots:
        if on_target[shot.index] and shot.robots:
            blind_of.append(shot.index)
            done, _ = play_oracle(cfg, shot, blind, True)
            if done.outcome.result == "saved":
                blind_saved.append(shot.index)
            poll()
    return {"shots": rows, "reaction_saves": reactions, "blind_saves": blind_saved, "blind_of": blind_of,
            "wall_s": round(time.monotonic() - t0, 1), "cpu_s": round(time.process_time() - c0, 1)}


def run(seed: int = 1, n_shots: int | None = None, progress: Callable[[str, int, int], None] | None = None,
        keepers: tuple[str, ...] = KEEPERS, say: Callable[[str], None] = lambda text: None) -> dict:
    """Play the suite; returns what ``kerberos.bench.saves_report`` summarises.

    ``say``: a line for each step that takes time before the shots (the team's calibration).
    """
    import numpy as np

    from kerberos.bench.pipeline import floor_times_us

    before = float(np.median(floor_times_us(FLOOR_N)))
    with tempfile.TemporaryDirectory(prefix="kerberos-bench-saves-") as tmp:
        vision = team_vision(seed, Path(tmp), say) if any(k in STACK_KEEPERS for k in keepers) else {}
        result = _run(seed, n_shots, progress or (lambda *a: None), keepers, vision)
    # the machine's speed, the same floor as ``kerberos bench render``'s, before and after
    result["floor_us"] = [round(before, 1), round(float(np.median(floor_times_us(FLOOR_N))), 1)]
    return result


def _run(seed: int, n_shots: int | None, progress: Callable[[str, int, int], None], keepers: tuple[str, ...],
         vision: dict[str, str]) -> dict:
    from kerberos.sim.replay import replay

    wall0 = time.monotonic()
    cfg = bench_config(seed)
    suite = build_suite(seed, cfg.field)
    shots = play_order(stratified(suite, n_shots))
    on_target = {s.index: replay(s, cfg.field, cfg.robot, timeout_s=cfg.sim.shot_timeout_s).goal for s in shots}
    ctx = mp.get_context("spawn")
    out = ctx.Queue()
    tag = uuid.uuid4().hex[:6]
    procs = {k: ctx.Process(target=_worker, args=(k, seed, shots, on_target, f"bench_saves_{k}_{tag}", vision, out),
                            name=f"saves-{k}", daemon=True) for k in keepers if k in STACK_KEEPERS}
    results: dict[str, dict] = {}
    errors: dict[str, str] = {}

    def poll(block: bool = False) -> None:
        while True:
            try:
                kind, keeper, *rest = out.get(timeout=POLL_S) if block else out.get_nowait()
            except queue.Empty:
                return
            if kind == "progress":
                progress(keeper, *rest)
            elif kind == "done":
                results[keeper] = rest[0]
            else:
                errors[keeper] = rest[0]
            block = False

    try:
        for p in procs.values():
            p.start()
        if "oracle" in keepers:
            results["oracle"] = _oracle(seed, shots, on_target, poll, progress)
        while any(k not in results and k not in errors for k in procs):
            poll(block=True)
            for k, p in procs.items():
                if not p.is_alive() and k not in results and k not in errors:
                    poll()
                    if k not in results:
                        errors[k] = f"worker exited with code {p.exitcode}"
    finally:
        # workers that have reported end by themselves; the rest (a stop, an error) are stopped
        done = all(k in results for k in procs)
        _stop(procs.values(), [f"kerberos-bench_saves_{k}_{tag}-" for k in procs], STOP_GRACE_S if done else 0.0)
    if errors:
        raise RuntimeError("; ".join(f"{k}: {v.strip().splitlines()[-1]}" for k, v in errors.items()))
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return {"seed": seed, "shots": len(shots), "suite_size": len(suite), "classes": sorted({s.cls for s in shots}),
            "per_shot_suite": [{"index": s.index, "cls": s.cls, "on_target": on_target[s.index]} for s in shots],
            "keepers": results, "wall_s": round(time.monotonic() - wall0, 1),
            "vision": {k: Path(v).name for k, v in vision.items()},
            "cpu_s_children": round(usage.ru_utime + usage.ru_stime, 1), "cores": os.cpu_count()}


def _stop(procs, ring_prefixes, settle_s: float = 0.0) -> None:
    """Stop the workers (SIGTERM: their cleanup runs), then remove any rings they left.
    ``settle_s``: first wait this long for them to end by themselves (they have reported)."""
    deadline = time.monotonic() + settle_s
    for p in procs:
        if p.pid is not None:
            p.join(max(0.0, deadline - time.monotonic()))
    for p in procs:
        if p.is_alive():
            p.terminate()
    deadline = time.monotonic() + STOP_GRACE_S
    for p in procs:
        if p.pid is None:  # never started (the start itself failed): nothing to join
            continue
        p.join(max(0.0, deadline - time.monotonic()))
        if p.is_alive():
            p.kill()
            p.join()
    from kerberos.io.frames import cleanup_stale

    for prefix in ring_prefixes:
        cleanup_stale(prefix=prefix)

