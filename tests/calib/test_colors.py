"""`kerberos calibrate colors` on the committed msl-real subset and on hand-built label files."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from kerberos.cli import main
from kerberos.io import datasets as ds
from kerberos.world.field import Color

DATA = Path(__file__).resolve().parents[1] / "data" / "msl-real"


@pytest.fixture(scope="module")
def yolo_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("colors")
    code = main(["calibrate", "colors", "--yolo", str(DATA / "r2"), "--test", str(DATA / "r4"),
                 "--out", str(out / "table.npz"), "--json", str(out / "colors.json"), "--png", str(out / "c.png")])
    assert code == 0
    return out, json.loads((out / "colors.json").read_text())


def test_table_and_figures_are_written(yolo_run):
    out, result = yolo_run
    assert result["calibration_images"] == 12 and result["held_back_images"] == 6
    table = ds.load_color_table(out / "table.npz")
    assert (table.lut == Color.ORANGE).sum() > 50  # some RGB cells are the ball's
    assert cv2.imread(str(out / "c.png")).shape[2] == 3
    acc = result["accuracy"]
    assert set(acc) == {"rgb-set", "hsv"} and set(acc["hsv"]) == {"x0.7", "x1", "x1.3"}
    assert set(acc["rgb-set"]["x1"]) == {"ball", "background"}


def test_the_seeds_finding_rgb_sets_are_sensitive_to_light_hsv_is_robust(yolo_run):
    acc = yolo_run[1]["accuracy"]
    rgb, hsv = acc["rgb-set"], acc["hsv"]
    assert rgb["x1"]["background"] > 0.98 and hsv["x1"]["background"] > 0.9
    # 30 % darker: the RGB-set table loses most of the ball, the HSV one keeps most of what it had
    assert rgb["x0.7"]["ball"] < 0.6 * rgb["x1"]["ball"]
    assert hsv["x0.7"]["ball"] > 0.8 * hsv["x1"]["ball"]
    assert rgb["x1"]["ball"] - rgb["x0.7"]["ball"] > 2 * (hsv["x1"]["ball"] - hsv["x0.7"]["ball"])


def _tiny_images(folder: Path) -> None:
    img = np.empty((40, 60, 3), np.uint8)
    img[:] = (40, 150, 30)
    img[10:20, 10:20] = (20, 120, 240)
    for i in range(4):
        cv2.imwrite(str(folder / f"im{i}.png"), img)


def test_rectangles_and_masks_give_the_same_table(tmp_path):
    _tiny_images(tmp_path)
    boxes = {f"im{i}.png": [{"color": "orange", "box": [10, 10, 20, 20]}, {"color": "green", "box": [30, 0, 60, 40]}]
             for i in range(4)}
    (tmp_path / "boxes.json").write_text(json.dumps(boxes))
    masks = tmp_path / "masks"
    masks.mkdir()
    m = np.zeros((40, 60), np.uint8)
    m[10:20, 10:20], m[:, 30:] = Color.ORANGE, Color.GREEN
    for i in range(4):
        cv2.imwrite(str(masks / f"im{i}.png"), m)
    assert main(["calibrate", "colors", "--boxes", str(tmp_path / "boxes.json"), "--out", str(tmp_path / "a.npz"),
                 "--json", str(tmp_path / "a.json")]) == 0
    assert main(["calibrate", "colors", "--masks", str(tmp_path), str(masks), "--out", str(tmp_path / "b.npz")]) == 0
    a, b = ds.load_color_table(tmp_path / "a.npz"), ds.load_color_table(tmp_path / "b.npz")
    assert np.array_equal(a.lut, b.lut)
    probe = np.array([[[20, 120, 240], [40, 150, 30]]], np.uint8)
    assert a.classify(probe).tolist() == [[Color.ORANGE, Color.GREEN]]
    result = json.loads((tmp_path / "a.json").read_text())
    assert (result["calibration_images"], result["held_back_images"]) == (3, 1)  # every fourth held back
    assert result["accuracy"]["rgb-set"]["x1"] == {"ball": 1.0, "green": 1.0}


@pytest.mark.parametrize("args, words", [
    (["--yolo", "/no/such/dir"], "/no/such/dir: no such folder"),
    (["--boxes", "/no/such.json"], "/no/such.json"),
    (["--yolo", str(DATA / "r2"), "--background-weight", "0"], "--background-weight 0.0"),
])
def test_user_errors_are_one_line_and_exit_2(tmp_path, capsys, args, words):
    assert main(["calibrate", "colors", *args, "--out", str(tmp_path / "t.npz")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert words in err[-1] and "Traceback" not in "".join(err)
