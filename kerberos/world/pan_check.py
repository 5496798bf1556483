"""Steps the pan stepper lost, seen by the two cameras (seed 7.1, "returned the wrong angle").

A stepper whose rotor slips goes on counting as if it had not: from then on the board reports
an angle the head is not at, and the stereo pair sees the world turned about the pan axis by the
steps it lost. The fisheye hangs from the body and does not pan. A ball on the floor that both
see at nearly the same moment tells the error: the difference of its two bearings about the pan
axis. ``PanOffsetCheck`` keeps the recent differences and says by how much the reported pan is
off (``offset_rad``, to subtract from the board's angle) once enough of them agree; a homing run
(the board counts from its switch again) clears it.

Pure: observations in, an angle out; times are the frames' capture times.
"""

from __future__ import annotations

import math
from collections import deque

from kerberos.world.messages import BallObservation

WINDOW = 7  # bearing differences kept
AGREE = 5  # ... of which this many within AGREE_RAD of their median make an estimate
AGREE_RAD = math.radians(0.5)
DEAD_BAND_RAD = math.radians(0.6)
CHANGE_RAD = math.radians(0.2)  # the estimate moves when the evidence moved more than its noise  # a smaller offset is the two calibrations' residual, not lost steps
MAX_GAP_NS = 60_000_000  # the two fisheye fixes around a stereo fix at most this far apart ...
MAX_SPEED_MPS = 4.0  # ... and the ball between them no faster (a linear interpolation holds)
RANGE_M = (0.6, 5.0)  # where both bearings are good (nearer: under the head's view; farther: small blobs)
FLOOR_Z_M = 0.2  # a stereo fix above this is in the air: the fisheye's floor point is not the ball's
STALE_NS = 3_000_000_000  # differences older than this are forgotten


class PanOffsetCheck:
    """How far the pan board's count is off the head, from stereo and fisheye fixes of one ball.

    ``axis_xy``: the pan axis in the robot frame (m). Feed every fisheye and stereo observation
    (``fisheye``, ``stereo``, in any order: a stereo fix waits for the fisheye fix after it) and
    say which offset the stereo fix was located with; ``reset`` after a homing run.
    """

    def __init__(self, axis_xy: tuple[float, float] = (0.0, 0.0)) -> None:
        self.axis = axis_xy
        self.offset_rad = 0.0
        self._fisheye: deque[tuple[int, float, float]] = deque(maxlen=8)  # (t, x, y) floor fixes
        self._waiting: deque[tuple[int, float, float, float]] = deque(maxlen=8)  # (t, x, y, offset used)
        self._diffs: deque[tuple[int, float]] = deque(maxlen=WINDOW)  # (t, whole offset)
        self.estimates = 0  # how often the offset changed

    def reset(self) -> None:
        self.offset_rad = 0.0
        self._waiting.clear()
        self._diffs.clear()

    def fisheye(self, obs: BallObservation) -> None:
        if obs.seen:
            self._fisheye.append((obs.t_ns, obs.x_m, obs.y_m))
            self._pair()

    def stereo(self, obs: BallObservation, offset_used_rad: float) -> None:
        if obs.seen and obs.z_m < FLOOR_Z_M and RANGE_M[0] <= math.hypot(obs.x_m, obs.y_m) <= RANGE_M[1]:
            self._waiting.append((obs.t_ns, obs.x_m, obs.y_m, offset_used_rad))
            self._pair()

    def measured_since(self, t_ns: int) -> float | None:
        """The whole offset the newest stereo fix taken at or after ``t_ns`` showed (None: none yet)."""
        return self._diffs[-1][1] if self._diffs and self._diffs[-1][0] >= t_ns else None

    def _pair(self) -> None:
        keep = deque(maxlen=self._waiting.maxlen)
        for t, x, y, used in self._waiting:
            xy = self._fisheye_at(t)
            if xy is None:
                if not self._fisheye or self._fisheye[-1][0] < t:
                    keep.append((t, x, y, used))  # its fisheye fix after it may still come
                continue
            seen = self._bearing(x, y) - self._bearing(*xy)
            self._diffs.append((t, used + math.remainder(seen, 2 * math.pi)))
        self._waiting = keep
        self._estimate()

    def _fisheye_at(self, t: int) -> tuple[float, float] | None:
        """The fisheye's floor fix at ``t``, between the two around it; None if there are none such."""
        for (t0, x0, y0), (t1, x1, y1) in zip(self._fisheye, list(self._fisheye)[1:]):
            if t0 <= t <= t1 and 0 < t1 - t0 <= MAX_GAP_NS:
                if math.hypot(x1 - x0, y1 - y0) > MAX_SPEED_MPS * (t1 - t0) / 1e9:
                    return None
                a = (t - t0) / (t1 - t0)
                x, y = x0 + a * (x1 - x0), y0 + a * (y1 - y0)
                return (x, y) if RANGE_M[0] <= math.hypot(x, y) <= RANGE_M[1] else None
        return None

    def _bearing(self, x: float, y: float) -> float:
        return math.atan2(y - self.axis[1], x - self.axis[0])

    def _estimate(self) -> None:
        newest = self._diffs[-1][0] if self._diffs else 0
        recent = sorted(d for t, d in self._diffs if newest - t <= STALE_NS)
        if len(recent) < AGREE:
            return
        median = recent[len(recent) // 2]
        if sum(abs(d - median) <= AGREE_RAD for d in recent) < AGREE:
            return  # the head's error changed within the window, or the fixes disagree: wait
        new = median if abs(median) >= DEAD_BAND_RAD else 0.0
        if abs(new - self.offset_rad) > CHANGE_RAD:
            self.offset_rad = new
            self.estimates += 1
