"""What the stack is told of the hall's robot: the shipped files of the default build, made by the
project's own commands; a calibration at the start for another build; nothing for a robot built
to its drawing; never a file made for another robot."""

import json
import math

import numpy as np
import pytest

from kerberos import cli, config
from kerberos.errors import UserError
from kerberos.io import datasets as ds
from kerberos.sim import team_calibration as tc


def _angle_deg(R):
    return math.degrees(math.acos(min(1.0, (np.trace(R) - 1) / 2)))


def test_the_default_build_plays_on_its_shipped_calibration_and_its_hall_on_calibrated_colours(tmp_path):
    said = []
    cfg = tc.for_match(config.load(), tmp_path, said.append)
    assert cfg.vision.stereo_calibration == str(tc.SHIPPED["stereo_calibration"])
    assert cfg.vision.fisheye_calibration == str(tc.SHIPPED["fisheye_calibration"])
    assert ds.load_color_table(cfg.vision.color_table) is not None and len(said) == 1  # the hall's light
    for key in tc.SHIPPED:
        made = ds.calibration_source(tc.SHIPPED[key])["sim"]
        assert made == {"robot_seed": tc.DEFAULT_BUILD, "tolerances": True, "seed": tc.WORKSHOP_SEED}


def test_a_robot_built_to_its_drawing_in_the_reference_light_needs_nothing(tmp_path):
    cfg = config.load(None, {"sim.tolerances": False, "sim.light": False, "sim.robot_seed": 5})
    assert tc.for_match(cfg, tmp_path) == cfg
    assert list(tmp_path.iterdir()) == []


def test_none_leaves_the_users_vision_files_as_they_are(tmp_path):
    cfg = config.load(None, {"sim.calibration": "none"})
    assert tc.for_match(cfg, tmp_path) == cfg and cfg.vision.stereo_calibration == ""


@pytest.mark.parametrize("over", [{"sim.robot_seed": 42}, {"sim.tolerances": False}], ids=["another build", "exact"])
def test_the_shipped_files_are_refused_for_another_robot_in_one_line(tmp_path, over):
    cfg = config.load(None, {**over, "vision.stereo_calibration": str(tc.SHIPPED["stereo_calibration"])})
    with pytest.raises(UserError) as e:
        tc.for_match(cfg, tmp_path)
    msg = str(e.value)
    assert "\n" not in msg and "build 2001" in msg and "kerberos calibrate stereo --sim" in msg


def test_another_build_is_calibrated_at_the_start(tmp_path, monkeypatch):
    monkeypatch.setattr(tc, "STEREO_PAIRS", 8)  # what the match start does, with fewer views
    monkeypatch.setattr(tc, "FISHEYE_VIEWS", 40)
    monkeypatch.setattr(tc, "COLOR_FRAMES", 4)
    said = []
    cfg = tc.for_match(config.load(None, {"sim.robot_seed": 42}), tmp_path, said.append)
    assert len(said) == 2 and "build 42" in said[1]
    for key in tc.SHIPPED:
        path = getattr(cfg.vision, key)
        assert path.startswith(str(tmp_path)) and ds.calibration_source(path)["sim"]["robot_seed"] == 42
    tc.check_files(cfg)  # made for this robot: accepted


def test_the_shipped_files_are_what_the_commands_give_today(tmp_path):
    """Regenerate build 2001's calibration as tools/calibrate-default-build.sh does, with fewer views."""
    hall = tmp_path / "workshop.toml"
    hall.write_text(f"[sim]\nrobot_seed = {tc.DEFAULT_BUILD}\ntolerances = true\nseed = {tc.WORKSHOP_SEED}\n")
    stereo, fisheye = tmp_path / "stereo.json", tmp_path / "fisheye.json"
    assert cli.main(["calibrate", "stereo", "--sim", "--config", str(hall), "--pairs", "12", "--out", str(stereo)]) == 0
    assert cli.main(["calibrate", "fisheye", "--sim", "--config", str(hall), "--views", "60", "--model", "opencv",
                     "--out", str(fisheye)]) == 0
    new, old = ds.load_stereo_calibration(stereo), ds.load_stereo_calibration(tc.SHIPPED["stereo_calibration"])
    # half the views of the shipped files' (measured: focal 0.2 %, centres 0.3 px, baseline 0.06 %, mount
    # 0.05 deg, head 0.08 deg / 2 mm, fisheye focal 0.2 %, centre 0.2 px, pose 0.16 deg / 4 mm): about 3x that
    for K in ("K1", "K2"):
        a, b = getattr(new, K), getattr(old, K)
        assert np.allclose(np.diag(a)[:2], np.diag(b)[:2], rtol=0.005) and np.allclose(a[:2, 2], b[:2, 2], atol=1.0), K
    assert new.baseline == pytest.approx(old.baseline, rel=0.003)
    assert _angle_deg(new.R.T @ old.R) < 0.15  # the right camera's mount
    head = np.linalg.inv(old.T_head_left) @ new.T_head_left
    assert _angle_deg(head[:3, :3]) < 0.25 and np.linalg.norm(head[:3, 3]) < 0.006
    f_new = json.loads(fisheye.read_text())["opencv"]
    f_old = json.loads(tc.SHIPPED["fisheye_calibration"].read_text())["opencv"]
    assert f_new["fx_px"] == pytest.approx(f_old["fx_px"], rel=0.0075)
    assert f_new["cx_px"] == pytest.approx(f_old["cx_px"], abs=1.0) and f_new["cy_px"] == pytest.approx(f_old["cy_px"], abs=1.0)
    T_new, T_old = np.array(f_new["T_robot_fisheye"]), np.array(f_old["T_robot_fisheye"])
    assert _angle_deg(T_new[:3, :3].T @ T_old[:3, :3]) < 0.4 and np.linalg.norm(T_new[:3, 3] - T_old[:3, 3]) < 0.012
