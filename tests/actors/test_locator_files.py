"""The stereo locator actor loads the calibration, colour table and classifier config names."""

import asyncio
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from kerberos import config
from kerberos.actors.locators import FisheyeLocator, StereoLocator
from kerberos.calib.stereo import calibrate
from kerberos.io import datasets as ds
from kerberos.io.datasets import DataError
from kerberos.world.field import NOMINAL_BGR, Color
from kerberos.world.vision.colors import ColorTable

BOARDS = Path(__file__).resolve().parents[1] / "data" / "stereo-chessboard"


def _start(actor):
    asyncio.run(actor.start(SimpleNamespace(bus=SimpleNamespace(robot="test-locator-files"))))
    return actor


def test_default_is_the_nominal_rig_and_hsv_table():
    actor = _start(StereoLocator(config.load()))
    assert actor.core.rig.baseline_m == config.load().robot.stereo_baseline_m
    assert actor.core.rig.measured_T_right_left is None


def test_configured_files_are_loaded(tmp_path):
    cal, _ = calibrate(BOARDS, (9, 6), 0.025)
    ds.save_stereo_calibration(tmp_path / "rig.json", cal)
    lut = np.full(32768, Color.GREEN, np.uint8)
    ds.save_color_table(tmp_path / "t.npz", ColorTable(lut), "rgb-set")
    cfg = config.load(overrides={"vision.stereo_calibration": str(tmp_path / "rig.json"),
                                 "vision.color_table": str(tmp_path / "t.npz")})
    actor = _start(StereoLocator(cfg))
    assert actor.core.rig.baseline_m == pytest.approx(cal.baseline) and actor.core.rig.left.width_px == 640
    assert np.array_equal(actor.core.rig.rectification()["P2"], cal.P2)
    # an orange square is the ball for the default table, not for the loaded all-green one
    img = np.zeros((30, 30, 3), np.uint8)
    img[10:20, 10:20] = NOMINAL_BGR[Color.ORANGE]
    assert _start(StereoLocator(config.load())).core.ball_blob(img) is not None
    assert actor.core.ball_blob(img) is None
    _start(FisheyeLocator(cfg))


def test_a_missing_file_names_itself():
    cfg = config.load(overrides={"vision.ball_classifier": "/no/such/ball.npz"})
    with pytest.raises(DataError, match="/no/such/ball.npz"):
        _start(StereoLocator(cfg))
