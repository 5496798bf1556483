"""Benchmark: frame-to-command latency of the stack, where it happens, against one zenoh hop.

A realtime match is played twice on the simulated hall, by the robot daemon as it runs on
the robot (``kerberos run`` on the hall's deploy file, a process of its own, as a robot's
boards and cameras are hardware of their own): with every actor in one process, and with
one process per actor. Each command the drive controller carries out names the frame that
caused it; the controller measures from that frame's capture to its write on the serial
line, per command, and publishes p50/p99 in its health. The floor, measured in the same
run, is one zenoh hop between two processes on this host (half the round trip of a small
message echoed by a second process, over the same TCP loopback the stack uses).

Run as ``kerberos bench latency [--shots N] [--json PATH]``.
"""

from __future__ import annotations

import asyncio
import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import msgpack
import numpy as np
import zenoh

from kerberos.io import keys
from kerberos.io.bus import free_tcp_endpoint
from kerberos.sim.match import StackFailed, run_hall
from kerberos.sim.shots import seeded_shots

# where the time goes: when each stage's message about a frame is seen, after the frame's capture
STAGES = (("camera delivers (exposure)", "exposure", "t_ns"), ("grabber publishes the frame", "frame", "t_ns"),
          ("locator's observation", "ball_stereo", "cause_t_ns"), ("locator's observation", "ball_fisheye", "cause_t_ns"),
          ("RPS world state", "world_state", "cause_t_ns"), ("planner's drive command", "cmd_drive", "cause_t_ns"))
HOP_SAMPLES = 400
HOP_PERIOD_S = 0.005
HOP_KEY = "kerberos/bench/hop"
ECHO_READY_S = 30.0


def _zenoh_config(mode: str, listen=(), connect=()) -> zenoh.Config:
    c = zenoh.Config()
    c.insert_json5("mode", json.dumps(mode))
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("transport/shared_memory/enabled", "false")
    c.insert_json5("listen/endpoints", json.dumps(list(listen)))
    c.insert_json5("connect/endpoints", json.dumps(list(connect)))
    return c


def echo_main(endpoint: str) -> int:
    """The second process: echo every ping back, until stdin closes."""
    session = zenoh.open(_zenoh_config("client", connect=(endpoint,)))
    pub = session.declare_publisher(f"{HOP_KEY}/pong", express=True, priority=zenoh.Priority.REAL_TIME)
    sub = session.declare_subscriber(f"{HOP_KEY}/ping", lambda s: pub.put(s.payload.to_bytes()))
    print("ready", flush=True)
    sys.stdin.read()
    sub.undeclare()
    session.close()
    return 0


def measure_hop(samples: int = HOP_SAMPLES) -> dict:
    """One zenoh hop between two processes: half the round trip of an echoed 64-byte message."""
    ep = free_tcp_endpoint()
    session = zenoh.open(_zenoh_config("router", listen=(ep,)))
    child = subprocess.Popen([sys.executable, "-m", "kerberos.bench.latency", "--echo", ep],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    rtt: list[float] = []
    got: dict[int, int] = {}
    try:
        if child.stdout.readline().strip() != "ready":
            raise RuntimeError("the echo process did not start")
        sub = session.declare_subscriber(f"{HOP_KEY}/pong",
                                         lambda s: got.setdefault(int.from_bytes(s.payload.to_bytes()[:8], "little"),
                                                                  time.monotonic_ns()))
        pub = session.declare_publisher(f"{HOP_KEY}/ping", express=True, priority=zenoh.Priority.REAL_TIME)
        deadline = time.monotonic() + ECHO_READY_S
        while not got and time.monotonic() < deadline:  # until the echo's subscription is known
            pub.put((0).to_bytes(8, "little") + bytes(56))
            time.sleep(0.02)
        for i in range(1, samples + 1):
            sent = time.monotonic_ns()
            pub.put(i.to_bytes(8, "little") + bytes(56))
            while i not in got and time.monotonic_ns() - sent < 1e9:
                time.sleep(0.0001)
            if i in got:
                rtt.append((got[i] - sent) / 1e6)
            time.sleep(HOP_PERIOD_S)
        sub.undeclare()
    finally:
        child.stdin.close()
        child.wait(10)
        session.close()
    hop = np.asarray(rtt) / 2.0
    return {"p50_ms": round(float(np.percentile(hop, 50)), 4), "p99_ms": round(float(np.percentile(hop, 99)), 4),
            "n": int(hop.size), "lost": samples - int(hop.size)}


class StageTrace:
    """Seen from the hall's session: how long after its frame's capture each stage's message comes."""

    def __init__(self) -> None:
        self.delays_ms: dict[str, list[float]] = {name: [] for name, _, _ in STAGES}

    def attach(self, bus) -> None:
        for name, topic, field in STAGES:
            bus.subscribe_raw(keys.subscription(topic, bus.robot), self._recorder(name, field))

    def _recorder(self, name: str, field: str):
        out = self.delays_ms[name]

        def on_sample(sample) -> None:  # a zenoh thread: read the stamp, nothing more
            now = time.monotonic_ns()
            t = msgpack.unpackb(sample.payload.to_bytes()).get(field, 0)
            if t:
                out.append((now - t) / 1e6)
        return on_sample

    def summary(self) -> dict:
        return {name: _pcts(v) for name, v in self.delays_ms.items()}


def _pcts(values) -> dict:
    if not values:
        return {"p50_ms": None, "p99_ms": None, "n": 0}
    a = np.asarray(values)
    return {"p50_ms": round(float(np.percentile(a, 50)), 3), "p99_ms": round(float(np.percentile(a, 99)), 3),
            "n": int(a.size)}


async def _match(cfg, shots, processes: bool) -> dict:
    """The hall here, the daemon in a process of its own (its actors in one or one each)."""
    trace = StageTrace()
    with tempfile.TemporaryDirectory(prefix="kerberos-bench-") as tmp:
        deploy = Path(tmp) / "robot.toml"
        daemon: list[subprocess.Popen] = []

        def start_daemon(hall) -> None:
            trace.attach(hall.bus)
            hall.write_deploy_file(deploy)
            argv = [sys.executable, "-m", "kerberos", "run", "--config", str(deploy)]
            daemon.append(subprocess.Popen(argv + (["--processes"] if processes else []),
                                           stdout=subprocess.DEVNULL, stderr=open(Path(tmp) / "run.err", "wb")))

        try:
            result = await run_hall(cfg, shots, start_daemon)
        except StackFailed as exc:
            err = (Path(tmp) / "run.err").read_text().strip().splitlines()
            raise StackFailed(f"{exc}; the daemon said: {err[-1] if err else 'nothing'}") from None
        finally:
            for p in daemon:
                p.send_signal(signal.SIGTERM)
                await asyncio.to_thread(_reap, p)
    s = result.summary()
    drive = s["command_latency_ms"].get("drive", {})
    return {"p50_ms": drive.get("p50"), "p99_ms": drive.get("p99"), "n": drive.get("n", 0),
            "pan": s["command_latency_ms"].get("pan"), "kicker": s["command_latency_ms"].get("kicker"),
            "stages": trace.summary(), "saves": s["saves"], "goals": s["goals"], "shots": s["shots"]}


async def run(cfg, n_shots: int, progress=None) -> dict:
    """Both matches and the hop; every latency also as a ratio to the hop's p50."""
    shots = seeded_shots(n_shots, cfg.sim.seed, cfg.field)
    hop = await asyncio.to_thread(measure_hop)
    out = {"hop": hop}
    for name, processes in (("one", False), ("processes", True)):
        if progress:
            progress(f"the daemon, {'one process' if name == 'one' else 'one process per actor'}: "
                     f"{n_shots} shots, realtime")
        out[name] = await _match(cfg, shots, processes)
    for name in ("one", "processes"):
        for p in ("p50_ms", "p99_ms"):
            v = out[name][p]
            out[name][p.replace("_ms", "_hops")] = None if v is None else round(v / hop["p50_ms"], 1)
    return out


def _reap(p: subprocess.Popen) -> None:
    try:
        p.wait(5)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()


def format_table(r: dict) -> str:
    rows = [("", "p50 ms", "p99 ms", "p50 / hop", "p99 / hop", "commands")]
    for name, label in (("one", "one process"), ("processes", "one process per actor")):
        m = r[name]
        rows.append((label, _f(m["p50_ms"]), _f(m["p99_ms"]), _f(m["p50_hops"], 1), _f(m["p99_hops"], 1),
                     str(m["n"])))
    h = r["hop"]
    rows.append(("floor: one zenoh hop", _f(h["p50_ms"], 3), _f(h["p99_ms"], 3), "1.0", "", str(h["n"])))
    head = ("capture to serial write of the drive's commands (each names its frame), the daemon in a realtime "
            "match on the simulated hall")
    stages = [("where the time goes (after capture)", "one p50", "one p99", "each p50", "each p99", "")]
    for name in dict.fromkeys(n for n, _, _ in STAGES):
        o, p = r["one"]["stages"][name], r["processes"]["stages"][name]
        stages.append((name, _f(o["p50_ms"]), _f(o["p99_ms"]), _f(p["p50_ms"]), _f(p["p99_ms"]), ""))
    stages.append(("drive's serial write", _f(r["one"]["p50_ms"]), _f(r["one"]["p99_ms"]),
                   _f(r["processes"]["p50_ms"]), _f(r["processes"]["p99_ms"]), ""))
    return head + "\n" + _table(rows) + "\n\n" + _table(stages)


def _table(rows) -> str:
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(c.rjust(w) if i else c.ljust(w) for i, (c, w) in enumerate(zip(row, widths)))
                     for row in rows)


def _f(v, digits: int = 2) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--echo":
        sys.exit(echo_main(sys.argv[2]))
