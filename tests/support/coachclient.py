"""A coach made by hand, for tests: a zenoh session with the coach's credentials, real sessions."""

from __future__ import annotations

import json
import threading
import time

import zenoh

from kerberos.io import codec, keys
from kerberos.world.messages import RobotView


def session(endpoints, user: str | None = "coach", password: str | None = None, mode: str = "peer") -> zenoh.Session:
    """Raises zenoh.ZError when the robot refuses it (no credentials, wrong ones)."""
    c = zenoh.Config()
    c.insert_json5("mode", json.dumps(mode))
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("connect/endpoints", json.dumps(list(endpoints)))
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
