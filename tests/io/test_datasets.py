"""File formats of the calibration data: pairs, YOLO and rectangle labels, saved tables."""

import json

import numpy as np
import pytest

from kerberos.io import datasets as ds
from kerberos.world.field import Color
from kerberos.world.vision.candidates import FEATURE_NAMES, BallClassifier, SizeModel
from kerberos.world.vision.colors import ColorTable
from kerberos.world.vision.forest import fit_forest


def test_stereo_pairs_by_number_and_unpaired(tmp_path):
    for name in ("left01.jpg", "right01.jpg", "left2.png", "right2.png", "left03.jpg", "notes.txt", "right10.jpg",
                 "left10.jpg"):
        (tmp_path / name).write_bytes(b"")
    pairs, unpaired = ds.stereo_pairs(tmp_path)
    assert [(n, lp.name, rp.name) for n, lp, rp in pairs] == [
        ("01", "left01.jpg", "right01.jpg"), ("2", "left2.png", "right2.png"), ("10", "left10.jpg", "right10.jpg")]
    assert unpaired == ["left03.jpg"]
    with pytest.raises(ds.DataError, match="no such folder"):
        ds.stereo_pairs(tmp_path / "missing")


def test_yolo_boxes_in_pixels_and_bad_lines_name_file_and_line(tmp_path):
    txt = tmp_path / "a.txt"
    txt.write_text("0 0.5 0.25 0.1 0.2\n\n2 0.1 0.1 0.2 0.2\n")
    boxes = ds.read_yolo(txt, 200, 100)
    assert boxes[0] == ds.LabelBox(0, 90.0, 15.0, 110.0, 35.0) and boxes[1].label == 2
    txt.write_text("0 0.5 0.25 0.1\n")
    with pytest.raises(ds.DataError, match=r"a.txt:1: expected 'class cx cy w h'"):
        ds.read_yolo(txt, 200, 100)


def test_yolo_images_are_found_recursively_only_with_labels(tmp_path):
    (tmp_path / "x" / "y").mkdir(parents=True)
    for p in ("x/a.jpg", "x/a.txt", "x/y/b.jpg", "x/y/b.txt", "x/c.jpg"):
        (tmp_path / p).write_bytes(b"")
    assert [p.name for p in ds.yolo_images(tmp_path)] == ["a.jpg", "b.jpg"]


def test_rectangles_json(tmp_path):
    f = tmp_path / "boxes.json"
    f.write_text(json.dumps({"img.png": [{"color": "green", "box": [0, 0, 4, 4]}, {"color": "Orange", "box": [1, 2, 3, 4]}]}))
    (li,) = ds.read_rectangles(f)
    assert li.path == tmp_path / "img.png" and [b.label for b in li.boxes] == [Color.GREEN, Color.ORANGE]
    f.write_text(json.dumps({"img.png": [{"color": "purple", "box": [0, 0, 4, 4]}]}))
    with pytest.raises(ds.DataError, match="img.png box 0"):
        ds.read_rectangles(f)
    f.write_text("{")
    with pytest.raises(ds.DataError, match="boxes.json"):
        ds.read_rectangles(f)


def test_colour_table_round_trip_and_bad_file(tmp_path):
    lut = np.zeros(32768, np.uint8)
    lut[100:200] = Color.ORANGE
    ds.save_color_table(tmp_path / "t.table", ColorTable(lut), "rgb-set")
    assert np.array_equal(ds.load_color_table(tmp_path / "t.table").lut, lut)
    (tmp_path / "bad.npz").write_text("not a zip")
    with pytest.raises(ds.DataError, match="colour table .*bad.npz"):
        ds.load_color_table(tmp_path / "bad.npz")
    with pytest.raises(ds.DataError, match="missing.npz"):
        ds.load_color_table(tmp_path / "missing.npz")


def test_ball_classifier_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    X = rng.normal(size=(200, len(FEATURE_NAMES)))
    y = X[:, 3] > 0.2
    clf = BallClassifier(fit_forest(X, y, n_trees=5, seed=1), SizeModel(0.3, -100.0, 2.0), 0.4)
    ds.save_ball_classifier(tmp_path / "c.npz", clf)
    back = ds.load_ball_classifier(tmp_path / "c.npz")
    assert back.threshold == 0.4 and back.size == clf.size
    assert np.array_equal(back.forest.predict_proba(X), clf.forest.predict_proba(X))
    ds.save_color_table(tmp_path / "t.npz", ColorTable(np.zeros(32768, np.uint8)), "hsv")
    with pytest.raises(ds.DataError, match="ball classifier"):
        ds.load_ball_classifier(tmp_path / "t.npz")


def test_stereo_calibration_file_errors(tmp_path):
    f = tmp_path / "rig.json"
    f.write_text(json.dumps({"rms_px": 0.2}))
    with pytest.raises(ds.DataError, match="stereo calibration .*rig.json: .*missing"):
        ds.load_stereo_calibration(f)
