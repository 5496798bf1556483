"""A coach made by hand, for tests: a zenoh session with the coach's credentials, real sessions."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import zenoh

from kerberos.io import codec, credentials, keys
from kerberos.world.messages import RobotView
from tests.support.procs import wait_exit

KERBEROS = [sys.executable, "-m", "kerberos"]


def start_match(tmp_path, robot: str, shots: int = 40, extra=()) -> subprocess.Popen:
    """A realtime simulated match under the robot name ``robot``, advertised in the runtime dir."""
    cfg = tmp_path / f"{robot}.toml"
    cfg.write_text(f'[bus]\nrobot = "{robot}"\n')
    return subprocess.Popen(KERBEROS + ["sim", "--clock", "realtime", "--shots", str(shots), "--quiet",
                                        "--config", str(cfg), *extra],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=os.environ.copy())


def wait_advertised(robot: str, timeout_s: float = 60.0) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for m in credentials.local_matches():
            if m["robot"] == robot:
                return m
        time.sleep(0.05)
    raise AssertionError(f"match {robot} never advertised")


def wait_served(port: int, timeout_s: float = 20.0) -> None:
    """Until something accepts connections on the loopback ``port`` (the coach's page)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            with socket.create_connection(("127.0.0.1", port), 0.2):
                return
        except OSError:
            time.sleep(0.05)
    raise AssertionError(f"nothing serves 127.0.0.1:{port}")


def stop(*procs) -> None:
    """SIGTERM to each, then wait for each (killed if it does not exit)."""
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in procs:
        wait_exit(p, 10)


def session(endpoints, user: str | None = "coach", password: str | None = None, mode: str = "peer") -> zenoh.Session:
    """Raises zenoh.ZError when the robot refuses it (no credentials, wrong ones)."""
    c = zenoh.Config()
    c.insert_json5("mode", json.dumps(mode))
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("connect/endpoints", json.dumps(list(endpoints)))
    # as the stack's sessions (kerberos.io.link): zenoh's shared memory would leave its
    # segment in /dev/shm after the test process ends (eclipse-zenoh 1.x)
    c.insert_json5("transport/shared_memory/enabled", "false")
    if mode == "peer":
        c.insert_json5("connect/timeout_ms", "3000")
        c.insert_json5("connect/exit_on_failure", "true")
    if user:
        c.insert_json5("transport/auth/usrpwd/user", json.dumps(user))
        c.insert_json5("transport/auth/usrpwd/password", json.dumps(password))
    return zenoh.open(c)


class Views:
    """The robot's views as a coach hears them."""

    def __init__(self, s: zenoh.Session, robot: str) -> None:
        self.latest: RobotView | None = None
        self.count = 0
        self._lock = threading.Lock()
        self.sub = s.declare_subscriber(keys.key("coach_view", robot), self._on)

    def _on(self, sample) -> None:
        v = codec.decode(RobotView, sample.payload.to_bytes())
        with self._lock:
            self.latest, self.count = v, self.count + 1

    def wait(self, cond, timeout_s: float = 15.0) -> RobotView:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                v = self.latest
            if v is not None and cond(v):
                return v
            time.sleep(0.02)
        raise AssertionError(f"no view such that {cond} in {timeout_s} s (last: {self.latest})")
