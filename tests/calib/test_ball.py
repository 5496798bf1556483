"""Ball classifier and the real-footage bench on the committed msl-real subset: calibrated
on 12 images of robot r2, measured on 6 images of robot r4 (none used for calibration)."""

import json
from pathlib import Path

import cv2
import pytest

from kerberos.bench import real
from kerberos.calib import samples as sm
from kerberos.cli import main
from kerberos.io import datasets as ds

DATA = Path(__file__).resolve().parents[1] / "data" / "msl-real"


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    out = tmp_path_factory.mktemp("ball")
    # all 12 r2 images calibrate; the r4 images only measure the table's accuracy
    assert main(["calibrate", "colors", "--yolo", str(DATA / "r2"), "--test", str(DATA / "r4"),
                 "--out", str(out / "table.npz")]) == 0
    assert main(["calibrate", "ball", "--yolo", str(DATA / "r2"), "--table", str(out / "table.npz"),
                 "--out", str(out / "ball.npz"), "--json", str(out / "ball.json")]) == 0
    return out


def test_training_figures(calibrated):
    fig = json.loads((calibrated / "ball.json").read_text())
    assert fig["images"] == 12 and fig["images_with_ball"] == 11
    assert fig["ball_among_candidates"] > 0.8 and 0.1 <= fig["threshold"] <= 0.9
    assert fig["size_model"]["a"] > 0  # balls lower in the image are bigger
    assert set(fig["cross_validation"]["at_threshold"]) == {"detection_rate", "false_per_image"}


def test_classifier_finds_the_ball_on_the_other_robot_where_the_seeds_method_does_not(calibrated):
    table = ds.load_color_table(calibrated / "table.npz")
    clf = ds.load_ball_classifier(calibrated / "ball.npz")
    r = real.run(DATA / "r4", table, clf)["result"]
    assert r["images"] == r["images_with_ball"] == 6
    # the seed's largest round blob is a yellow poster, a lamp, a shirt: not one ball of six
    assert r["seed"]["detection_rate"] <= 1 / 6
    # 12 calibration images make a weak forest: 4 of 6 found, the 2 others answered wrongly
    assert r["classifier"]["detection_rate"] >= 4 / 6 and r["classifier"]["false_per_image"] <= 2 / 6
    assert r["method"] == "classifier" and r["detection_rate"] == r["classifier"]["detection_rate"]
    assert r["seed"]["p50_over_floor"] > 0 and r["classifier"]["p50_over_floor"] > r["seed"]["p50_over_floor"]


def test_detection_rule_is_the_centre_inside_a_ball_box():
    boxes = (ds.LabelBox(0, 10.0, 10.0, 20.0, 20.0), ds.LabelBox(1, 30.0, 0.0, 60.0, 40.0))
    assert sm.hits_ball(9.5, 9.5, boxes) and sm.hits_ball(19.4, 15.0, boxes)
    assert not sm.hits_ball(20.0, 15.0, boxes) and not sm.hits_ball(40.0, 20.0, boxes)  # obstacle box


def test_cli_bench_vision_real_writes_json_and_png(calibrated, tmp_path, capsys):
    js, png = tmp_path / "bench.json", tmp_path / "det.png"
    assert main(["bench", "vision", "--frames", "3", "--real", str(DATA / "r4"), "--table",
                 str(calibrated / "table.npz"), "--classifier", str(calibrated / "ball.npz"), "--json", str(js),
                 "--png", str(png)]) == 0
    r = json.loads(js.read_text())
    assert {"detection_rate", "false_per_image", "seed", "classifier", "speed_640x480"} <= set(r)
    assert set(r["seed"]) >= {"detection_rate", "false_per_image", "p50_over_floor"}
    speed = r["speed_640x480"]
    assert speed["ball 640x480 (seed)"]["target_us"] == 2000 and speed["stereo pair 640x480"]["target_us"] == 4000
    assert all(v["p50_over_floor"] > 0 for k, v in speed.items() if k != "floor_p50_us")
    assert cv2.imread(str(png)) is not None
    out = capsys.readouterr().out
    assert "seed, as reported" in out and "640x480, one core" in out


@pytest.mark.parametrize("args, words", [
    (["calibrate", "ball", "--yolo", "/no/such/dir", "--table", "t.npz", "--out", "c.npz"], "/no/such/dir: no such folder"),
    (["bench", "vision", "--real", "/no/such/dir", "--table", "none.npz"], "colour table none.npz: no such file"),
    (["bench", "vision", "--real", str(DATA / "r4")], "--real needs --table"),
    (["bench", "vision", "--table", "t.npz"], "go with --real"),
])
def test_user_errors_are_one_line_and_exit_2(tmp_path, capsys, monkeypatch, args, words):
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]
