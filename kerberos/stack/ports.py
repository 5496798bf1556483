"""Opening an actor's declared ports on the devices the config names.

``CameraPort("left")`` opens ``devices.camera_left`` (a V4L2 camera, recorded footage or
the simulator's camera) with the settings the stack asks of it; ``BoardPort("wheel")``
opens ``devices.wheel_port`` and checks that the wheel board answers there.
"""

from __future__ import annotations

from kerberos.actors.base import CameraPort, WebPort
from kerberos.errors import UserError
from kerberos.io.bus import Bus
from kerberos.io.cameras import CameraSettings, open_camera
from kerberos.io.serial_link import KickerBoardClient, PanBoardClient, WheelBoardClient, open_board

BOARD_CLIENTS = {"wheel": WheelBoardClient, "pan": PanBoardClient, "kicker": KickerBoardClient}


def camera_settings(camera: str, cfg) -> CameraSettings:
    """What the stack asks of a camera: size from the robot's config, rate from vision's."""
    r = cfg.robot
    w, h = (r.fisheye_size_px, r.fisheye_size_px) if camera == "fisheye" else (r.stereo_width_px, r.stereo_height_px)
    return CameraSettings(w, h, cfg.vision.frame_rate_hz, cfg.devices.camera_pixel_format)


def device_of(port, cfg) -> str:
    """The configured device behind a port (for health and logs)."""
    if isinstance(port, CameraPort):
        return getattr(cfg.devices, f"camera_{port.camera}")
    if isinstance(port, WebPort):
        return port.address
    return getattr(cfg.devices, f"{port.board}_port")


def parse_address(address: str) -> tuple[str, int]:
    """``HOST:PORT`` of a web page; UserError naming it otherwise."""
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise UserError(f"web address {address!r}: use HOST:PORT, e.g. 127.0.0.1:8080")
    return host, int(port)


async def open_port(port, cfg, bus: Bus):
    """The opened device; raises DeviceMissing while it is not there (UserError if it never can be)."""
    if isinstance(port, WebPort):
        from kerberos.io.web import WebUI  # only the coach serves a page

        ui = WebUI(*parse_address(port.address), bus)
        await ui.open()
        return ui
    if isinstance(port, CameraPort):
        device = open_camera(device_of(port, cfg), port.camera, camera_settings(port.camera, cfg), bus)
        await device.open()
        return device
    return await open_board(BOARD_CLIENTS[port.board], device_of(port, cfg), cfg.devices.baudrate)
