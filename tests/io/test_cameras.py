"""Cameras: specs, recorded footage played at its rate, and a video file that feeds the real stack."""

import asyncio
import math
import time
import uuid
from pathlib import Path

import cv2
import numpy as np
import pytest

from kerberos import config
from kerberos.errors import UserError
from kerberos.io.bus import Bus, Inbox
from kerberos.io.cameras import CameraSettings, CameraSpec, PlaybackCamera, check_camera_spec, open_camera
from kerberos.io.clock import MonotonicClock
from kerberos.io.devices import DeviceMissing
from kerberos.sim.render import Renderer
from kerberos.sim.scene import Scene
from kerberos.stack.launch import LocalStack
from kerberos.world.planner import base_pose

MSL = Path(__file__).resolve().parents[1] / "data" / "msl-real" / "r2"


@pytest.mark.parametrize("spec, words", [
    ("usb:/dev/video0", "use sim, v4l2"),
    ("v4l2:", "use sim, v4l2"),
    ("file:/nonexistent/match.avi", "no such file"),
    ("images:/nonexistent", "no such folder"),
    (f"images:{MSL}?fps=0", "fps must be a positive number"),
    (f"images:{MSL}?speed=2", "unknown option 'speed'"),
])
def test_a_camera_spec_that_cannot_work_is_refused_at_start(spec, words):
    with pytest.raises(UserError, match=words):
        check_camera_spec(spec)


def test_specs_parse_into_kind_path_and_options():
    s = CameraSpec.parse("file:/data/match.avi?fps=12.5&loop=0")
    assert (s.kind, s.path, s.options) == ("file", "/data/match.avi", {"fps": "12.5", "loop": "0"})
    assert CameraSpec.parse("sim").kind == "sim"


@pytest.mark.asyncio
async def test_a_folder_of_real_images_plays_at_its_rate_resized_to_the_camera():
    cam = PlaybackCamera("images", str(MSL), CameraSettings(320, 240, 25.0), fps=20.0, loop=True)
    await cam.open()
    out = np.zeros((240, 320, 3), np.uint8)
    try:
        stamps = [await cam.read_into(out) for _ in range(len(cam._files) + 2)]  # loops round
    finally:
        await cam.close()
    gaps = np.diff(stamps) / 1e6
    assert np.all(gaps >= 49.0) and np.median(gaps) == pytest.approx(50.0, abs=2.0)  # 20 fps, never early
    first = cv2.resize(cv2.imread(str(cam._files[1])), (320, 240), interpolation=cv2.INTER_AREA)
    assert out.mean() > 10  # a real picture, and the loop came back round to the second image:
    assert np.array_equal(out, first)


@pytest.mark.asyncio
async def test_a_missing_device_is_missing_not_an_error(tmp_path):
    for spec in ("v4l2:/dev/kerberos_no_camera", f"images:{tmp_path}"):
        cam = open_camera(spec, "left", CameraSettings(320, 240, 25.0), None)
        with pytest.raises(DeviceMissing):
            await cam.open()


def _fisheye_video(path: Path, cfg, ball_xy: tuple[float, float], frames: int = 50) -> None:
    """A recording of the fisheye camera: the simulator's renderer, a still ball, MJPG as cameras give it."""
    r = Renderer(cfg.field, cfg.robot, seed=3)
    pose = base_pose(cfg.field, cfg.planner)
    scene = Scene(ball_xyz_m=(*ball_xy, cfg.field.ball_radius_m), ball_vel_mps=(0.0, 0.0, 0.0),
                  keeper_xy_theta=(pose.x_m, pose.y_m, pose.theta_rad))
    size = cfg.robot.fisheye_size_px
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (size, size))
    img = np.zeros((size, size, 3), np.uint8)
    for _ in range(frames):
        r.render_fisheye(scene, img)
        writer.write(img)
    writer.release()


@pytest.mark.asyncio
async def test_a_video_file_camera_feeds_the_stack(tmp_path):
    video = tmp_path / "fisheye.avi"
    ball = (-3.0, 0.6)
    robot = f"test_{uuid.uuid4().hex[:8]}"
    cfg = config.load(None, {"bus.robot": robot, "launch.clock": "realtime",
                             "devices.camera_fisheye": f"file:{video}?fps=25"})
    _fisheye_video(video, cfg, ball)
    async with Bus(cfg.bus) as bus:
        seen = Inbox()
        bus.subscribe("ball_fisheye", seen)
        stack = LocalStack(cfg, bus, MonotonicClock(), ["grabber_fisheye", "fisheye_locator"])
        task = asyncio.create_task(stack.run())
        try:
            obs = []
            t0 = time.monotonic()
            while len(obs) < 20 and time.monotonic() - t0 < 20:
                _, _, o = await asyncio.wait_for(seen.get(), 20)
                obs.append(o)
        finally:
            task.cancel()
            await asyncio.gather(task, return_exceptions=True)
    assert len(obs) == 20 and all(o.seen for o in obs)
    assert all(o.cause_camera == "fisheye" for o in obs)
    pose = base_pose(cfg.field, cfg.planner)
    dx, dy = ball[0] - pose.x_m, ball[1] - pose.y_m
    local = (math.cos(pose.theta_rad) * dx + math.sin(pose.theta_rad) * dy,
             -math.sin(pose.theta_rad) * dx + math.cos(pose.theta_rad) * dy)
    err = [math.hypot(o.x_m - local[0], o.y_m - local[1]) for o in obs]
    assert max(err) < 0.1 * math.hypot(*local)  # the seed's 10% of distance, from a compressed recording

