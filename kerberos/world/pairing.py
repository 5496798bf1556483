"""Pairing left and right frames of the unsynchronised stereo cameras (seed 4.3.5).

The seed's cameras "have no linking abilities": the grabbers run free, so a stereo pair
is the newest left and the newest right frame, at most about one frame period apart
(1/25 Hz = 0.04 s). ``StereoPairer`` receives frame references one by one and emits a
pair as soon as both sides have a fresh, unused frame close enough in time.
"""

from __future__ import annotations

from dataclasses import dataclass

from kerberos.world.messages import FrameRef

PAIR_SLACK = 1.15  # the free-running cameras' captures drift by up to a frame plus jitter


@dataclass
class StereoPairer:
    max_dt_ns: int  # at most this apart: a frame period plus jitter (``for_frame_period``)
    _left: FrameRef | None = None
    _right: FrameRef | None = None
    dropped: int = 0

    @classmethod
    def for_frame_period(cls, frame_period_ns: int) -> "StereoPairer":
        """Pairs at most a frame period plus 15% of jitter apart."""
        return cls(max_dt_ns=int(frame_period_ns * PAIR_SLACK))

    def add(self, ref: FrameRef) -> tuple[FrameRef, FrameRef] | None:
        """Take a frame reference; return (left, right) when a pair is complete."""
        if ref.camera == "left":
            self.dropped += self._left is not None
            self._left = ref
        elif ref.camera == "right":
            self.dropped += self._right is not None
            self._right = ref
        else:
            raise ValueError(f"not a stereo camera: {ref.camera!r}")
        if self._left is None or self._right is None:
            return None
        if abs(self._left.t_ns - self._right.t_ns) > self.max_dt_ns:
            # the older side can never pair with anything newer: drop it
            if self._left.t_ns < self._right.t_ns:
                self._left = None
            else:
                self._right = None
            self.dropped += 1
            return None
        pair = (self._left, self._right)
        self._left = self._right = None
        return pair
