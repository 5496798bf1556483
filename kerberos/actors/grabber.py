"""Grabber actors: one per camera (left, right, fisheye). Seed 4.3.5 "Frame grabbers".

A grabber owns its camera device and the camera's shared-memory frame ring. It writes
each frame once, straight from the device into a ring slot, and publishes a ``FrameRef``
(camera, seq, slot, capture time). A camera that disappears is counted, logged and
reopened with back-off; the ring and its readers survive.
"""

from __future__ import annotations

import asyncio
import logging

from kerberos.actors.base import Actor, Out
from kerberos.io.cameras import CameraLost, open_camera
from kerberos.io.frames import FrameRing, ring_name
from kerberos.world.messages import FrameRef

log = logging.getLogger(__name__)

REOPEN_BACKOFF_S = 0.5
REOPEN_BACKOFF_MAX_S = 5.0


class Grabber(Actor):
    produces = ("frame",)

    def __init__(self, cfg, camera: str) -> None:
        super().__init__(cfg)
        self.camera = camera
        self.name = f"grabber_{camera}"
        self.device = None
        self.ring: FrameRing | None = None

    async def start(self, ctx) -> None:
        spec = getattr(self.cfg.devices, f"camera_{self.camera}")
        self.device = open_camera(spec, self.camera, ctx.bus, self.cfg)
        await self.device.open()
        w, h = self.device.width_px, self.device.height_px
        self.ring = FrameRing.create(ring_name(ctx.bus.robot, self.camera), w, h, 3,
                                     n_slots=self.cfg.vision.ring_slots)

    async def run_source(self, ctx, emit) -> None:
        backoff = REOPEN_BACKOFF_S
        pending = None
        while True:
            # a slot begun for a frame the camera never delivered is reused for the next one
            seq, slot, view = pending = pending or self.ring.begin_write()
            try:
                t_ns = await self.device.read_into(view)
            except CameraLost as exc:
                self.stats.errors += 1
                log.warning("%s: camera lost (%s); reopening in %.1fs", self.name, exc, backoff)
                await asyncio.sleep(backoff)
                backoff = min(backoff * 2, REOPEN_BACKOFF_MAX_S)
                await self.device.reopen()
                continue
            backoff = REOPEN_BACKOFF_S
            self.ring.commit(seq, t_ns)
            pending = None
            self.stats.handled += 1
            emit([Out("frame", FrameRef(camera=self.camera, seq=seq, slot=slot, t_ns=t_ns,
                                        width_px=self.ring.width, height_px=self.ring.height),
                      {"camera": self.camera})])

    async def stop(self) -> None:
        if self.device is not None:
            await self.device.close()
        if self.ring is not None:
            self.ring.close()
