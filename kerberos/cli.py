"""The ``kerberos`` command: sim, run, watch, bench, and the internal ``actor``."""

from __future__ import annotations

import argparse
import asyncio
import json
import logging
import sys
from pathlib import Path

from kerberos import config as config_mod


def _bus_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                   help="zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable)")
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="zenoh endpoint to connect to (repeatable)")
    p.add_argument("--config", type=Path, help="TOML config (defaults are embedded)")


def _load_config(args, extra: dict) -> config_mod.KerberosConfig:
    text = args.config.read_text() if getattr(args, "config", None) else None
    over = dict(extra)
    if args.listen:
        over["bus.listen"] = args.listen
    if args.connect:
        over["bus.connect"] = args.connect
    return config_mod.load(text, over)


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="kerberos", description="Kerberos, a RoboCup middle-size goalkeeper")
    ap.add_argument("-v", "--verbose", action="store_true")
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("sim", help="play a simulated match with the real stack")
    s.add_argument("--shots", type=int)
    s.add_argument("--seed", type=int)
    s.add_argument("--clock", choices=("lockstep", "realtime"))
    s.add_argument("--processes", action="store_true", help="one process per actor")
    s.add_argument("--scenario", type=Path, help='JSON file {"shots": [{"from_m": [..], "velocity_mps": [..]}]}')
    s.add_argument("--json", type=Path, help="write the figures as JSON")
    s.add_argument("--report", type=Path, help="write a PNG of the field with shot and keeper paths")
    s.add_argument("--log-dir", type=Path, help="actor process logs (with --processes)")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    _bus_flags(s)
    r = sub.add_parser("run", help="run the robot stack (the daemon's command)")
    _bus_flags(r)
    w = sub.add_parser("watch", help="print the stack's traffic (decisions, world state) as JSON lines")
    w.add_argument("--robot", default="kerberos")
    w.add_argument("--topics", default="decision,world_state")
    w.add_argument("--count", type=int, default=0, help="stop after this many messages (0: never)")
    _bus_flags(w)
    b = sub.add_parser("bench", help="benchmarks, as ratios to a floor measured in the same run")
    b.add_argument("what", choices=("frames", "vision", "render", "predict"))
    b.add_argument("--frames", type=int, default=300)
    b.add_argument("--shots", type=int, default=400, help="predict: simulated shots")
    b.add_argument("--seed", type=int, default=11, help="predict: seed of the shots and the noise")
    b.add_argument("--json", type=Path, help="predict: write the figures as JSON")
    b.add_argument("--png", type=Path, help="predict: write error against time to impact as PNG")
    b.add_argument("--timing-points", type=int, default=2000, help="predict: points per cost measurement")
    a = sub.add_parser("actor", help=argparse.SUPPRESS)
    a.add_argument("name")
    a.add_argument("--config-json", required=True)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(asctime)s %(name)s %(levelname)s %(message)s")
    try:
        return {"sim": _sim, "run": _run, "watch": _watch, "bench": _bench, "actor": _actor}[args.cmd](args)
    except config_mod.ConfigError as exc:
        print(f"kerberos: config error: {exc}", file=sys.stderr)
        return 2


def _sim(args) -> int:
    from kerberos.io.frames import FrameRingBusy
    from kerberos.sim.match import Match
    from kerberos.sim.results import draw_report, format_table
    from kerberos.sim.shots import load_scenario, seeded_shots

    extra = {k: v for k, v in (("sim.shots", args.shots), ("sim.seed", args.seed),
                               ("launch.clock", args.clock)) if v is not None}
    if args.processes:
        extra["launch.processes"] = True
    cfg = _load_config(args, extra)
    if args.scenario:
        try:
            shots = load_scenario(json.loads(args.scenario.read_text()), cfg.field)
        except (OSError, ValueError) as exc:
            print(f"kerberos: scenario {args.scenario}: {exc}", file=sys.stderr)
            return 2
    else:
        shots = seeded_shots(cfg.sim.shots, cfg.sim.seed, cfg.field)
    if args.log_dir:
        args.log_dir.mkdir(parents=True, exist_ok=True)
    progress = None if args.quiet else _progress_bar
    try:
        result = asyncio.run(Match(cfg, shots, progress, args.log_dir).run())
    except FrameRingBusy as exc:
        print(f"kerberos: another match or stack runs as robot {cfg.bus.robot!r} on this host ({exc}); "
              "stop it or choose another bus.robot", file=sys.stderr)
        return 1
    if progress:
        print(file=sys.stderr)
    summary = result.summary()
    print(format_table(summary))
    if args.json:
        result.write_json(args.json)
    if args.report:
        draw_report(result, cfg.field, args.report)
    return 0


def _progress_bar(done: int, total: int, result) -> None:
    width = 30
    fill = int(width * done / max(total, 1))
    s = result.summary()
    sys.stderr.write(f"\r[{'#' * fill}{'.' * (width - fill)}] {done}/{total} shots  "
                     f"saves {s['saves']}  goals {s['goals']}  off target {s['off_target']}")
    sys.stderr.flush()


def _progress_line(text: str) -> None:
    sys.stderr.write(f"\r{text:<60}")
    sys.stderr.flush()


def _run(args) -> int:
    from kerberos.io.daemon import run_robot

    return asyncio.run(run_robot(_load_config(args, {})))


def _watch(args) -> int:
    from kerberos.io.watch import watch

    cfg = _load_config(args, {"bus.robot": args.robot})
    return asyncio.run(watch(cfg, args.topics.split(","), args.count))


def _bench(args) -> int:
    if args.what == "predict":
        from kerberos.bench import predict, predict_plot, predict_report

        result = predict.run(n_shots=args.shots, seed=args.seed, timing_points=args.timing_points,
                             progress=_progress_line)
        sys.stderr.write("\n")
        print(predict_report.format_table(result))
        if args.json:
            predict_report.write_json(result, args.json)
        if args.png:
            predict_plot.draw(result, args.png)
        return 0
    if args.what == "frames":
        from kerberos.bench.frames import format_table, run

        print(format_table(run(n_frames=args.frames)))
    else:
        from kerberos.bench.pipeline import format_table, run

        print(format_table(run(n_frames=args.frames, parts=(args.what,))))
    return 0


def _actor(args) -> int:
    from kerberos.io.launch import actor_process_main

    return actor_process_main(args.name, args.config_json)
