"""Grabber actors: one per camera (left, right, fisheye). Seed 4.3.5 "Frame grabbers".

A grabber reads its camera (its declared port, opened by the runner) and owns the camera's
shared-memory frame ring. It writes each frame once, straight from the device into a ring
slot, and publishes a ``FrameRef`` (camera, seq, slot, capture time). A camera that
disappears raises ``CameraLost``; the runner reopens it and the grabber goes on in the
same ring, reusing the slot it had begun, so its readers survive.
"""

from __future__ import annotations

from kerberos.actors.base import Actor, CameraPort, Out
from kerberos.io.frames import FrameRing, ring_name
from kerberos.world.messages import FrameRef


class Grabber(Actor):
    produces = ("frame",)

    def __init__(self, cfg, camera: str) -> None:
        super().__init__(cfg)
        self.camera = camera
        self.name = f"grabber_{camera}"
        self.ports = {"camera": CameraPort(camera)}
        self.device = None
        self.ring: FrameRing | None = None
        self._pending: tuple | None = None  # a slot begun for a frame the camera never delivered

    async def start(self, ctx) -> None:
        self.device = ctx.port("camera")
        if self.ring is None:
            self.ring = FrameRing.create(ring_name(ctx.bus.robot, self.camera), self.device.width_px,
                                         self.device.height_px, 3, n_slots=self.cfg.vision.ring_slots)

    async def run_source(self, ctx, emit) -> None:
        while True:
            seq, slot, view = self._pending = self._pending or self.ring.begin_write()
            t_ns = await self.device.read_into(view)
            self.ring.commit(seq, t_ns)
            self._pending = None
            self.stats.handled += 1
            emit([Out("frame", FrameRef(camera=self.camera, seq=seq, slot=slot, t_ns=t_ns,
                                        width_px=self.ring.width, height_px=self.ring.height),
                      {"camera": self.camera})])

    def close(self) -> None:
        if self.ring is not None:
            self.ring.close()
            self.ring = None
