#!/usr/bin/env python3
"""How long a coach takes to hear a robot when it starts during loss (issue 5, docs/network.md).

The sessions only, without a match: a robot's bus in one network namespace publishes
RobotViews at 25 Hz on its coach topic; coach buses (the coach's own settings,
``start_over_if_unheard``) are started one after another in the other namespace while
nftables drops ``--loss`` % of the packets into each; each reports the time from opening its
session (zenoh's 0.5 s scouting delay included) to its first view, or ``inf`` after 15 s.
Needs root (namespaces, nftables); uses the fault tests' ``tests/support/netns.py``.

    sudo python tools/join-under-loss.py --trials 120 --loss 30
    sudo python tools/join-under-loss.py --trials 120 --coach '{"open_timeout_ms": 250}' --robot '{"open_timeout_ms": 250}'
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

ROBOT = r"""
import asyncio, dataclasses, json, sys
from kerberos.io.bus import Bus, BusConfig
from kerberos.world import messages as m

async def main():
    async with Bus(BusConfig(robot="r1", listen=(sys.argv[1],), **json.loads(sys.argv[2]))) as bus:
        base = {f.name: 0 for f in dataclasses.fields(m.RobotView)}
        base.update(robot="r1", boot=1, ball_source=m.BALL_SOURCES[0], situation=m.SITUATIONS[0],
                    phase=m.GAME_PHASES[0], ball_valid=False)
        print("up", flush=True)
        seq = 0
        while True:
            seq += 1
            bus.publish("coach_view", m.RobotView(**{**base, "seq": seq, "t_ns": seq}))
            await asyncio.sleep(0.04)

asyncio.run(main())
"""

COACH = r"""
import asyncio, json, sys, time
from kerberos.io import keys
from kerberos.io.bus import Bus, BusConfig, Inbox

async def main():
    t0 = time.monotonic()
    cfg = BusConfig(robot="coach", connect=(sys.argv[1],), start_over_if_unheard=True, **json.loads(sys.argv[2]))
    async with Bus(cfg) as bus:
        views = Inbox()
        bus.subscribe("coach_view", views, robot=keys.ANY_ROBOT)
        while time.monotonic() - t0 < 15.0:
            if len(views):
                print(f"RESULT {time.monotonic() - t0:.3f} {bus.start_overs}", flush=True)
                return
            await asyncio.sleep(0.01)
        print(f"RESULT inf {bus.start_overs}", flush=True)

asyncio.run(main())
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=40)
    ap.add_argument("--loss", type=int, default=30, help="percent of packets dropped into each namespace")
    ap.add_argument("--coach", default="{}", help="BusConfig fields of the coach, as JSON")
    ap.add_argument("--robot", default="{}", help="BusConfig fields of the robot, as JSON")
    args = ap.parse_args()
    from tests.support.netns import TwoHosts, unavailable

    why = unavailable()
    if why:
        print(f"join-under-loss: {why}", file=sys.stderr)
        return 2
    env_path = {"PYTHONPATH": str(ROOT)}
    times, overs = [], []
    with TwoHosts() as h:
        ep = f"tcp/{h.robot_ip}:7447"
        robot = subprocess.Popen(h.argv(h.robot, ["env", *(f"{k}={v}" for k, v in env_path.items()), sys.executable,
                                                  "-c", ROBOT, ep, args.robot]), stdout=subprocess.PIPE, text=True)
        try:
            robot.stdout.readline()
            for _ in range(args.trials):
                h.loss(args.loss)
                res = subprocess.run(h.argv(h.coach, ["env", *(f"{k}={v}" for k, v in env_path.items()),
                                                      sys.executable, "-c", COACH, ep, args.coach]),
                                     capture_output=True, text=True, timeout=60)
                out = next((ln.split()[1:] for ln in res.stdout.splitlines() if ln.startswith("RESULT")), ["inf", "?"])
                times.append(float(out[0]))
                overs.append(out[1])
                print(f"{times[-1]:.2f}/{overs[-1]}", end=" ", flush=True)
                h.loss(0)
                time.sleep(0.5)  # the last coach's session is gone at the robot
        finally:
            robot.terminate()
            robot.wait()
    ts = sorted(times)

    def pct(q: float) -> float:
        return ts[min(len(ts) - 1, int(q * len(ts)))]

    print(f"\ncoach {args.coach} robot {args.robot}: {len(ts)} trials at {args.loss} % loss: "
          f"p50 {pct(0.5):.2f} s, p90 {pct(0.9):.2f} s, max {ts[-1]:.2f} s, over 3 s {sum(t > 3 for t in ts)}, "
          f"over 5 s {sum(t > 5 for t in ts)}; started over in {sum(o not in ('0', '?') for o in overs)}")
    print(json.dumps({"join_s": times}))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:  # the namespaces are gone with the with-block
        sys.exit(130)
