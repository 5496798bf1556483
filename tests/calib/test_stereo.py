"""`kerberos calibrate stereo` against plain OpenCV on the committed chessboard pairs."""

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from kerberos.calib import stereo as calib
from kerberos.cli import main
from kerberos.io import datasets as ds

DATA = Path(__file__).resolve().parents[1] / "data" / "stereo-chessboard"
BOARD = (9, 6)


@pytest.fixture(scope="module")
def plain_opencv():
    """The textbook OpenCV calibration of the same pairs, written out in full here."""
    obj = np.zeros((54, 3), np.float32)
    obj[:, :2] = np.mgrid[0:9, 0:6].T.reshape(-1, 2)
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)
    left, right, objs = [], [], []
    for lp in sorted(DATA.glob("left*.jpg")):
        views = []
        for p in (lp, lp.with_name(lp.name.replace("left", "right"))):
            gray = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
            found, c = cv2.findChessboardCorners(gray, BOARD)
            assert found, p
            views.append(cv2.cornerSubPix(gray, c, (11, 11), (-1, -1), crit))
        left.append(views[0]), right.append(views[1]), objs.append(obj)
    size = gray.shape[::-1]
    _, K1, D1, _, _ = cv2.calibrateCamera(objs, left, size, None, None)
    _, K2, D2, _, _ = cv2.calibrateCamera(objs, right, size, None, None)
    rms, *_, T, _, _ = cv2.stereoCalibrate(objs, left, right, K1, D1, K2, D2, size, flags=cv2.CALIB_FIX_INTRINSIC)
    return {"rms": rms, "baseline": float(np.linalg.norm(T)), "K1": K1, "n": len(left)}


@pytest.fixture(scope="module")
def ours():
    return calib.calibrate(DATA, BOARD, 1.0)


def test_rms_and_baseline_match_plain_opencv_within_one_percent(ours, plain_opencv):
    cal, summary = ours
    assert summary["pairs_used"] == ["01", "03", "05", "12", "14"] and summary["pairs_rejected"] == []
    assert cal.rms_px == pytest.approx(plain_opencv["rms"], rel=0.01)
    assert cal.baseline == pytest.approx(plain_opencv["baseline"], rel=0.01)
    assert np.allclose(cal.K1, plain_opencv["K1"], rtol=0.01)
    # sanity of the real rig: sub-pixel fit, about 3.9 squares apart, side by side along x
    assert 0.05 < cal.rms_px < 0.5 and 3.5 < cal.baseline < 4.2 and abs(cal.T[0]) > 0.95 * cal.baseline


def test_square_size_scales_lengths_only(ours):
    cal2, _ = calib.calibrate(DATA, BOARD, 0.025)
    assert cal2.baseline == pytest.approx(0.025 * ours[0].baseline, rel=1e-3)
    assert cal2.rms_px == pytest.approx(ours[0].rms_px, rel=1e-3)


def test_calibration_file_round_trips_into_the_locators_rig(ours, tmp_path):
    cal, _ = ours
    path = tmp_path / "rig.json"
    ds.save_stereo_calibration(path, cal)
    back = ds.load_stereo_calibration(path)
    assert back.baseline == pytest.approx(cal.baseline) and np.array_equal(back.P2, cal.P2)
    rig = back.stereo_rig()
    assert rig.left.width_px == 640 and rig.left.height_px == 512
    assert rig.baseline_m == pytest.approx(cal.baseline)
    assert np.allclose(rig.T_right_left()[:3, :3], cal.R) and np.allclose(rig.T_right_left()[:3, 3], cal.T)
    # the stored rectification is what the rig's own stereoRectify gives for those cameras
    recomputed = type(rig)(rig.left, rig.right, rig.baseline_m, measured_T_right_left=rig.T_right_left())
    for k in ("R1", "R2", "P1", "P2"):
        assert np.allclose(recomputed.rectification()[k], rig.rectification()[k], atol=1e-6), k


def test_pairs_without_the_board_are_rejected_and_named(tmp_path):
    for p in DATA.glob("*.jpg"):
        shutil.copy(p, tmp_path / p.name)
    cv2.imwrite(str(tmp_path / "right03.jpg"), np.full((512, 640), 128, np.uint8))
    (tmp_path / "left99.jpg").write_bytes((DATA / "left01.jpg").read_bytes())
    _, summary = calib.calibrate(tmp_path, BOARD, 1.0)
    assert summary["pairs_used"] == ["01", "05", "12", "14"]
    assert {r["pair"]: r["reason"] for r in summary["pairs_rejected"]} == {
        "03": "no 9x6 board in right", "left99.jpg": "no partner image"}


def test_cli_writes_file_and_summary(tmp_path, capsys):
    out, js = tmp_path / "rig.json", tmp_path / "summary.json"
    assert main(["calibrate", "stereo", str(DATA), "--board", "9x6", "--square", "1",
                 "--out", str(out), "--json", str(js)]) == 0
    summary = json.loads(js.read_text())
    assert {"rms_px", "baseline", "pairs_used", "pairs_rejected", "rms_left_px", "rms_right_px"} <= set(summary)
    assert ds.load_stereo_calibration(out).rms_px == pytest.approx(summary["rms_px"])
    assert "rms" in capsys.readouterr().out


@pytest.mark.parametrize("args, words", [
    (["/no/such/dir", "--square", "1"], "/no/such/dir: no such folder"),
    ([str(DATA), "--board", "9by6", "--square", "1"], "--board '9by6'"),
    ([str(DATA), "--square", "0"], "--square 0.0"),
    ([str(DATA), "--board", "7x4", "--square", "1"], "no pair shows a 7x4 chessboard"),
])
def test_user_errors_are_one_line_and_exit_2(tmp_path, capsys, args, words):
    assert main(["calibrate", "stereo", *args, "--out", str(tmp_path / "x.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert words in err[-1] and "Traceback" not in "".join(err)
    assert not (tmp_path / "x.json").exists()
