"""The calibration commands on the hall's own images: they measure the true robot, not the drawing."""

import json
import math

import numpy as np
import pytest

from kerberos import cli, config
from kerberos.io import datasets as ds
from kerberos.sim.tolerances import TrueRobot


def _truth(cfg):
    return TrueRobot.draw(cfg.robot, cfg.sim.robot_seed)


def test_calibrate_stereo_sim_measures_the_true_cameras_and_head(tmp_path):
    out = tmp_path / "rig.json"
    assert cli.main(["calibrate", "stereo", str(tmp_path / "pairs"), "--sim", "--pairs", "10", "--out", str(out),
                     "--json", str(tmp_path / "s.json")]) == 0
    cal, cfg = ds.load_stereo_calibration(out), config.load()
    body = _truth(cfg)
    s = json.loads((tmp_path / "s.json").read_text())
    assert s["rms_px"] < 0.3 and len(s["pairs_used"]) >= 8
    assert cal.K1[0, 0] == pytest.approx(body.left.fx_px, rel=0.01)
    assert cal.baseline == pytest.approx(body.robot.stereo_baseline_m, rel=0.01)
    # the measured rotation of the right camera is the build's, not the drawing's (which has none)
    true_R = body.stereo_rig().T_right_left()[:3, :3]
    assert math.degrees(np.arccos((np.trace(cal.R.T @ true_R) - 1) / 2)) < 0.3
    assert math.degrees(np.arccos((np.trace(true_R) - 1) / 2)) > 1.0
    # the head pose takes in the true tilt and the pan's zero offset
    p = cfg.robot.pan_home_rad
    true_head = np.linalg.inv(cfg.robot.T_robot_head(p)) @ body.T_robot_head(p + body.pan_zero_rad) \
        @ body.stereo_rig().T_head_left()
    err = np.linalg.inv(true_head) @ cal.T_head_left
    # within the placement errors and half the gear's play (0.13 deg here), which the views average over
    assert math.degrees(np.arccos(min(1.0, (np.trace(err[:3, :3]) - 1) / 2))) < 0.35
    assert np.linalg.norm(err[:3, 3]) < 0.01
    assert cal.stereo_rig().T_head_left() == pytest.approx(cal.T_head_left)


def test_calibrate_fisheye_sim_both_models_beat_the_drawing(tmp_path):
    out = tmp_path / "fisheye.json"
    assert cli.main(["calibrate", "fisheye", "--sim", "--views", "48", "--model", "polar", "--out", str(out),
                     "--json", str(tmp_path / "f.json")]) == 0
    s = json.loads((tmp_path / "f.json").read_text())
    assert s["opencv"]["bearing_err_deg_p95"] < s["drawing"]["bearing_err_deg_p95"]
    assert s["polar"]["bearing_err_deg_p95"] < s["drawing"]["bearing_err_deg_p95"]
    assert s["opencv"]["range_rel_p50"] < s["drawing"]["range_rel_p50"]
    cal = ds.load_fisheye_calibration(out)
    assert cal.kind == "polar" and cal.polar.range_m == tuple(sorted(cal.polar.range_m))


def test_calibrate_colors_sim_shows_the_seeds_finding(tmp_path):
    out = tmp_path / "table.npz"
    assert cli.main(["calibrate", "colors", "--sim", "--frames", "6", "--out", str(out),
                     "--json", str(tmp_path / "c.json")]) == 0
    acc = json.loads((tmp_path / "c.json").read_text())["accuracy"]
    assert acc["rgb-set"]["x1"]["ball"] > 0.9 and acc["rgb-set"]["x1"]["background"] > 0.98
    # darker: the RGB-set table loses the ball, HSV keeps it (seed 4.2.1)
    assert acc["rgb-set"]["x0.7"]["ball"] < acc["hsv"]["x0.7"]["ball"] - 0.2
    assert ds.load_color_table(out) is not None


def test_calibrate_without_a_source_is_a_one_line_user_error(capsys):
    assert cli.main(["calibrate", "fisheye", "--out", "/tmp/never.json"]) == 2
    assert cli.main(["calibrate", "stereo", "--out", "/tmp/never.json"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("kerberos: calibrate") for line in err)


def test_a_pair_whose_corners_were_found_wrong_is_rejected_and_named(tmp_path):
    """In the seed-2001 hall findChessboardCorners puts corners of pair 08 a few pixels off (a slanted board's
    10 px squares): the pair's reprojection error is 7x the others'; calibrated with it, the focal length is 1 % off."""
    out = tmp_path / "rig.json"
    assert cli.main(["calibrate", "stereo", "--sim", "--seed", "2001", "--pairs", "10", "--out", str(out),
                     "--json", str(tmp_path / "s.json")]) == 0
    s = json.loads((tmp_path / "s.json").read_text())
    assert [r["pair"] for r in s["pairs_rejected"] if r["reason"].startswith("corners found wrong")] == ["08"]
    assert "08" not in s["pairs_used"] and s["rms_px"] < 0.15
    body = _truth(config.load())
    assert ds.load_stereo_calibration(out).K1[0, 0] == pytest.approx(body.left.fx_px, rel=0.003)
