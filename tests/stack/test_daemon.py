"""The daemon for real: `kerberos run --processes` on a simulated hall's devices, under a fake systemd.

One hall (`kerberos hall`) and one daemon (`kerberos run`), both real processes, with a fake
NOTIFY_SOCKET that records what the daemon tells systemd; the tests run in order against them:
READY and a periodic WATCHDOG; an actor process killed with SIGKILL started again within a
second while the planner keeps deciding; WATCHDOG stopping while the control loop is frozen
(the planner's process stopped with SIGSTOP) and coming back after; STOPPING, exit 0 and
nothing left behind after SIGTERM.
"""

import json
import os
import signal
import subprocess
import sys
import threading
import time
import tomllib
import uuid
from pathlib import Path

import pytest
import zenoh

from kerberos.io import credentials
from kerberos.stack.registry import ACTOR_NAMES
from tests.support.notify import FakeNotifySocket
from tests.support.procs import children, shm_entries, wait_exit

WATCHDOG_SEC = 2.0  # the daemon pings every 1 s
START_S = 60.0


class Decisions:
    """Counts the planner's decisions on the robot's bus, from outside (a zenoh client)."""

    def __init__(self, endpoint: str, robot: str) -> None:
        c = zenoh.Config()
        c.insert_json5("mode", '"client"')
        c.insert_json5("connect/endpoints", f'["{endpoint}"]')
        c.insert_json5("scouting/multicast/enabled", "false")
        c.insert_json5("transport/shared_memory/enabled", "false")  # it would leave a file in /dev/shm
        # a local match: the local coach's credentials (read-only on sensor topics)
        c.insert_json5("transport/auth/usrpwd/user", '"coach"')
        c.insert_json5("transport/auth/usrpwd/password", json.dumps(credentials.local_users().password("coach")))
        self.times: list[float] = []
        self._lock = threading.Lock()
        self.session = zenoh.open(c)
        self.sub = self.session.declare_subscriber(f"kerberos/{robot}/plan/decision", self._on)

    def _on(self, sample) -> None:
        with self._lock:
            self.times.append(time.monotonic())

    def since(self, t: float) -> int:
        with self._lock:
            return sum(1 for x in self.times if x > t)

    def close(self) -> None:
        self.sub.undeclare()
        self.session.close()


@pytest.fixture(scope="module")
def robot_daemon(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("daemon")
    robot = f"test_{uuid.uuid4().hex[:8]}"
    (tmp / "hall.toml").write_text(f'[bus]\nrobot = "{robot}"\n')
    deploy = tmp / "robot.toml"
    hall = subprocess.Popen([sys.executable, "-m", "kerberos", "hall", "--config", str(tmp / "hall.toml"),
                             "--config-out", str(deploy), "--shots", "500", "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=open(tmp / "hall.err", "wb"))
    fake = FakeNotifySocket(tmp)
    daemon = decisions = None
    try:
        deadline = time.monotonic() + START_S
        while not deploy.exists():
            assert hall.poll() is None and time.monotonic() < deadline, (tmp / "hall.err").read_text()
            time.sleep(0.05)
        env = {**os.environ, **fake.environ(watchdog_sec=WATCHDOG_SEC)}
        daemon = subprocess.Popen([sys.executable, "-m", "kerberos", "run", "--config", str(deploy), "--processes"],
                                  env=env, stdout=subprocess.DEVNULL, stderr=open(tmp / "run.err", "wb"))
        endpoint = tomllib.loads(deploy.read_text())["bus"]["connect"][0]
        decisions = Decisions(endpoint, robot)
        yield dict(robot=robot, hall=hall, daemon=daemon, fake=fake, decisions=decisions, tmp=tmp)
    finally:
        for p in (daemon, hall):
            if p is not None and p.poll() is None:
                p.send_signal(signal.SIGTERM)
                wait_exit(p, 5.0)
        if decisions is not None:
            decisions.close()
        fake.close()


def test_ready_then_a_periodic_watchdog_and_a_status_line(robot_daemon):
    fake = robot_daemon["fake"]
    ready = fake.wait_for("READY", timeout_s=START_S)
    assert ready.pid == robot_daemon["daemon"].pid  # the daemon itself, not a child (NotifyAccess=main)
    fake.wait_for_count("WATCHDOG", 4, timeout_s=10.0)
    pings = [t for t in fake.times("WATCHDOG") if t > ready.t_s]
    gaps = [b - a for a, b in zip(pings, pings[1:])]
    assert gaps and max(gaps) < WATCHDOG_SEC, gaps  # within the watchdog's time, every time
    status = fake.with_key("STATUS")[-1].fields["STATUS"]
    n = len(ACTOR_NAMES)
    assert f"{n}/{n} actors running" in status and "decisions" in status, status


def test_an_actor_process_killed_with_sigkill_is_back_within_a_second_while_the_planner_decides(robot_daemon):
    daemon, decisions = robot_daemon["daemon"], robot_daemon["decisions"]
    before = children(daemon.pid)
    victim = before["grabber_fisheye"]
    killed = time.monotonic()
    rate_before = decisions.since(killed - 1.0)  # a second
    os.kill(victim, signal.SIGKILL)
    back = None
    while time.monotonic() - killed < 3.0:
        pid = children(daemon.pid).get("grabber_fisheye")
        if pid is not None and pid != victim:
            back = time.monotonic() - killed
            break
        time.sleep(0.01)
    assert back is not None and back <= 1.0, f"restarted after {back} s"
    time.sleep(1.0)
    during, seconds = decisions.since(killed), time.monotonic() - killed
    # The pipeline went on deciding meanwhile: not waiting on the dead actor, which would make it
    # none. How many depends on the machine: up to 50 world states a second (two cameras at 25), 3-10 a
    # second measured on a shared one (top: half the CPU stolen by the hypervisor), and the new
    # process's start-up takes most of a core for a second (a CI run: 9 the second before, 5 in the
    # 1.24 s after; a local one 3 before, 2 in 1.37 s). Held against the second before the kill.
    assert during >= max(1.0, 0.25 * rate_before * seconds), (during, seconds, rate_before)
    assert {k: v for k, v in children(daemon.pid).items() if k != "grabber_fisheye"} == \
        {k: v for k, v in before.items() if k != "grabber_fisheye"}  # nobody else was restarted


def test_the_watchdog_stops_while_the_control_loop_is_frozen_and_comes_back(robot_daemon):
    daemon, fake = robot_daemon["daemon"], robot_daemon["fake"]
    planner = children(daemon.pid)["planner"]
    os.kill(planner, signal.SIGSTOP)
    try:
        time.sleep(2.5)  # the last decisions age out of the window, the last ping is in flight
        fake.expect_none("WATCHDOG", for_s=2.5)
        status = fake.with_key("STATUS")[-1].fields["STATUS"]
        assert "NOT ALIVE" in status, status
    finally:
        os.kill(planner, signal.SIGCONT)
    thawed = time.monotonic()
    fake.wait_for("WATCHDOG", timeout_s=5.0, after_s=thawed)


def test_sigterm_says_stopping_and_leaves_no_process_and_no_ring(robot_daemon):
    daemon, fake, robot = robot_daemon["daemon"], robot_daemon["fake"], robot_daemon["robot"]
    kids = list(children(daemon.pid).values())
    assert len(kids) == len(ACTOR_NAMES)
    t0 = time.monotonic()
    daemon.send_signal(signal.SIGTERM)
    code = wait_exit(daemon, 5.0)
    took = time.monotonic() - t0
    assert code == 0 and took <= 3.0, (code, took)  # within a second when the machine is not busy elsewhere
    print(f"SIGTERM to the daemon: stopped in {took:.2f} s")
    fake.wait_for("STOPPING", timeout_s=1.0)
    time.sleep(0.2)
    assert not [p for p in kids if Path(f"/proc/{p}").exists()]
    # the hall's own sensor rings are still there (the hall runs on); the stack's are gone
    assert [e for e in shm_entries(robot) if "-sim_" not in e] == []
    err = (robot_daemon["tmp"] / "run.err").read_text()
    assert "Traceback" not in err, err
    hall = robot_daemon["hall"]
    hall.send_signal(signal.SIGTERM)
    assert wait_exit(hall, 5.0) == 0
    assert shm_entries(robot) == []
