"""StereoCalibration: plain data round trip, validation, and the rig it builds."""

import cv2
import numpy as np
import pytest

from kerberos.config import VisionConfig
from kerberos.world import geometry as g
from kerberos.world.cameras import StereoRig
from kerberos.world.vision import stereo as st
from kerberos.world.vision.blobs import Blob
from kerberos.world.vision.calibration import StereoCalibration, board_points, calibrate_stereo


def _calibration_of(rig: StereoRig) -> StereoCalibration:
    """What a perfect calibration of ``rig`` would measure."""
    T = rig.T_right_left()
    rect = rig.rectification()
    return StereoCalibration((rig.left.width_px, rig.left.height_px), rig.left.K, rig.left.D, rig.right.K,
                             rig.right.D, T[:3, :3], T[:3, 3], rect["R1"], rect["R2"], rect["P1"], rect["P2"],
                             rect["Q"], 0.2, 0.15, 0.16, 1.0)


@pytest.fixture
def tilted_rig(robot):
    base = robot.stereo_rig()
    return StereoRig(base.left, base.right, base.baseline_m, right_rpy_rad=(0.01, -0.02, 0.015))


def test_board_points_are_the_grid_in_square_units():
    pts = board_points((3, 2), 0.5)
    assert pts.shape == (6, 3) and pts.dtype == np.float32
    assert pts.tolist() == [[0, 0, 0], [0.5, 0, 0], [1, 0, 0], [0, 0.5, 0], [0.5, 0.5, 0], [1, 0.5, 0]]


def test_dict_round_trip_and_validation(tilted_rig):
    cal = _calibration_of(tilted_rig)
    back = StereoCalibration.from_dict(cal.to_dict())
    assert back.baseline == pytest.approx(tilted_rig.baseline_m) and back.image_size_px == (320, 240)
    assert all(np.array_equal(getattr(back, k), getattr(cal, k)) for k in ("K1", "D2", "R", "T", "P2", "Q"))
    bad = cal.to_dict()
    bad["P1"] = [[1, 2], [3, 4]]
    with pytest.raises(ValueError, match="P1"):
        StereoCalibration.from_dict(bad)
    del bad["Q"]
    with pytest.raises(ValueError, match="missing Q"):
        StereoCalibration.from_dict(bad)


def test_calibrated_rig_is_the_measured_rig(tilted_rig):
    rig = _calibration_of(tilted_rig).stereo_rig()
    assert np.allclose(rig.T_head_right(), tilted_rig.T_head_right(), atol=1e-12)
    assert np.allclose(rig.T_head_left(), tilted_rig.T_head_left())
    assert rig.rectification()["P2"] is not tilted_rig.rectification()["P2"]
    assert np.allclose(rig.rectification()["P2"], tilted_rig.rectification()["P2"])
    # a head point projected through the measured cameras triangulates back to itself
    p_head = np.array([3.0, 0.4, -0.3])
    rect = rig.rectification()
    blobs = []
    for cam, T, R, P in ((rig.left, rig.T_head_left(), rect["R1"], rect["P1"]),
                         (rig.right, rig.T_head_right(), rect["R2"], rect["P2"])):
        u, v = cam.project(g.apply(g.invert(T), p_head)[None])[0]
        blobs.append(st.rectify_blob(Blob(50, u, v, int(u) - 3, int(v) - 3, int(u) + 3, int(v) + 3, 90.0),
                                     cam, R, P))
    fix = st.stereo_fix(*blobs, rect["P1"], rect["P2"])
    assert np.allclose(st.head_point_from_rectified(fix.p_rect, rig), p_head, atol=1e-6)


def test_calibrate_stereo_recovers_a_synthetic_rig(tilted_rig):
    """Boards at known poses projected through a known rig: the calibration finds it again."""
    rng = np.random.default_rng(4)
    obj = board_points((9, 6), 0.03)
    T_rl = tilted_rig.T_right_left()
    views, left, right = [], [], []
    for _ in range(12):
        rvec = rng.uniform(-0.4, 0.4, 3)
        tvec = np.array([rng.uniform(-0.2, 0.05), rng.uniform(-0.15, 0.0), rng.uniform(0.5, 0.9)])
        R_board = cv2.Rodrigues(rvec)[0]
        p_left = obj @ R_board.T + tvec
        p_right = g.apply(T_rl, p_left)
        uv_l, uv_r = tilted_rig.left.project(p_left), tilted_rig.right.project(p_right)
        if not (np.isfinite(uv_l).all() and np.isfinite(uv_r).all()):
            continue
        views.append(obj), left.append(uv_l.astype(np.float32).reshape(-1, 1, 2))
        right.append(uv_r.astype(np.float32).reshape(-1, 1, 2))
    cal = calibrate_stereo(views, left, right, (320, 240), 0.03)
    assert len(views) >= 8 and cal.rms_px < 1e-3
    assert cal.baseline == pytest.approx(tilted_rig.baseline_m, rel=1e-3)
    assert np.allclose(cal.R, T_rl[:3, :3], atol=1e-4)
    assert np.allclose(cal.D1, tilted_rig.left.D, atol=5e-3)


def test_stereo_locator_uses_the_calibrated_rig(robot, field, table):
    """Frames drawn through a rig whose right camera is turned 0.6 degrees: only the locator
    given that rig's calibration triangulates the ball right."""
    import math

    from kerberos.world.vision.locate import StereoBallLocator

    from .scenes import draw_ball, field_image

    base = robot.stereo_rig()
    true_rig = StereoRig(base.left, base.right, base.baseline_m, right_rpy_rad=(0.0, 0.0, 0.01))
    pan, p_robot = robot.pan_home_rad, np.array([0.2, -3.0, 0.11])
    p_head = g.apply(g.invert(robot.T_robot_head(pan)), p_robot)
    images = []
    for cam, T in ((true_rig.left, true_rig.T_head_left()), (true_rig.right, true_rig.T_head_right())):
        images.append(draw_ball(field_image(cam.height_px, cam.width_px), cam, g.apply(g.invert(T), p_head)))
    errors = {}
    for name, cal in (("nominal", None), ("calibrated", _calibration_of(true_rig))):
        loc = StereoBallLocator(robot, field, table, frame_period_ns=VisionConfig().frame_period_ns, calibration=cal, max_ray_gap_m=1.0,
                                size_ratio=(0.1, 10.0))
        obs = loc.locate(images[0], 0, images[1], 0, pan, pan, seq=1)
        assert obs.seen, name
        errors[name] = math.dist((obs.x_m, obs.y_m, obs.z_m), p_robot)
    assert errors["calibrated"] < 0.03 < 0.3 < errors["nominal"]
