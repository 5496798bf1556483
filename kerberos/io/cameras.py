"""Camera devices behind one interface: a real camera through OpenCV, or the simulator's.

``read_into(out)`` fills a frame buffer (a slot of the grabber's ring) and returns the
capture time. A device that stops delivering raises ``CameraLost``; the grabber counts it
and calls ``reopen``.

The simulated camera is a device like any other: the simulator exposes each frame into
a sensor ring (``kerberos-<robot>-sim_<camera>``, like a driver's DMA buffers) and
announces it with an ``Exposure`` message; the device copies it into the grabber's slot.
"""

from __future__ import annotations

import asyncio
import time

import numpy as np

from kerberos.io.bus import Bus, Inbox
from kerberos.io.frames import FrameRing, FrameRingError, ring_name

SIM_READ_TIMEOUT_S = 30.0  # no exposure for this long: the simulator is gone
REAL_READ_TIMEOUT_S = 1.0


class CameraLost(RuntimeError):
    """The camera stopped delivering frames (unplugged, driver crash, simulator gone)."""


def open_camera(spec: str, camera: str, bus: Bus, cfg):
    """A device for ``spec``: ``sim`` or ``v4l2:<path or index>``."""
    if spec == "sim":
        return SimCameraDevice(camera, bus, cfg)
    if spec.startswith("v4l2:"):
        return OpenCVCameraDevice(spec[5:], camera, cfg)
    raise ValueError(f"devices.camera_{camera}: unknown camera spec {spec!r} (use 'sim' or 'v4l2:/dev/videoN')")


def camera_size(camera: str, cfg) -> tuple[int, int]:
    r = cfg.robot
    if camera == "fisheye":
        return r.fisheye_size_px, r.fisheye_size_px
    return r.stereo_width_px, r.stereo_height_px


class SimCameraDevice:
    """The simulator's camera: frames exposed into a sensor ring, announced on the bus."""

    def __init__(self, camera: str, bus: Bus, cfg) -> None:
        self.camera, self.bus = camera, bus
        self.width_px, self.height_px = camera_size(camera, cfg)
        self._inbox = Inbox()
        self._sub = None
        self._ring: FrameRing | None = None
        self.lost = 0

    async def open(self) -> None:
        self._sub = self.bus.subscribe("exposure", self._inbox, camera=self.camera)

    async def reopen(self) -> None:
        if self._ring is not None:
            self._ring.close()
            self._ring = None

    async def read_into(self, out: np.ndarray) -> int:
        while True:
            try:
                _, _, exp = await asyncio.wait_for(self._inbox.get(), SIM_READ_TIMEOUT_S)
            except asyncio.TimeoutError:
                raise CameraLost(f"no exposure from the simulator in {SIM_READ_TIMEOUT_S:.0f}s") from None
            ring = self._attach()
            view = ring.read(exp.seq, ring.slot_of(exp.seq))
            if view is None:
                self.lost += 1  # already overwritten: we were too slow for the sensor
                continue
            np.copyto(out, view.pixels)
            if view.valid():
                return exp.t_ns
            self.lost += 1

    def _attach(self) -> FrameRing:
        if self._ring is None:
            try:
                self._ring = FrameRing.attach(ring_name(self.bus.robot, f"sim_{self.camera}"))
            except FrameRingError as exc:
                raise CameraLost(str(exc)) from None
        return self._ring

    async def close(self) -> None:
        if self._sub is not None:
            self.bus.unsubscribe(self._sub)
            self._sub = None
        await self.reopen()


class OpenCVCameraDevice:
    """A real camera through cv2.VideoCapture (V4L2), read in a worker thread."""

    def __init__(self, path: str, camera: str, cfg) -> None:
        self.path, self.camera = path, camera
        self.width_px, self.height_px = camera_size(camera, cfg)
        self._cap = None

    async def open(self) -> None:
        import cv2

        src = int(self.path) if self.path.isdigit() else self.path
        self._cap = await asyncio.to_thread(cv2.VideoCapture, src, cv2.CAP_V4L2)
        if not self._cap.isOpened():
            raise CameraLost(f"cannot open camera {self.path}")
        self._cap.set(cv2.CAP_PROP_FRAME_WIDTH, self.width_px)
        self._cap.set(cv2.CAP_PROP_FRAME_HEIGHT, self.height_px)

    async def reopen(self) -> None:
        await self.close()
        await self.open()

    async def read_into(self, out: np.ndarray) -> int:
        import cv2

        try:
            ok, img = await asyncio.wait_for(asyncio.to_thread(self._cap.read), REAL_READ_TIMEOUT_S)
        except asyncio.TimeoutError:
            raise CameraLost(f"camera {self.path} gave no frame in {REAL_READ_TIMEOUT_S}s") from None
        t_ns = time.monotonic_ns()
        if not ok or img is None:
            raise CameraLost(f"camera {self.path} returned no image")
        if img.shape[:2] != out.shape[:2]:
            img = cv2.resize(img, (out.shape[1], out.shape[0]), interpolation=cv2.INTER_AREA)
        np.copyto(out, img)
        return t_ns

    async def close(self) -> None:
        if self._cap is not None:
            await asyncio.to_thread(self._cap.release)
            self._cap = None
