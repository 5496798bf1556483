"""Is the robot's control loop alive? The daemon's answer to systemd's watchdog, and its STATUS line.

The control loop is alive when each of its stages acted within ``window_s``: every actor
published its health; frames arrive (unless every camera is missing); the planner decides
on them; the drive board answers (unless it is missing). A stage whose device is missing is
excused — the daemon stays up and says so — but a stage that has its inputs and does nothing
is frozen, and then the watchdog is not fed. Pure: times are passed in, in seconds.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from kerberos.world.messages import ActorHealth

UP_STATES = ("running", "waiting_device")
HEALTH_MISSES = 3  # health periods without a report: the actor is not there


@dataclass
class _Seen:
    health: ActorHealth
    at_s: float


class ControlLoopMonitor:
    def __init__(self, actors: list[str], window_s: float, health_period_s: float) -> None:
        self.actors = list(actors)
        self.window_s, self.health_period_s = window_s, health_period_s
        self.seen: dict[str, _Seen] = {}
        self._events: dict[str, deque[float]] = {"frame": deque(), "decision": deque(), "odometry": deque()}

    # --- input ----------------------------------------------------------------------------

    def on_health(self, h: ActorHealth, now_s: float) -> None:
        if h.actor in self.actors:
            self.seen[h.actor] = _Seen(h, now_s)

    def on_event(self, kind: str, now_s: float) -> None:
        """``kind``: "frame", "decision" or "odometry"."""
        q = self._events[kind]
        q.append(now_s)
        while q and now_s - q[0] > self.window_s:
            q.popleft()

    # --- questions ------------------------------------------------------------------------

    def all_up(self) -> bool:
        """Every actor runs or waits for its device (systemd's READY=1)."""
        return all(a in self.seen and self.seen[a].health.state in UP_STATES for a in self.actors)

    def _recent(self, kind: str, now_s: float) -> bool:
        q = self._events[kind]
        return bool(q) and now_s - q[-1] <= self.window_s

    def _state(self, actor: str) -> str:
        s = self.seen.get(actor)
        return s.health.state if s else "unknown"

    def alive(self, now_s: float) -> tuple[bool, str]:
        """(alive, why not)."""
        stale = [a for a in self.actors
                 if a not in self.seen or now_s - self.seen[a].at_s > HEALTH_MISSES * self.health_period_s]
        if stale:
            return False, f"no health from {', '.join(stale)}"
        cameras = [a for a in self.actors if a.startswith("grabber_") and self._state(a) == "running"]
        if cameras and not self._recent("frame", now_s):
            return False, "no frames"
        if "planner" in self.actors and self._recent("frame", now_s) and not self._recent("decision", now_s):
            return False, "frames but no decisions"
        if self._state("drive") == "running" and not self._recent("odometry", now_s):
            return False, "the drive board does not answer"
        return True, ""

    def rate_hz(self, kind: str, now_s: float) -> float:
        q = self._events[kind]
        return sum(1 for t in q if now_s - t <= self.window_s) / self.window_s

    def summary(self, now_s: float) -> str:
        """One line for systemd's STATUS=."""
        running = sum(self._state(a) == "running" for a in self.actors)
        parts = [f"{running}/{len(self.actors)} actors running"]
        parts.append("frames {:.0f}/s, decisions {:.0f}/s, odometry {:.0f}/s".format(
            *(self.rate_hz(k, now_s) for k in ("frame", "decision", "odometry"))))
        drive = self.seen.get("drive")
        if drive and drive.health.latency_n:
            parts.append(f"latency p50 {drive.health.latency_p50_ms:.1f} ms p99 {drive.health.latency_p99_ms:.1f} ms")
        missing = [f"{a} waits for {self.seen[a].health.device}" for a in self.actors if self._state(a) == "waiting_device"]
        parts += missing
        restarts = sum(s.health.restarts for s in self.seen.values())
        if restarts:
            parts.append(f"{restarts} restarts")
        ok, why = self.alive(now_s)
        if not ok:
            parts.append(f"NOT ALIVE: {why}")
        return "; ".join(parts)
