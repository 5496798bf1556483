"""`kerberos hall` + `kerberos run`: the real daemon, in realtime, on the simulated hall's devices."""

import json
import signal
import subprocess
import sys
import time
import uuid

from kerberos.stack.registry import ACTOR_NAMES
from tests.support.procs import shm_entries, wait_exit

KERBEROS = [sys.executable, "-m", "kerberos"]


def test_the_daemon_plays_a_realtime_match_on_the_halls_devices(tmp_path):
    robot = f"test_{uuid.uuid4().hex[:8]}"
    (tmp_path / "hall.toml").write_text(f'[bus]\nrobot = "{robot}"\n')
    deploy, out = tmp_path / "robot.toml", tmp_path / "hall.json"
    hall = subprocess.Popen(KERBEROS + ["hall", "--config", str(tmp_path / "hall.toml"), "--config-out", str(deploy),
                                        "--shots", "2", "--seed", "3", "--json", str(out), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    daemon = None
    try:
        deadline = time.monotonic() + 60
        while not deploy.exists():
            assert hall.poll() is None and time.monotonic() < deadline, hall.stderr.read()
            time.sleep(0.05)
        daemon = subprocess.Popen(KERBEROS + ["run", "--config", str(deploy)], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.PIPE, text=True)
        assert wait_exit(hall, 120) == 0, hall.stderr.read()
        assert "save rate" in hall.stdout.read()
        doc = json.loads(out.read_text())
        assert doc["shots"] == 2 and doc["clock"] == "realtime"
        assert set(doc["health"]) == set(ACTOR_NAMES)
        assert all(h["restarts"] == 0 and h["dropped_bad"] == 0 for h in doc["health"].values())
        assert min(doc["frames"][cam]["processed"] for cam in ("left", "right", "fisheye")) > 40
        lat = doc["latency_ms"]
        assert lat["measured"].startswith("drive") and lat["n"] > 40 and 0 < lat["p50"] <= lat["p99"]
        daemon.send_signal(signal.SIGTERM)
        assert wait_exit(daemon, 5) == 0
        assert "latency of the drive's commands" in daemon.stderr.read()  # what kerberos run measured
        assert shm_entries(robot) == []
    finally:
        for p in (hall, daemon):
            if p is not None and p.poll() is None:
                p.kill()
