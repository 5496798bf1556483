"""Camera devices behind one interface: V4L2 through OpenCV, recorded footage, or the simulator's.

A device is opened by the runner as an actor's port (``open_camera``); ``read_into(out)``
fills a frame buffer (a slot of the grabber's ring) and returns the capture time on the
host's monotonic clock (or the simulator's clock). Specs (``devices.camera_<name>``):

- ``v4l2:/dev/video0`` (or ``v4l2:0``): a real camera; resolution, pixel format and frame
  rate from the settings, a one-frame driver buffer so a frame is never old, the driver's
  capture timestamp where it gives one;
- ``file:/path/match.avi?fps=25&loop=1``: a video file played at ``fps`` (default: the
  configured frame rate), looping unless ``loop=0``;
- ``images:/path/dir?fps=5&loop=1``: the images of a folder (jpg, png, bmp) in name order;
- ``sim``: the simulator's camera: it exposes each frame into a sensor ring
  (``kerberos-<robot>-sim_<camera>``, like a driver's DMA buffers) and announces it with an
  ``Exposure``; the device copies it into the grabber's slot.

Error handling: a device that cannot be opened raises ``DeviceMissing`` (the runner waits
for it); one that stops delivering raises ``CameraLost`` (a ``DeviceLost``: the runner
reopens it). A spec that can never work (unknown kind, a file that does not exist) is the
user's error: ``check_camera_spec`` raises ``UserError`` at start-up.
"""

from __future__ import annotations

import asyncio
import os
import time
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import parse_qs

import numpy as np

from kerberos.errors import UserError
from kerberos.io.bus import Bus, Inbox
from kerberos.io.devices import DeviceLost, DeviceMissing
from kerberos.io.frames import FrameRing, FrameRingError, ring_name

SIM_READ_TIMEOUT_S = 30.0  # no exposure for this long: the simulator is gone
REAL_READ_TIMEOUT_S = 1.0  # a live camera that gives no frame for this long is lost
CLOCK_SKEW_MAX_S = 1.0  # a driver timestamp further than this from the host clock is ignored
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp")
KINDS = ("sim", "v4l2", "file", "images")


class CameraLost(DeviceLost):
    """The camera stopped delivering frames (unplugged, driver crash, simulator gone)."""


@dataclass(frozen=True, slots=True)
class CameraSettings:
    """What the stack asks of a camera: its image size, frame rate and pixel format."""

    width_px: int
    height_px: int
    fps: float
    pixel_format: str = ""  # V4L2 fourcc such as "MJPG" or "YUYV"; "" = the driver's default


@dataclass(frozen=True, slots=True)
class CameraSpec:
    kind: str
    path: str
    options: dict

    @classmethod
    def parse(cls, spec: str) -> "CameraSpec":
        """Split ``kind:path?options``; raises UserError naming the spec."""
        if spec == "sim":
            return cls("sim", "", {})
        kind, sep, rest = spec.partition(":")
        if not sep or kind not in KINDS or not rest:
            raise UserError(f"camera spec {spec!r}: use sim, v4l2:/dev/videoN, file:PATH or images:DIR")
        path, _, query = rest.partition("?")
        opts = {k: v[-1] for k, v in parse_qs(query, strict_parsing=False).items()}
        unknown = set(opts) - {"fps", "loop"}
        if unknown:
            raise UserError(f"camera spec {spec!r}: unknown option {sorted(unknown)[0]!r} (fps, loop)")
        return cls(kind, path, opts)


def check_camera_spec(spec: str) -> None:
    """Refuse at start-up what can never work: a bad spec, recorded footage that is not there."""
    s = CameraSpec.parse(spec)
    if s.kind in ("file", "images"):
        p = Path(s.path)
        if not (p.is_file() if s.kind == "file" else p.is_dir()):
            raise UserError(f"camera spec {spec!r}: no such {'file' if s.kind == 'file' else 'folder'} {p}")
        try:
            fps = float(s.options.get("fps", "1"))
        except ValueError:
            fps = -1.0
        if not fps > 0:
            raise UserError(f"camera spec {spec!r}: fps must be a positive number")


def open_camera(spec: str, camera: str, settings: CameraSettings, bus: Bus):
    """The device for ``spec`` (not yet opened: ``await device.open()``)."""
    s = CameraSpec.parse(spec)
    if s.kind == "sim":
        return SimCameraDevice(ring_name(bus.robot, f"sim_{camera}"), camera, settings, bus)
    if s.kind == "v4l2":
        return V4L2Camera(s.path, settings)
    fps = float(s.options.get("fps", settings.fps))
    loop = s.options.get("loop", "1") not in ("0", "false", "no")
    return PlaybackCamera(s.kind, s.path, settings, fps, loop)


class SimCameraDevice:
    """The simulator's camera: frames exposed into a sensor ring, announced on the bus."""

    def __init__(self, sensor_ring: str, camera: str, settings: CameraSettings, bus: Bus) -> None:
        self.sensor_ring, self.camera, self.bus = sensor_ring, camera, bus
        self.width_px, self.height_px = settings.width_px, settings.height_px
        self.name = f"sim:{sensor_ring}"
        self._inbox = Inbox()
        self._sub = None
        self._ring: FrameRing | None = None
        self.lost = 0

    async def open(self) -> None:
        try:
            self._ring = FrameRing.attach(self.sensor_ring)
        except FrameRingError as exc:
            raise DeviceMissing(self.name, str(exc)) from None
        if self._ring.shape != (self.height_px, self.width_px, 3):
            self._ring.close()
            raise DeviceMissing(self.name, f"sensor is {self._ring.width}x{self._ring.height}, "
                                f"expected {self.width_px}x{self.height_px}")
        self._sub = self.bus.subscribe("exposure", self._inbox, camera=self.camera)

    async def read_into(self, out: np.ndarray) -> int:
        while True:
            try:  # asyncio.timeout, not wait_for: on 3.11 wait_for can swallow a cancel
                async with asyncio.timeout(SIM_READ_TIMEOUT_S):
                    _, _, exp = await self._inbox.get()
            except TimeoutError:
                raise CameraLost(self.name, f"no exposure in {SIM_READ_TIMEOUT_S:.0f} s") from None
            ring = self._ring
            view = ring.read(exp.seq, ring.slot_of(exp.seq))
            if view is None:
                self.lost += 1  # already overwritten: we were too slow for the sensor
                continue
            np.copyto(out, view.pixels)
            if view.valid():
                return exp.t_ns
            self.lost += 1

    async def close(self) -> None:
        if self._sub is not None:
            self.bus.unsubscribe(self._sub)
            self._sub = None
        if self._ring is not None:
            self._ring.close()
            self._ring = None


def _fit(img: np.ndarray, out: np.ndarray) -> None:
    """Copy ``img`` into ``out``, resized (INTER_AREA) and made 3-channel BGR if needed."""
    import cv2

    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    if img.shape[:2] != out.shape[:2]:
        cv2.resize(img, (out.shape[1], out.shape[0]), dst=out, interpolation=cv2.INTER_AREA)
    else:
        np.copyto(out, img)


class V4L2Camera:
    """A real camera through cv2.VideoCapture's V4L2 backend, read in a worker thread."""

    def __init__(self, path: str, settings: CameraSettings) -> None:
        self.path, self.settings = path, settings
        self.name = f"v4l2:{path}"
        self.width_px, self.height_px = settings.width_px, settings.height_px
        self._cap = None

    async def open(self) -> None:
        import cv2

        if not self.path.isdigit() and not os.path.exists(self.path):
            raise DeviceMissing(self.name, "no such device")
        src = int(self.path) if self.path.isdigit() else self.path
        cap = await asyncio.to_thread(cv2.VideoCapture, src, cv2.CAP_V4L2)
        if not cap.isOpened():
            raise DeviceMissing(self.name, "cannot open")
        s = self.settings
        if s.pixel_format:
            cap.set(cv2.CAP_PROP_FOURCC, cv2.VideoWriter_fourcc(*s.pixel_format[:4].ljust(4)))
        cap.set(cv2.CAP_PROP_FRAME_WIDTH, s.width_px)
        cap.set(cv2.CAP_PROP_FRAME_HEIGHT, s.height_px)
        cap.set(cv2.CAP_PROP_FPS, s.fps)
        cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)  # one buffer: the frame we read is the newest
        self._cap = cap

    def _grab(self, out: np.ndarray) -> tuple[bool, int]:
        import cv2

        if not self._cap.grab():
            return False, 0
        host_ns = time.monotonic_ns()
        ok, img = self._cap.retrieve()
        if not ok or img is None:
            return False, 0
        _fit(img, out)
        # the driver's buffer timestamp (CLOCK_MONOTONIC for UVC) is the exposure; use it
        # when it is plausible, else the moment the frame was dequeued
        drv_ns = int(self._cap.get(cv2.CAP_PROP_POS_MSEC) * 1e6)
        return True, drv_ns if 0 <= host_ns - drv_ns <= CLOCK_SKEW_MAX_S * 1e9 else host_ns

    async def read_into(self, out: np.ndarray) -> int:
        try:
            async with asyncio.timeout(REAL_READ_TIMEOUT_S):
                ok, t_ns = await asyncio.to_thread(self._grab, out)
        except TimeoutError:
            raise CameraLost(self.name, f"no frame in {REAL_READ_TIMEOUT_S:.0f} s") from None
        if not ok:
            raise CameraLost(self.name, "returned no image")
        return t_ns

    async def close(self) -> None:
        if self._cap is not None:
            await asyncio.to_thread(self._cap.release)
            self._cap = None


class PlaybackCamera:
    """Recorded footage as a camera: a video file or a folder of images, at ``fps``.

    Each frame is delivered when it falls due on the host's monotonic clock and stamped
    with that time, as if it had been captured then.
    """

    def __init__(self, kind: str, path: str, settings: CameraSettings, fps: float, loop: bool) -> None:
        self.kind, self.path, self.fps, self.loop = kind, path, fps, loop
        self.name = f"{kind}:{path}"
        self.width_px, self.height_px = settings.width_px, settings.height_px
        self._cap = None
        self._files: list[Path] = []
        self._index = 0
        self._due_ns = 0
        self.frames_played = 0
        self.ended = False

    async def open(self) -> None:
        import cv2

        if self.kind == "images":
            p = Path(self.path)
            self._files = sorted(f for f in p.rglob("*") if f.suffix.lower() in IMAGE_SUFFIXES) if p.is_dir() else []
            if not self._files:
                raise DeviceMissing(self.name, "no images")
        else:
            if not Path(self.path).is_file():
                raise DeviceMissing(self.name, "no such file")
            self._cap = await asyncio.to_thread(cv2.VideoCapture, self.path)
            if not self._cap.isOpened():
                raise DeviceMissing(self.name, "cannot decode")
        self._index = 0
        self._due_ns = time.monotonic_ns() - int(1e9 / self.fps)

    def _next_image(self) -> np.ndarray | None:
        import cv2

        if self.kind == "images":
            if self._index >= len(self._files):
                if not self.loop:
                    return None
                self._index = 0
            img = cv2.imread(str(self._files[self._index]), cv2.IMREAD_COLOR)
            self._index += 1
            return img
        ok, img = self._cap.read()
        if not ok and self.loop:
            self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
            ok, img = self._cap.read()
        return img if ok else None

    async def read_into(self, out: np.ndarray) -> int:
        img = await asyncio.to_thread(self._next_image)
        if img is None:
            self.ended = True  # a recording played once is over: no more frames, no error
            await asyncio.Event().wait()
        # due one period after the last frame; a reader that fell behind is not caught up
        self._due_ns = max(self._due_ns + int(1e9 / self.fps), time.monotonic_ns())
        await asyncio.sleep(max(0.0, (self._due_ns - time.monotonic_ns()) / 1e9))
        _fit(img, out)
        self.frames_played += 1
        return self._due_ns

    async def close(self) -> None:
        if self._cap is not None:
            await asyncio.to_thread(self._cap.release)
            self._cap = None
