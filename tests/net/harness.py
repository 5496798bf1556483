"""Fault-injection scenarios with real traffic: a realtime match, a headless coach, a link that fails.

The same scenarios run on two kinds of link: network namespaces joined by a veth pair with
nftables dropping packets (``NamespaceLink``), and a userspace relay that drops and delays
(``ProxyLink``, for where namespaces cannot be made). Each scenario runs its own coach
against one long match, hurts the link on a schedule, and returns what the coach saw and
the windows of each fault (host monotonic seconds: namespaces share the host's clock).
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tests.support.faultproxy import FaultProxy
from tests.support.netns import TwoHosts
from tests.support.procs import wait_exit

KERBEROS = [sys.executable, "-m", "kerberos"]
PORT = 7447
SHOTS = 46  # about 115 s of realtime match: the warm-up and the scenarios take about 90 s of it


class NamespaceLink:
    """The robot in one namespace, the coach in another; loss by nftables in each input hook."""

    kind = "namespaces"

    def __init__(self, hosts: TwoHosts) -> None:
        self.hosts = hosts
        self.robot_listen = f"tcp/{hosts.robot_ip}:{PORT}"
        self.coach_connect = self.robot_listen

    def robot_argv(self, argv):
        return self.hosts.argv(self.hosts.robot, argv)

    def coach_argv(self, argv):
        return self.hosts.argv(self.hosts.coach, argv)

    def loss(self, percent: int, direction: str = "both") -> None:
        into = {"both": None, "to_coach": (self.hosts.coach,), "to_robot": (self.hosts.robot,)}[direction]
        self.hosts.loss(percent, into)

    def blackout(self) -> None:
        self.hosts.blackout()

    def clear(self) -> None:
        self.hosts.clear()


class ProxyLink:
    """Robot and coach on loopback, the coach's traffic through a relay that drops and delays."""

    kind = "proxy"

    def __init__(self, proxy: FaultProxy) -> None:
        self.proxy = proxy
        self.robot_listen = f"tcp/127.0.0.1:{proxy.target_port}"
        self.coach_connect = f"tcp/127.0.0.1:{proxy.listen_port}"

    def robot_argv(self, argv):
        return argv

    def coach_argv(self, argv):
        return argv

    def loss(self, percent: int, direction: str = "both") -> None:
        self.proxy.set_loss(percent, ("to_robot", "to_coach") if direction == "both" else (direction,))

    def blackout(self) -> None:
        self.proxy.blackout()

    def clear(self) -> None:
        self.proxy.clear()


@dataclass
class Match:
    """One long realtime match the scenarios share, with the credentials of its robot and coach."""

    link: object
    tmp: Path
    robot: str = field(default_factory=lambda: f"test_{uuid.uuid4().hex[:8]}")
    proc: subprocess.Popen | None = None
    coached: list = field(default_factory=list)  # (t0, t1) of every coach's run, warm-ups included
    faults: dict = field(default_factory=dict)  # name -> (t0, t1)
    sent_total: int = 0  # commands every coach of this match sent (the robot applies each once)

    def __post_init__(self) -> None:
        self.users = self.tmp / "users.txt"
        self.users.write_text(f"robot:{uuid.uuid4().hex}\ncoach:{uuid.uuid4().hex}\n")
        os.chmod(self.users, 0o600)
        self.out = self.tmp / "match.json"

    def start(self, shots: int) -> None:
        """The robot as its daemon runs it: one process per actor, so no actor waits on another's work."""
        cfg = self.tmp / "robot.toml"
        cfg.write_text(f'[bus]\nrobot = "{self.robot}"\nusers_file = "{self.users}"\nacl = true\n'
                       f'user = "robot"\npassword_file = "{self.users}"\n')
        self.proc = subprocess.Popen(self.link.robot_argv(
            KERBEROS + ["sim", "--clock", "realtime", "--processes", "--shots", str(shots), "--quiet", "--config", str(cfg),
                        "--listen", self.link.robot_listen, "--json", str(self.out)]),
            stdout=open(self.tmp / "match.out", "wb"), stderr=open(self.tmp / "match.err", "wb"),
            env={**os.environ, "KERBEROS_RUNTIME_DIR": str(self.tmp / "run")})

    @classmethod
    @contextlib.contextmanager
    def playing(cls, link, tmp: Path):
        """A match over ``link`` for a module's scenarios: started, heard by a coach, stopped."""
        m = cls(link, tmp)
        m.start(shots=SHOTS)
        try:
            m.wait_heard()
            yield m
        finally:
            m.stop()

    def wait_heard(self, timeout_s: float = 90.0) -> None:
        """Until a coach over the clean link hears the robot: the match is up (its start-up,
        ten processes on two cores, takes seconds; a scenario's clean start must be clean)."""
        deadline = time.monotonic() + timeout_s
        tries = 0
        while time.monotonic() < deadline:
            tries += 1
            try:
                report, _ = self.coach(2, [], f"warm-up-{tries}", command_every_s=0)  # it commands nothing
            except AssertionError:
                continue  # nothing heard yet
            if report["views"] >= 10:
                return
        raise AssertionError(f"no coach heard the robot in {timeout_s:.0f} s")

    def coach(self, seconds: float, schedule: list, name: str, command_every_s: float = 0.5) -> tuple[dict, float]:
        """Run a headless coach for ``seconds``; ``schedule``: [(at_s, action)] on the link.

        Returns the coach's report of this robot and the host time the coach was started.
        """
        assert self.proc.poll() is None, f"the match ended before the {name} scenario (SHOTS too few?)"
        out = self.tmp / f"coach-{name}.json"
        started = time.monotonic()
        proc = subprocess.Popen(self.link.coach_argv(
            KERBEROS + ["coach", "--headless", "--duration", str(seconds), "--json", str(out), "--command-every",
                        str(command_every_s), "--connect", self.link.coach_connect, "--user", "coach", "--password-file",
                        str(self.users)]),
            stdout=open(self.tmp / f"coach-{name}.out", "wb"), stderr=open(self.tmp / f"coach-{name}.err", "wb"),
            env={**os.environ, "KERBEROS_RUNTIME_DIR": str(self.tmp / "coachrun")})
        try:
            for at_s, action in schedule:
                time.sleep(max(0.0, started + at_s - time.monotonic()))
                action()
            assert wait_exit(proc, seconds + 30) == 0, (self.tmp / f"coach-{name}.err").read_text()
        finally:
            self.link.clear()
            if proc.poll() is None:
                proc.kill()
            self.coached.append((started, time.monotonic()))
        doc = json.loads(out.read_text())["robots"]
        assert self.robot in doc, f"the coach never heard the robot: {doc.keys()}"
        self.sent_total += doc[self.robot]["commands_sent"]  # counted here, whatever a scenario asserts next
        return doc[self.robot], started

    def clean_windows(self, settle_s: float = 1.0) -> list[tuple[float, float]]:
        """The time a coach ran on a clean link: every coach's run (its first ``settle_s``
        left out: its session opening) less the faults and the ``settle_s`` after each."""
        cut = sorted((a, b + settle_s) for a, b in self.faults.values())
        out = []
        for t0, t1 in self.coached:
            t0 += settle_s
            for a, b in cut:
                if a > t0:
                    out.append((t0, min(a, t1)))
                t0 = max(t0, b)
            if t1 > t0:
                out.append((t0, t1))
        return [(a, b) for a, b in out if b > a]

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            wait_exit(self.proc, 10)

    def result(self, timeout_s: float = 240.0) -> dict:
        assert wait_exit(self.proc, timeout_s) == 0, (self.tmp / "match.err").read_text()[-2000:]
        return json.loads(self.out.read_text())


def views_in(report: dict, t0: float, t1: float) -> np.ndarray:
    """(receive time, age) of the views received in [t0, t1]."""
    v = np.asarray(report["views_t_age"], dtype=float).reshape(-1, 2)
    return v[(v[:, 0] >= t0) & (v[:, 0] <= t1)]


def rate_median_hz(views: np.ndarray, t0: float, t1: float) -> float:
    """Median views per whole second of [t0, t1], seconds without one counted."""
    edges = np.arange(t0, t1 - 1.0 + 1e-9, 1.0)
    counts = [np.count_nonzero((views[:, 0] >= e) & (views[:, 0] < e + 1.0)) for e in edges]
    return float(np.median(counts)) if counts else 0.0


def period_p99_ms(writes_s: list, windows: list) -> float:
    """p99 of the intervals between the drive's wheel commands inside the windows."""
    t = np.asarray(writes_s)
    gaps = [np.diff(t[(t >= a) & (t <= b)]) for a, b in windows]
    gaps = np.concatenate([g for g in gaps if g.size]) * 1e3
    return float(np.percentile(gaps, 99))
