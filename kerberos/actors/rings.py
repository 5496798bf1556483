"""Reading the cameras' frame rings from an actor: attached when first needed, again when made anew."""

from __future__ import annotations

from kerberos.actors.base import Refused
from kerberos.io.frames import FrameRing, FrameRingError, ring_name


class RingReader:
    """Attach camera rings lazily (a grabber may start after its readers) and again when a
    restarted grabber made its ring anew."""

    def __init__(self, robot: str) -> None:
        self.robot = robot
        self.rings: dict[str, FrameRing] = {}

    def view(self, ref):
        """The frame's zero-copy view, None if it is gone already; Refused if it cannot be ours."""
        ring = self._ring(ref.camera)
        if ring.replaced():
            ring.close()
            ring = self._ring(ref.camera, fresh=True)
        if (ref.width_px, ref.height_px) != (ring.width, ring.height):
            raise Refused(f"frame {ref.width_px}x{ref.height_px} for a {ring.width}x{ring.height} ring")
        if ref.slot != ring.slot_of(ref.seq):
            raise Refused(f"frame {ref.seq} named slot {ref.slot} of a {ring.n_slots}-slot ring")
        return ring.read(ref.seq, ref.slot)

    def latest(self, camera: str):
        """The newest complete frame of ``camera`` (a zero-copy view), None if there is none yet."""
        try:
            ring = self._ring(camera)
        except Refused:
            return None
        if ring.replaced():
            ring.close()
            self.rings.pop(camera, None)
            return None
        return ring.latest()

    def _ring(self, camera: str, fresh: bool = False) -> FrameRing:
        ring = None if fresh else self.rings.get(camera)
        if ring is None:
            try:
                ring = self.rings[camera] = FrameRing.attach(ring_name(self.robot, camera))
            except FrameRingError as exc:
                self.rings.pop(camera, None)
                raise Refused(str(exc)) from None
        return ring

    def close(self) -> None:
        for r in self.rings.values():
            r.close()
        self.rings.clear()
