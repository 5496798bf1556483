"""The stereo head's pan angle at a frame's capture time.

The pan board reports its position and step rate when asked; frames are taken in
between. From the last report the head follows the firmware's motion profile
(``kerberos.world.stepper``): towards the target the board was moving to, and after the
actuation latency towards the target commanded last. The latency is measured from the
board's replies (``LatencyMeter``), not assumed.

The profile stops the count dead on a target it cannot brake for (one given inside its
braking distance); the rotor and head, with their inertia, cannot stop dead and run on with
the steps lost (seed 7.1). ``SlipWatch`` tells the frames after such a stop, until the
cameras (``kerberos.world.pan_check``) have measured what was lost.
"""

from __future__ import annotations

import math
from collections import deque

from kerberos.world import stepper
from kerberos.world.messages import PanState

HISTORY = 16  # reports kept: a frame may be paired after newer reports arrived
GLITCH_SLACK_STEPS = 4  # rounding and a step or two of timing between board and host
LATENCY_WINDOW = 31  # latency samples the median is taken over (odd: one middle sample)
LATENCY_MAX_S = 1.0  # a longer "latency" pairs a reply with a request of 256 SEQs before: dropped
BOARD_CLOCK_WRAP_US = 1 << 32  # the boards' microsecond clock is a uint32
DEAD_STOP_RADPS = math.radians(30.0)  # a dead stop from this speed on is suspect (conservative: docs/vision.md)
SLIP_HOLD_NS = 400_000_000  # frames this long after a dead stop are suspect unless the cameras tell first
SLIP_CONFIRM_RAD = math.radians(1.0)  # a fix after the stop this near the offset in use: no step was lost


class LatencyMeter:
    """The pan board's command-to-motion latency, measured on the board's own clock.

    Every PAN_STATUS names the request whose target the board is moving to (its SEQ) and the
    board time it took that target up; the reply to that request carried the board time it
    arrived. Their difference is one sample, exact to the board clock's microsecond (telling
    it from when the reported target first equals the one commanded would be no finer than
    the interval between two requests, 20-40 ms, and blind to a target sent twice).
    ``latency_s`` is the median of the last ``LATENCY_WINDOW`` samples; 0 before the first.
    """

    def __init__(self, window: int = LATENCY_WINDOW) -> None:
        self._sent: dict[int, int] = {}  # SEQ -> board time (us) of the reply to that request
        self._samples: deque[float] = deque(maxlen=window)

    def sent(self, seq: int, reply_board_time_us: int) -> None:
        """Our request ``seq`` was answered with this board time (it arrived then)."""
        self._sent[seq] = reply_board_time_us

    def report(self, target_seq: int, target_taken_us: int) -> None:
        """A status: the board took up the target of request ``target_seq`` at ``target_taken_us``."""
        arrived = self._sent.pop(target_seq, None)
        if arrived is None:  # not ours (a homing run), or already counted
            return
        dt = ((target_taken_us - arrived) % BOARD_CLOCK_WRAP_US) / 1e6
        if dt <= LATENCY_MAX_S:
            self._samples.append(dt)

    @property
    def samples(self) -> int:
        return len(self._samples)

    @property
    def latency_s(self) -> float:
        return float(sorted(self._samples)[len(self._samples) // 2]) if self._samples else 0.0


class PanGlitchDetector:
    """A reported stepper position the head cannot have reached is a miscount (seed 7.1).

    Between two reports ``dt`` apart the head moves at most ``min(v_max dt, |v0| dt +
    a dt^2 / 2)`` steps; a report further off means the board lost count. ``homing`` is
    True from the detection until the board reports that its homing run is over.
    """

    def __init__(self, max_speed_sps: float, accel_sps2: float) -> None:
        self.max_speed_sps, self.accel_sps2 = max_speed_sps, accel_sps2
        self.reset()

    def reset(self) -> None:
        self._last: tuple[int, int, float] | None = None  # (board time us, position, speed)
        self.homing = False

    def check(self, position_steps: int, speed_sps: float, board_homing: bool, board_time_us: int) -> bool:
        """Take one report, stamped with the board's own clock; True when it is impossible (home now).

        The board's clock, not the host's, says how long the head had: a reply that waited in
        the line or the host's queues is no less fresh for it.
        """
        if self.homing:
            self.homing = board_homing
            self._last = None if board_homing else (board_time_us, position_steps, speed_sps)
            return False
        last, self._last = self._last, (board_time_us, position_steps, speed_sps)
        if last is None:
            return False
        dt = ((board_time_us - last[0]) % BOARD_CLOCK_WRAP_US) / 1e6
        reach = min(self.max_speed_sps * dt, abs(last[2]) * dt + 0.5 * self.accel_sps2 * dt * dt)
        if abs(position_steps - last[1]) > reach + GLITCH_SLACK_STEPS:
            self.homing, self._last = True, None
            return True
        return False


class PanTracker:
    """The head's angle at any moment, from the pan board's reports (``PanState``).

    After a report the head follows the firmware's profile towards the target the board was
    moving to, and from the report's ``latency_ms`` on (what the pan controller measured of
    the board) towards the target commanded with it.
    """

    def __init__(self, home_rad: float, max_speed_radps: float, accel_radps2: float) -> None:
        self._states: deque[PanState] = deque(maxlen=HISTORY)
        self._home = home_rad
        self._speed, self._accel = max_speed_radps, accel_radps2

    def update(self, state: PanState) -> None:
        if not self._states or state.t_ns >= self._states[-1].t_ns:
            self._states.append(state)

    def _report_before(self, t_ns: int) -> PanState | None:
        """The newest report taken at or before ``t_ns`` (else the oldest we have)."""
        for s in reversed(self._states):
            if s.t_ns <= t_ns:
                return s
        return self._states[0] if self._states else None

    def _at(self, t_ns: int) -> tuple[float, float]:
        s = self._report_before(t_ns)
        if s is None:
            return self._home, 0.0
        dt = max(0.0, (t_ns - s.t_ns) / 1e9)
        first = min(dt, s.latency_ms / 1e3)
        pos, rate = stepper.simulate(s.angle_rad, s.rate_radps, s.target_rad, first, self._speed, self._accel)
        return stepper.simulate(pos, rate, s.commanded_rad, dt - first, self._speed, self._accel)

    def angle_at(self, t_ns: int) -> float:
        return self._at(t_ns)[0]

    def homing_at(self, t_ns: int) -> bool:
        """Was the head re-homing (its angle unknown) at ``t_ns``, by the reports around it?"""
        before = self._report_before(t_ns)
        after = next((s for s in self._states if s.t_ns > t_ns), None)
        return bool((before is not None and before.homing) or (after is not None and after.homing))

    def rate_at(self, t_ns: int) -> float:
        """Pan rate (rad/s) at ``t_ns`` by the same profile."""
        return self._at(t_ns)[1]


def dead_stop_radps(angle_rad: float, rate_radps: float, target_rad: float, accel_radps2: float) -> float:
    """The speed at which the profile's count stops dead on ``target_rad`` (0: it brakes in time)."""
    d = target_rad - angle_rad
    if rate_radps * d <= 0.0:
        return 0.0
    excess = rate_radps * rate_radps - 2.0 * accel_radps2 * abs(d)
    return math.sqrt(excess) if excess > 0.0 else 0.0


class SlipWatch:
    """Frames the head may have run on past its count: after a dead stop of the profile.

    Each pan report is checked twice: the target the board moves to now, from the reported
    angle and rate, and the target commanded with the report, from where the profile has the
    head once the latency is over. A frame from a predicted dead stop on (from ``DEAD_STOP_RADPS``)
    is suspect for ``SLIP_HOLD_NS``, or until the cameras have told: the pan check's offset moved
    after the stop (the steps lost are measured and taken off), or the first fix after it that
    the pan check could measure showed the offset in use within ``SLIP_CONFIRM_RAD`` (none lost).
    """

    def __init__(self, max_speed_radps: float, accel_radps2: float) -> None:
        self._speed, self._accel = max_speed_radps, accel_radps2
        self.stop_ns: int | None = None  # the latest predicted dead stop
        self._offset: float | None = None  # the pan check's offset at the first frame after it
        self._told = False  # the cameras have told what the stop cost
        self.stops = 0  # dead stops predicted

    def report(self, s: PanState) -> None:
        if s.homing:
            return
        stop = self._stop_ns(s.angle_rad, s.rate_radps, s.target_rad, s.t_ns)
        lat_s = s.latency_ms / 1e3
        pos, rate = stepper.simulate(s.angle_rad, s.rate_radps, s.target_rad, lat_s, self._speed, self._accel)
        later = self._stop_ns(pos, rate, s.commanded_rad, s.t_ns + int(lat_s * 1e9))
        for t in (stop, later):
            if t is not None and (self.stop_ns is None or t > self.stop_ns + SLIP_HOLD_NS // 4):
                self.stop_ns, self._offset, self._told = t, None, False
                self.stops += 1

    def _stop_ns(self, angle: float, rate: float, target: float, t_ns: int) -> int | None:
        """When the count stops dead on ``target`` (None: it brakes in time)."""
        if dead_stop_radps(angle, rate, target, self._accel) < DEAD_STOP_RADPS:
            return None
        return t_ns + int(abs(target - angle) / max(abs(rate), 1e-6) * 1e9)  # at about the speed it has

    def suspect(self, t_ns: int, offset_rad: float, measured_rad: float | None = None) -> bool:
        """Was the head perhaps off its count at ``t_ns``? ``offset_rad``: the pan check's offset
        now; ``measured_rad``: the whole offset its newest fix from the stop on showed, if any."""
        if self.stop_ns is None or self._told or not self.stop_ns <= t_ns <= self.stop_ns + SLIP_HOLD_NS:
            return False
        if self._offset is None:
            self._offset = offset_rad
        self._told = offset_rad != self._offset or (
            measured_rad is not None and abs(measured_rad - offset_rad) <= SLIP_CONFIRM_RAD)
        return not self._told
