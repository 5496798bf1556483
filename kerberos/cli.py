"""The ``kerberos`` command: sim, run, hall, watch, bench, and the internal ``actor``.

Every command stops within a second on SIGTERM or Ctrl-C with exit code 0 and no traceback
(``kerberos.stack.signals``). An error the user can cause (a config with a typo, a missing
file, a port in use, a bad endpoint) is one line naming the thing, exit code 2.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import sys
import time
from pathlib import Path

# One thread for numpy's BLAS in every process of ours, set before numpy loads: the per-frame
# matrices are tiny, and OpenBLAS's idle workers spin (measured: the simulated hall at 160% CPU
# with them, 75% without, on a 2-core machine). Child processes inherit it.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from kerberos.stack.signals import install_early_handlers, is_stop, run_command  # noqa: E402

install_early_handlers()  # first: a SIGTERM during the imports below is a quiet stop too

try:
    from kerberos.errors import UserError  # noqa: E402
except BaseException as exc:  # a stop while this module loads, before main() can catch it: quiet, exit 0
    if not is_stop(exc):
        raise
    raise SystemExit(0) from None


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not usage plus a line
        self.exit(2, f"kerberos: {message} (see kerberos --help)\n")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of seconds: {text!r}") from None
    if not 0.0 <= value <= 60.0:
        raise argparse.ArgumentTypeError(f"must be between 0 and 60 s, got {value:g}")
    return value


def _bus_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                   help="zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable; a TCP one "
                        "gets a UDP side on the same port)")
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="zenoh endpoint to connect to (repeatable)")
    p.add_argument("--config", type=Path, help="TOML config (defaults are embedded)")
    p.add_argument("--user", help="zenoh user name of this session (with --password-file)")
    p.add_argument("--password-file", type=Path, help="this session's password, or a users file with its line")


def _match_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--shots", type=_positive_int)
    p.add_argument("--seed", type=int)
    p.add_argument("--json", type=Path, help="write the figures as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="kerberos", description="Kerberos, a RoboCup middle-size goalkeeper")
    ap.add_argument("-v", "--verbose", action="store_true")
    sub = ap.add_subparsers(dest="cmd", required=True, parser_class=_Parser)
    s = sub.add_parser("sim", help="play a simulated match with the real stack")
    _match_flags(s)
    s.add_argument("--clock", choices=("lockstep", "realtime"))
    s.add_argument("--processes", action="store_true", help="one process per actor")
    s.add_argument("--scenario", type=Path, help='JSON file {"shots": [{"from_m": [..], "velocity_mps": [..]}]}')
    s.add_argument("--report", type=Path, help="write a PNG of the field with shot and keeper paths")
    s.add_argument("--log-dir", type=Path, help="actor process logs (with --processes)")
    s.add_argument("--open", action="store_true",
                   help="serve the match without authentication (for generic zenoh tools): anyone may command it")
    s.add_argument("--keeper", choices=("seed", "project", "oracle"), default="project",
                   help="who keeps: the stack with the seed's decisions or the project's, or the simulator's oracle")
    _bus_flags(s)
    r = sub.add_parser("run", help="run the robot stack (the daemon's command)")
    r.add_argument("--processes", action="store_true", help="one process per actor (also: launch.processes)")
    _bus_flags(r)
    h = sub.add_parser("hall", help="run only the simulated hall; the stack runs with `kerberos run`")
    h.add_argument("--config-out", type=Path, required=True, help="write the stack's deploy file here")
    _match_flags(h)
    h.add_argument("--scenario", type=Path)
    _bus_flags(h)
    c = sub.add_parser("coach", help="the coach beside the field: a page with every robot, start and stop")
    c.add_argument("--http", metavar="HOST:PORT", help="where the page is served (default 127.0.0.1:8080)")
    c.add_argument("--headless", action="store_true", help="no page: measure what the coach sees")
    c.add_argument("--duration", type=float, metavar="S", help="stop after S seconds")
    c.add_argument("--json", type=Path, help="write what the coach saw, per robot, as JSON")
    c.add_argument("--command-every", type=float, metavar="S", help="send a harmless command (the score) every S s")
    _bus_flags(c)
    ro = sub.add_parser("router", help="a zenoh router for the team: robots and coaches meet here")
    _bus_flags(ro)
    w = sub.add_parser("watch", help="print the stack's traffic (decisions, world state) as JSON lines")
    w.add_argument("--robot", default="kerberos")
    w.add_argument("--topics", default="decision,world_state")
    w.add_argument("--count", type=int, default=0, help="stop after this many messages (0: never)")
    _bus_flags(w)
    _bench_parser(sub)
    _calibrate_parser(sub)
    a = sub.add_parser("actor", help=argparse.SUPPRESS)
    a.add_argument("name")
    a.add_argument("--parent-pid", type=int, required=True)
    return ap


def main(argv: list[str] | None = None) -> int:
    install_early_handlers()
    try:
        args = _parser().parse_args(argv)
        logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                            format="%(asctime)s %(name)s %(levelname)s %(message)s")
        commands = {"sim": _sim, "run": _run, "hall": _hall, "watch": _watch, "bench": _bench,
                    "calibrate": _calibrate, "coach": _coach, "router": _router, "actor": _actor}
        _check_outputs(args)
        return commands[args.cmd](args)
    except UserError as exc:
        print(f"kerberos: {exc}", file=sys.stderr)
        return 2
    except BaseException as exc:  # a stop signal, bare or wrapped (signals.is_stop): quiet, exit 0
        if is_stop(exc):
            return 0
        raise


# the options that name a file (or, ``bench saves --png``, a folder) a command writes
_OUTPUTS = {"json": "--json", "png": "--png", "error_png": "--error-png", "out": "--out", "report": "--report",
            "config_out": "--config-out"}


def _check_outputs(args) -> None:
    """Before any work: every output can be written; a missing folder above it is made.

    A bench or calibration can run for many minutes; a mistyped output path must not cost them.
    """
    for attr, flag in _OUTPUTS.items():
        path = getattr(args, attr, None)
        if not isinstance(path, Path):
            continue
        folder_wanted = args.cmd == "bench" and getattr(args, "what", None) == "saves" and attr == "png"
        if path.is_dir() and not folder_wanted:
            raise UserError(f"{flag} {path}: is a folder, not a file")
        if path.exists() and not path.is_dir() and folder_wanted:
            raise UserError(f"{flag} {path}: is a file, not a folder")
        parent = path.absolute().parent
        while not parent.exists():
            parent = parent.parent
        if not parent.is_dir():
            raise UserError(f"{flag} {path}: {parent} is not a folder")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise UserError(f"{flag} {path}: cannot write in {parent}")
        try:
            path.absolute().parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UserError(f"{flag} {path}: {exc.strerror or exc}") from None


def _load_config(args, extra: dict):
    from kerberos import config as config_mod

    over = dict(extra)
    if getattr(args, "listen", None):
        over["bus.listen"] = args.listen
    if getattr(args, "connect", None):
        over["bus.connect"] = args.connect
    if getattr(args, "user", None):
        over["bus.user"] = args.user
    if getattr(args, "password_file", None):
        over["bus.password_file"] = str(args.password_file)
    if getattr(args, "config", None):
        return config_mod.load_file(args.config, over)
    return config_mod.load(None, over)


def _match_config(args, extra: dict):
    extra = {**extra, **{k: v for k, v in (("sim.shots", args.shots), ("sim.seed", args.seed)) if v is not None}}
    return _load_config(args, extra)


def _shots(args, cfg):
    from kerberos.sim.shots import load_scenario, seeded_shots

    if not args.scenario:
        return seeded_shots(cfg.sim.shots, cfg.sim.seed, cfg.field)
    try:
        return load_scenario(json.loads(args.scenario.read_text()), cfg.field)
    except (OSError, ValueError) as exc:
        raise UserError(f"scenario {args.scenario}: {getattr(exc, 'strerror', None) or exc}") from None


def _sim(args) -> int:
    from kerberos.sim.match import run_match
    from kerberos.sim.results import draw_report

    from kerberos.sim.keepers import stack_overrides

    extra = {"launch.clock": args.clock} if args.clock else {}
    if args.processes:
        extra["launch.processes"] = True
    if args.open:
        extra["bus.open"] = True
    if args.keeper != "oracle":
        extra.update(stack_overrides(args.keeper))
    cfg = _match_config(args, extra)
    shots = _shots(args, cfg)
    if args.log_dir:
        args.log_dir.mkdir(parents=True, exist_ok=True)
    progress = None if args.quiet else _progress_bar
    if args.keeper == "oracle":
        return _sim_oracle(args, cfg, shots, progress)
    with _team_calibration(cfg, "sim", args.quiet) as cfg:

        async def play() -> int:
            result = await run_match(cfg, shots, progress, args.log_dir, args.verbose)
            _print_result(result, args, progress)
            if args.report:
                draw_report(result, cfg.field, args.report)
            return 0

        return run_command(play)


@contextlib.contextmanager
def _team_calibration(cfg, command: str, quiet: bool = False):
    """``cfg`` with the vision files a team has for the hall's robot and light (kerberos.sim.team_calibration);
    what is calibrated at the start lives in a folder removed when the command ends."""
    import tempfile

    from kerberos.sim.team_calibration import for_match

    def say(text: str) -> None:
        if not quiet:
            print(f"kerberos {command}: {text}", file=sys.stderr, flush=True)

    with tempfile.TemporaryDirectory(prefix="kerberos-team-calibration-") as tmp:
        yield for_match(cfg, Path(tmp), say)


def _sim_oracle(args, cfg, shots, progress) -> int:
    """``kerberos sim --keeper oracle``: the oracle plays the shots; no stack, no cameras."""
    from kerberos.sim.oracle_match import run_oracle
    from kerberos.sim.results import draw_report

    if args.processes or args.clock == "realtime":
        raise UserError("--keeper oracle plays without a stack: --processes and --clock realtime do not apply")
    result = run_oracle(cfg, shots, progress)
    _print_result(result, args, progress)
    if args.report:
        draw_report(result, cfg.field, args.report)
    return 0


def _print_result(result, args, progress) -> None:
    from kerberos.sim.results import format_table

    if progress:
        print(file=sys.stderr)
    print(format_table(result.summary()))
    if args.json:
        result.write_json(args.json)


def _hall(args) -> int:
    from kerberos.sim.match import run_hall

    cfg = _match_config(args, {"launch.clock": "realtime"})
    shots = _shots(args, cfg)

    def on_ready(hall) -> None:
        hall.write_deploy_file(args.config_out)
        print(f"kerberos hall: devices ready; run the stack with: kerberos run --config {args.config_out}",
              file=sys.stderr, flush=True)

    progress = None if args.quiet else _progress_bar
    with _team_calibration(cfg, "hall", args.quiet) as cfg:  # the deploy file names these files

        async def play() -> int:
            _print_result(await run_hall(cfg, shots, on_ready, progress), args, progress)
            return 0

        return run_command(play)


def _progress_bar(done: int, total: int, result) -> None:
    width = 30
    fill = int(width * done / max(total, 1))
    s = result.summary()
    sys.stderr.write(f"\r[{'#' * fill}{'.' * (width - fill)}] {done}/{total} shots  "
                     f"saves {s['saves']}  goals {s['goals']}  off target {s['off_target']}")
    sys.stderr.flush()


def _run(args) -> int:
    from kerberos.stack.daemon import run_robot

    cfg = _load_config(args, {"launch.processes": True} if args.processes else {})
    return run_command(lambda: run_robot(cfg, args.verbose))


def _coach(args) -> int:
    from kerberos.stack.coach import run_coach

    extra = {k: v for k, v in (("coach.http", args.http), ("coach.duration_s", args.duration),
                               ("coach.command_every_s", args.command_every)) if v is not None}
    if args.headless:
        extra["coach.headless"] = True
    if args.json and not args.headless:
        raise UserError("--json goes with --headless")
    cfg = _load_config(args, extra)
    return run_command(lambda: run_coach(cfg, args.json))


def _router(args) -> int:
    from kerberos.stack.coach import run_router

    cfg = _load_config(args, {})
    return run_command(lambda: run_router(cfg))


def _watch(args) -> int:
    from kerberos.stack.watch import watch

    cfg = _load_config(args, {"bus.robot": args.robot})
    return run_command(lambda: watch(cfg, args.topics.split(","), args.count))


def _bench_parser(sub) -> None:
    b = sub.add_parser("bench", help="benchmarks, as ratios to a floor measured in the same run")
    what = b.add_subparsers(dest="what", required=True, parser_class=_Parser)
    for name, text in (("frames", "shared-memory ring against zenoh payloads"), ("render", "the simulator's cameras")):
        p = what.add_parser(name, help=text)
        p.add_argument("--frames", type=_positive_int, default=300)
    v = what.add_parser("vision", help="per-frame vision; --real: the ball finder on real footage")
    v.add_argument("--frames", type=_positive_int, default=300)
    v.add_argument("--real", type=Path, metavar="DIR",
                   help="also run the ball finder on real images NAME.jpg + NAME.txt (YOLO), recursively")
    v.add_argument("--table", type=Path, help="--real: colour table (kerberos calibrate colors)")
    v.add_argument("--classifier", type=Path, help="--real: ball classifier (kerberos calibrate ball)")
    v.add_argument("--json", type=Path, help="write the figures as JSON")
    v.add_argument("--png", type=Path, help="--real: draw the detections of a few images into a PNG")
    v.add_argument("--sim", action="store_true",
                   help="the stack's locators (configured by --config) on the hall's true robot, against truth")
    v.add_argument("--config", type=Path, help="--sim: TOML config (vision.* calibration files, sim.*)")
    v.add_argument("--positions", type=_positive_int, default=150, help="--sim: static ball positions per camera")
    v.add_argument("--error-png", type=Path, help="--sim: error against distance as PNG")
    v.add_argument("--no-speed", action="store_true", help="leave out the per-frame timing rows")
    lat = what.add_parser("latency", help="capture-to-serial-write of the daemon's commands, one process and one each")
    lat.add_argument("--shots", type=_positive_int, default=6, help="shots of each realtime match")
    lat.add_argument("--config", type=Path, help="TOML config of the matches")
    lat.add_argument("--json", type=Path, help="write the figures as JSON")
    pr = what.add_parser("predict", help="track prediction: cost per update and crossing/landing errors")
    pr.add_argument("--shots", type=_positive_int, default=400, help="simulated shots")
    pr.add_argument("--seed", type=int, default=11, help="seed of the shots and the noise")
    pr.add_argument("--json", type=Path, help="write the figures as JSON")
    pr.add_argument("--png", type=Path, help="write error against time to impact as PNG")
    pr.add_argument("--timing-points", type=_positive_int, default=2000, help="points per cost measurement")
    pr.add_argument("--pre-kick-s", type=_seconds,
                    help="seconds of the ball lying at the kick point seen before each shot (default 0.5; 0: seen from the kick)")
    sv = what.add_parser("saves", help="the saves suite: the seed's keeper, the project's and the oracle")
    sv.add_argument("--seed", type=int, default=1, help="seed of the suite")
    sv.add_argument("--shots", type=_positive_int, help="play a stratified part of the suite")
    sv.add_argument("--json", type=Path, help="write the figures as JSON")
    sv.add_argument("--png", type=Path, metavar="DIR", help="write a PNG per class and a summary chart into DIR")


def _bench(args) -> int:
    if args.what == "frames":
        from kerberos.bench.frames import format_table, run

        print(format_table(run(n_frames=args.frames)))
    elif args.what == "render":
        from kerberos.bench.pipeline import format_table, run

        print(format_table(run(n_frames=args.frames, parts=(args.what,))))
    else:
        return {"latency": _bench_latency, "vision": _bench_vision, "predict": _bench_predict,
                "saves": _bench_saves}[args.what](args)
    return 0


def _bench_predict(args) -> int:
    from kerberos.bench import predict, predict_plot, predict_report

    result = predict.run(n_shots=args.shots, seed=args.seed, timing_points=args.timing_points,
                         progress=_progress_line,
                         pre_kick_s=predict.PRE_KICK_S if args.pre_kick_s is None else args.pre_kick_s)
    sys.stderr.write("\n")
    print(predict_report.format_table(result))
    if args.json:
        predict_report.write_json(result, args.json)
    if args.png:
        predict_plot.draw(result, args.png)
    return 0


def _bench_saves(args) -> int:
    from kerberos.bench import saves, saves_report

    done: dict[str, tuple[int, int]] = {}
    wall0 = time.monotonic()

    def progress(keeper: str, n: int, total: int) -> None:
        done[keeper] = (n, total)
        all_n, all_total = sum(v[0] for v in done.values()), sum(v[1] for v in done.values())
        fill = int(30 * all_n / max(all_total, 1))
        parts = "  ".join(f"{k} {v[0]}/{v[1]}" for k, v in done.items())
        sys.stderr.write(f"\r[{'#' * fill}{'.' * (30 - fill)}] {parts}  {time.monotonic() - wall0:.0f} s ")
        sys.stderr.flush()

    def say(text: str) -> None:
        print(f"kerberos bench saves: {text}", file=sys.stderr, flush=True)

    result = saves.run(seed=args.seed, n_shots=args.shots, progress=progress, say=say)
    sys.stderr.write("\n")
    summary = saves_report.summary(result)
    print(saves_report.format_table(summary))
    if args.json:
        saves_report.write_json(summary, args.json)
    if args.png:
        from kerberos.bench import saves_plot

        saves_plot.draw_all(result, summary, args.png)
    return 0


def _progress_line(text: str) -> None:
    sys.stderr.write(f"\r{text:<60}")
    sys.stderr.flush()


def _bench_latency(args) -> int:
    from kerberos.bench import latency

    cfg = _load_config(args, {} if args.config else {"bus.robot": "bench_latency"})

    async def bench() -> int:
        r = await latency.run(cfg, args.shots, lambda what: print(f"kerberos bench latency: {what}",
                                                                   file=sys.stderr, flush=True))
        print(latency.format_table(r))
        _write_json(args.json, r)
        return 0

    return run_command(bench)


def _bench_vision(args) -> int:
    from kerberos.bench import pipeline
    from kerberos.io import datasets as ds

    if (args.table or args.classifier or args.png) and not args.real:
        raise UserError("--table, --classifier and --png go with --real DIR")
    table = ds.load_color_table(args.table) if args.table else None
    classifier = ds.load_ball_classifier(args.classifier) if args.classifier else None
    out: dict = {}
    if args.real:
        from kerberos.bench import real

        if table is None:
            raise UserError("--real needs --table (a colour table from kerberos calibrate colors)")
        r = real.run(args.real, table, classifier, _progress("images"))
        print(real.format_result(r["result"]))
        out.update(r["result"])
        if args.png and r["drawn"]:
            ds.write_png(args.png, real.mosaic(r["drawn"]))
        print()
    if args.sim:
        from kerberos.bench import vision_sim

        with _team_calibration(_load_config(args, {}), "bench vision") as cfg:
            r = vision_sim.run(cfg, args.positions, max(1, args.positions // 4), _progress("frames"))
        print(vision_sim.format_result(r))
        if args.error_png:
            vision_sim.draw(r, args.error_png)
        out.update({k: v for k, v in r.items() if k != "_points"})
        print()
    if not args.no_speed:
        print(pipeline.format_table(pipeline.run(n_frames=args.frames, parts=("vision",))))
        print()
        speed = pipeline.speed_summary(pipeline.speed(args.frames, table, classifier))
        print(pipeline.format_speed(speed))
        out["speed_640x480"] = speed
    _write_json(args.json, out)
    return 0


def _calibrate_parser(sub) -> None:
    c = sub.add_parser("calibrate", help="calibrate the stereo rig, colour tables and the ball classifier")
    what = c.add_subparsers(dest="what", required=True, parser_class=_Parser)
    st = what.add_parser("stereo", help="stereo rig from chessboard pairs leftNN/rightNN")
    st.add_argument("dir", type=Path, nargs="?", help="the pairs (with --sim: where the hall's pairs are written)")
    st.add_argument("--board", default="9x6", help="inner corners COLSxROWS (default 9x6)")
    st.add_argument("--square", type=float, help="side of a square; lengths come out in its unit (--sim: 0.06 m)")
    st.add_argument("--poses", type=Path, help="JSON of known board places: also measure the head's pose (metres)")
    st.add_argument("--out", type=Path, required=True, help="calibration file (JSON) for vision.stereo_calibration")
    st.add_argument("--json", type=Path, help="write the summary (rms, baseline, pairs) as JSON")
    _sim_calib_flags(st)
    st.add_argument("--pairs", type=_positive_int, default=24, help="--sim: chessboard pairs to take")
    co = what.add_parser("colors", help="colour tables (RGB-set and HSV) from labelled images")
    src = co.add_mutually_exclusive_group(required=True)
    src.add_argument("--yolo", type=Path, metavar="DIR", help="images with YOLO boxes; class 0 is the ball")
    src.add_argument("--boxes", type=Path, metavar="JSON", help='rectangles {"image": [{"color", "box"}]}')
    src.add_argument("--masks", type=Path, nargs=2, metavar=("IMAGES", "MASKS"), help="label images NAME.png")
    src.add_argument("--sim", action="store_true", help="the hall's own frames under its light (sim.seed)")
    co.add_argument("--config", type=Path, help="--sim: TOML config of the hall")
    co.add_argument("--seed", type=int, help="--sim: the hall's seed (its light)")
    co.add_argument("--frames", type=_positive_int, default=24, help="--sim: frames to calibrate from")
    co.add_argument("--test", type=Path, metavar="DIR",
                    help="held-back YOLO images (default: every fourth labelled image is held back)")
    co.add_argument("--method", choices=("rgb-set", "hsv"), default="rgb-set", help="the table written to --out")
    co.add_argument("--background-weight", type=float, default=30.0,
                    help="RGB-set: how much more likely than the background a colour must be (lower: more generous)")
    co.add_argument("--out", type=Path, required=True, help="colour table (.npz) for vision.color_table")
    co.add_argument("--json", type=Path, help="write the accuracies as JSON")
    co.add_argument("--png", type=Path, help="accuracy chart under light changes")
    fe = what.add_parser("fisheye", help="fisheye model (seed's polar or OpenCV's) from balls at known places")
    fe.add_argument("dir", type=Path, nargs="?", help="positions.json and its images (with --sim: written here)")
    fe.add_argument("--model", choices=("polar", "opencv"), default="opencv", help="the model written to --out")
    fe.add_argument("--table", type=Path, help="colour table (default: the HSV table)")
    fe.add_argument("--out", type=Path, required=True, help="calibration file (JSON) for vision.fisheye_calibration")
    fe.add_argument("--json", type=Path, help="write both models' held-back errors as JSON")
    _sim_calib_flags(fe)
    fe.add_argument("--views", type=_positive_int, default=120, help="--sim: balls to place")
    ba = what.add_parser("ball", help="ball classifier of the colour candidates, from YOLO-labelled images")
    ba.add_argument("--yolo", type=Path, required=True, metavar="DIR")
    ba.add_argument("--table", type=Path, required=True, help="colour table (kerberos calibrate colors)")
    ba.add_argument("--out", type=Path, required=True, help="classifier (.npz) for vision.ball_classifier")
    ba.add_argument("--json", type=Path, help="write the training figures as JSON")


def _sim_calib_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--sim", action="store_true", help="calibrate the simulated hall's robot from its own images")
    p.add_argument("--config", type=Path, help="--sim: TOML config of the hall (sim.robot_seed, sim.seed, ...)")
    p.add_argument("--seed", type=int, help="--sim: the hall's seed (sim.seed)")


def _sim_calib_config(args):
    return _load_config(args, {"sim.seed": args.seed} if args.seed is not None else {})


def _progress(what: str):
    def show(done: int, total: int, name: str) -> None:
        sys.stderr.write(f"\r{what} {done}/{total} {name:<24}")
        if done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()
    return show


def _write_json(path: Path | None, data: dict) -> None:
    if path:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, indent=1) + "\n")


def _calibrate(args) -> int:
    if args.what == "stereo":
        return _calibrate_stereo(args)
    if args.what == "fisheye":
        return _calibrate_fisheye(args)
    elif args.what == "colors":
        from kerberos.calib.colors import run_colors, run_colors_sim

        if args.sim:
            return run_colors_sim(args, _sim_calib_config(args), _progress("hall"), _write_json)
        return run_colors(args, _progress("images"), _write_json)
    else:
        from kerberos.calib.ball import run_ball

        return run_ball(args, _progress("images"), _write_json)
    return 0


def _calibrate_stereo(args) -> int:
    import tempfile

    from kerberos.calib.stereo import calibrate, calibrate_head, calibrate_sim, format_summary, parse_board
    from kerberos.io.datasets import save_stereo_calibration

    board = parse_board(args.board)
    if args.sim:
        with tempfile.TemporaryDirectory(prefix="kerberos-calib-") as tmp:
            summary = calibrate_sim(_sim_calib_config(args), args.dir or Path(tmp), args.out, args.pairs, board,
                                    args.square or 0.06, _progress("hall"), _progress("corners"))
    elif args.dir is None or args.square is None:
        raise UserError("calibrate stereo: give DIR and --square, or --sim")
    else:
        cal, summary = calibrate(args.dir, board, args.square, _progress("corners"))
        if args.poses is not None:
            cal, head = calibrate_head(cal, args.dir, args.poses, board, _load_config(args, {}).robot,
                                       summary["pairs_used"])
            summary.update(head)
        save_stereo_calibration(args.out, cal, {"pairs_used": summary["pairs_used"]})
    print(format_summary(summary))
    _write_json(args.json, summary)
    return 0


def _calibrate_fisheye(args) -> int:
    import tempfile

    from kerberos.calib.fisheye import calibrate_sim, fit_and_save, format_scores
    from kerberos.io import datasets as ds

    cfg = _sim_calib_config(args)
    table = ds.load_color_table(args.table) if args.table else None
    if args.sim:
        with tempfile.TemporaryDirectory(prefix="kerberos-calib-") as tmp:
            scores = calibrate_sim(cfg, args.dir or Path(tmp), args.out, args.views, args.model, table,
                                   _progress("hall"), _progress("images"))
    elif args.dir is None:
        raise UserError("calibrate fisheye: give DIR (positions.json and images) or --sim")
    else:
        scores = fit_and_save(cfg, args.dir, args.out, args.model, table, _progress("images"))
    print(format_scores(scores, args.model))
    _write_json(args.json, scores)
    return 0


def _actor(args) -> int:
    from kerberos.stack.launch import actor_process_main

    return actor_process_main(args.name, args.parent_pid)
