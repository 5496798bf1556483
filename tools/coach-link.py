#!/usr/bin/env python3
"""The coach's link on the sessions alone, without a match (issue 5, docs/network.md).

A robot's bus in one network namespace publishes RobotViews at 25 Hz on its coach topic; a
coach's bus (the coach's own settings, ``start_over_if_unheard``) in the other namespace hears
them while nftables drops ``--loss`` % of the packets into each. Two measurements:

- ``join``: coaches started one after another during the loss, ``--trials`` of them; each
  reports the time from opening its session (zenoh's 0.5 s scouting delay included) to its
  first view, or ``inf`` after 15 s (``/N``: started over N times; ``s``: a racing session
  heard first); ``--separate K`` starts K coach processes together and counts the first;
- ``stay``: one coach joins on a clean link, then ``--seconds`` of loss; the views' ages
  (one host clock) and how often a UDP link went down, on either side.

Needs root (namespaces, nftables); uses the fault tests' ``tests/support/netns.py``.

    sudo python tools/coach-link.py join --trials 120 --loss 30
    sudo python tools/coach-link.py join --trials 120 --coach '{"open_timeout_ms": 250}' --robot '{"open_timeout_ms": 250}'
    sudo python tools/coach-link.py join --trials 120 --coach '{"join_race": 1}'   # one session per coach
    sudo python tools/coach-link.py join --trials 50 --after 5 --coach '{"connect_udp_only": true, "join_race": 4}'   # UDP sides alone
    sudo python tools/coach-link.py join --trials 70 --coach '{"join_race": 1}' --separate 3 --logs /tmp/slow
    sudo python tools/coach-link.py stay --seconds 60 --coach '{"keep_alives_per_lease": 4}' --robot '{"keep_alives_per_lease": 4}'
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

LOGGING = r"""
import logging
logging.basicConfig(level=logging.INFO, format="%(created).3f %(message)s")  # the bus logs its links going up and down
"""

ROBOT = LOGGING + r"""
import asyncio, json, sys, time
from kerberos.io.bus import Bus, BusConfig
from tests.support.messages import robot_view

async def main():
    async with Bus(BusConfig(robot="r1", listen=(sys.argv[1],), **json.loads(sys.argv[2]))) as bus:
        print("up", flush=True)
        seq = 0
        while True:
            seq += 1
            bus.publish("coach_view", robot_view("r1", seq=seq, t_ns=time.time_ns()))
            await asyncio.sleep(0.04)

asyncio.run(main())
"""

COACH = LOGGING + r"""
import asyncio, json, sys, time
from kerberos.io import keys
from kerberos.io.bus import Bus, BusConfig, Inbox

async def main():
    t0 = time.monotonic()
    logging.info("coach opens its session")
    cfg = BusConfig(robot="coach", connect=(sys.argv[1],), start_over_if_unheard=True, **json.loads(sys.argv[2]))
    stay_s = float(sys.argv[3])  # 0: report the first view (join); else every view's age for this long
    after_s = float(sys.argv[4]) if len(sys.argv) > 4 else 0.0  # join: then the ages of this long's views
    async def watch_loop():  # a view can come late because this loop could not run: logged beside them
        last = time.monotonic()
        while True:
            await asyncio.sleep(0.05)
            now = time.monotonic()
            if now - last > 0.25:
                logging.info("the coach's loop stood still %.3f s", now - last - 0.05)
            last = now

    watcher = asyncio.get_running_loop().create_task(watch_loop())  # held: the loop keeps only a weak reference
    async with Bus(cfg) as bus:
        views, ages, last_seq, joined = Inbox(), [], 0, None
        bus.subscribe("coach_view", views, robot=keys.ANY_ROBOT)
        while time.monotonic() - t0 < (stay_s or 15.0 + after_s):
            while len(views):
                v = (await views.get())[2]
                if v.seq > last_seq:  # as the coordinator: an older view than the one shown is dropped
                    last_seq = v.seq
                    if stay_s or joined is not None:
                        ages.append((time.time_ns() - v.t_ns) / 1e9)
                        if ages[-1] > 0.3:  # what came old, beside the links' log lines
                            logging.info("old view: seq %d, %.3f s old", v.seq, ages[-1])
                    joined = joined or time.monotonic() - t0
            if not stay_s and joined is not None and time.monotonic() - t0 >= joined + after_s:
                if after_s:  # the oldest view after joining
                    print(f"AFTER {max(ages) if ages else 0:.3f}", flush=True)
                print(f"RESULT {joined:.3f} {bus.start_overs}{'s' * bus.joined_by_spare}", flush=True)
                return
            await asyncio.sleep(0.005)
        print(f"RESULT {json.dumps(ages) if stay_s else 'inf'} {bus.start_overs}", flush=True)

asyncio.run(main())
"""


def _env(argv: list[str]) -> list[str]:
    return ["env", f"PYTHONPATH={ROOT}", sys.executable, *argv]


def _result(stdout: str) -> list[str]:
    return next((ln.split(" ", 1)[1].rsplit(" ", 1) for ln in stdout.splitlines() if ln.startswith("RESULT ")),
                ["inf", "?"])


def _udp_downs(log: str, t0: float, t1: float) -> int:
    """UDP links that went down between t0 and t1 (time.time()), by the bus's log lines."""
    n = 0
    for ln in log.splitlines():
        stamp, _, text = ln.partition(" ")
        try:
            n += text.startswith("link down: udp/") and t0 <= float(stamp) < t1
        except ValueError:
            pass
    return n


def _pct(xs: list[float], q: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, int(q * len(s)))]


def join(h, ep: str, args) -> None:
    times, overs, olds = [], [], []
    for _ in range(args.trials):
        h.loss(args.loss)
        if args.separate:  # coach processes started together; the first of them to hear counts
            ps = [subprocess.Popen(h.argv(h.coach, _env(["-c", COACH, ep, args.coach, "0", str(args.after)])), stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, text=True) for _ in range(args.separate)]
            done = [(*p.communicate(timeout=60), p.returncode) for p in ps]
            best = min(done, key=lambda d: float(_result(d[0])[0]))
            res = subprocess.CompletedProcess([], best[2], best[0], best[1])
        else:
            res = subprocess.run(h.argv(h.coach, _env(["-c", COACH, ep, args.coach, "0", str(args.after)])),
                                 capture_output=True, text=True, timeout=60)
        t, over = _result(res.stdout)
        times.append(float(t))
        olds.append(next((float(ln.split()[1]) for ln in res.stdout.splitlines() if ln.startswith("AFTER ")), 0.0))
        if args.logs and (times[-1] > 3 or olds[-1] > 0.5):  # the slow or stale ones' link logs, to see why
            Path(args.logs).mkdir(parents=True, exist_ok=True)
            (Path(args.logs) / f"join-{len(times):03d}.log").write_text(res.stderr)
        overs.append(over)
        print(f"{times[-1]:.2f}/{over}" + (f"/{olds[-1]:.2f}" if args.after else ""), end=" ", flush=True)
        h.loss(0)
        time.sleep(args.gap)  # the last coach's session is gone at the robot, even if its close was lost
    print(f"\njoin, coach {args.coach} robot {args.robot}: {len(times)} trials at {args.loss} % loss: "
          f"p50 {_pct(times, 0.5):.2f} s, p90 {_pct(times, 0.9):.2f} s, max {max(times):.2f} s, "
          f"over 3 s {sum(t > 3 for t in times)}, over 5 s {sum(t > 5 for t in times)}; "
          f"started over in {sum(o.rstrip('s') not in ('0', '?') for o in overs)}, "
          f"joined by a racing session in {sum(o.endswith('s') for o in overs)}")
    if args.after:
        print(f"oldest view in the {args.after:.0f} s after joining: p50 {_pct(olds, 0.5):.2f} s, "
              f"p90 {_pct(olds, 0.9):.2f} s, max {max(olds):.2f} s, over 0.5 s in {sum(o > 0.5 for o in olds)}")
    print(json.dumps({"join_s": times, "oldest_after_s": olds}))


def stay(h, ep: str, args) -> tuple[int, tuple[float, float]]:
    """(exit code, the loss window in time.time(): UDP links down in it are counted, not the close)."""
    joined_s = 3.0
    coach = subprocess.Popen(h.argv(h.coach, _env(["-c", COACH, ep, args.coach, str(joined_s + args.seconds)])),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(joined_s)
    h.loss(args.loss)
    window = (time.time(), time.time() + args.seconds - 0.5)
    out, err = coach.communicate(timeout=args.seconds + 60)
    ages, _ = _result(out)
    ages = json.loads(ages) if ages != "inf" else []
    under = ages[int(len(ages) * joined_s / (joined_s + args.seconds)):]  # about the views of the loss
    if not under:
        print("stay: the coach heard no view", file=sys.stderr)
        return 1, window
    print(f"stay, coach {args.coach} robot {args.robot}: {args.seconds:.0f} s at {args.loss} % loss after joining: "
          f"{len(under)} views, age p50 {_pct(under, 0.5) * 1e3:.1f} ms, p99 {_pct(under, 0.99) * 1e3:.1f} ms, "
          f"max {max(under) * 1e3:.0f} ms; UDP link down {_udp_downs(err, *window)} times at the coach")
    return 0, window


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("join", "stay"))
    ap.add_argument("--trials", type=int, default=40, help="join: coaches started during the loss")
    ap.add_argument("--seconds", type=float, default=60.0, help="stay: seconds of loss after joining")
    ap.add_argument("--loss", type=int, default=30, help="percent of packets dropped into each namespace")
    ap.add_argument("--coach", default="{}", help="BusConfig fields of the coach, as JSON")
    ap.add_argument("--robot", default="{}", help="BusConfig fields of the robot, as JSON")
    ap.add_argument("--after", type=float, default=0.0,
                    help="join: the coach listens this long after its first view (loss on) and reports the oldest")
    ap.add_argument("--gap", type=float, default=4.0,
                    help="join: seconds of clean link between trials (longer than the 3 s lease: the last coach is gone)")
    ap.add_argument("--separate", type=int, default=0,
                    help="join: start this many coach processes at once per trial and count the first to hear")
    ap.add_argument("--logs", help="join: write the coach's log of each trial over 3 s, or with a view over 0.5 s old, into this directory")
    args = ap.parse_args()
    from tests.support.netns import TwoHosts, unavailable

    why = unavailable()
    if why:
        print(f"coach-link: {why}", file=sys.stderr)
        return 2
    with TwoHosts() as h:
        ep = f"tcp/{h.robot_ip}:7447"
        robot_log = tempfile.TemporaryFile("w+")  # not a pipe: nobody reads it while the trials run
        robot = subprocess.Popen(h.argv(h.robot, _env(["-c", ROBOT, ep, args.robot])), stdout=subprocess.PIPE,
                                 stderr=robot_log, text=True)
        try:
            robot.stdout.readline()
            if args.what == "join":
                join(h, ep, args)
                return 0
            rc, window = stay(h, ep, args)
        finally:
            robot.terminate()
            robot.communicate()
            robot_log.seek(0)
            err = robot_log.read()
            if args.logs:
                Path(args.logs).mkdir(parents=True, exist_ok=True)
                (Path(args.logs) / "robot.log").write_text(err)
        print(f"  UDP link down {_udp_downs(err, *window)} times at the robot")
    return rc


if __name__ == "__main__":
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # through the finally blocks: robot and namespaces go
    try:
        sys.exit(main())
    except KeyboardInterrupt:  # the namespaces are gone with the with-block
        sys.exit(130)
