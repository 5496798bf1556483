"""Ball candidates, their features and the learnt choice, on tiny hand-built images."""

import math

import cv2
import numpy as np
import pytest

from kerberos.world.field import Color
from kerberos.world.vision.candidates import (FEATURE_NAMES, BallClassifier, BallFinder, SizeModel,
                                              candidate_features, fit_size_model)
from kerberos.world.vision.colors import ColorTable, HsvThresholds
from kerberos.world.vision.forest import fit_forest

GREEN, YELLOW = (40, 150, 30), (40, 200, 220)
F = {n: i for i, n in enumerate(FEATURE_NAMES)}


@pytest.fixture(scope="module")
def yellow_table():
    """Yellow is the ball colour here, as on the real footage."""
    return ColorTable.from_hsv(HsvThresholds(hues=((Color.ORANGE, 40.0, 75.0), (Color.GREEN, 75.0, 165.0))))


def _scene(disc_at, square_at, disc_r=6, square=18, shape=(120, 160)):
    img = np.empty((*shape, 3), np.uint8)
    img[:] = GREEN
    if disc_at:
        cv2.circle(img, disc_at, disc_r, YELLOW, -1)
    if square_at:
        x, y = square_at
        img[y:y + square, x:x + square] = YELLOW
    return img


def test_size_model_is_a_line_through_the_labelled_balls():
    s = fit_size_model(np.array([400.0, 500.0, 600.0]), np.array([10.0, 40.0, 70.0]))
    assert s.a == pytest.approx(0.3) and s.b == pytest.approx(-110.0)
    assert s.expected_px(np.array([300.0, 550.0])).tolist() == pytest.approx([2.0, 55.0])  # min_px below
    assert fit_size_model(np.array([5.0]), np.array([12.0])) == SizeModel(0.0, 12.0, 2.0)


def test_features_of_a_disc_and_a_square(yellow_table):
    img = _scene((40, 60), (100, 50))
    finder = BallFinder(yellow_table)
    mask, blobs = finder.candidates(img)
    assert len(blobs) == 2 and blobs[0].area_px > blobs[1].area_px  # the square first: larger
    X = candidate_features(img, mask, blobs, SizeModel(0.0, 13.0))
    assert X.shape == (2, len(FEATURE_NAMES)) and X.dtype == np.float32
    square, disc = X
    assert square[F["fill"]] == pytest.approx(1.0) and 0.6 < disc[F["fill"]] < math.pi / 4  # small digital disc
    assert disc[F["roundness"]] > square[F["roundness"]]
    assert disc[F["log_size_ratio"]] == pytest.approx(0.0, abs=0.05)  # 13 px wide, as expected
    assert (square[F["area_rank"]], disc[F["area_rank"]]) == (0.0, 1.0)
    # the ring around both is carpet: green hue (~120 degrees), no ball colour in it
    hue = math.degrees(math.atan2(disc[F["ring_sin_hue"]], disc[F["ring_cos_hue"]]))
    assert 100 < hue < 140 and disc[F["ring_density"]] == 0.0
    assert 45 < math.degrees(math.atan2(disc[F["sin_hue"]], disc[F["cos_hue"]])) < 60
    assert disc[F["hue_hist_0"]] == pytest.approx(1.0)  # all its hues in the first quarter of the circle


def test_the_classifier_picks_the_round_ball_where_the_seed_takes_the_larger_square(yellow_table):
    rng = np.random.default_rng(0)
    finder = BallFinder(yellow_table, min_roundness=0.0)
    size = SizeModel(0.0, 13.0)
    X, y = [], []
    for _ in range(30):  # training scenes: a disc (the ball) and a square (not) at random places
        img = _scene((int(rng.integers(10, 60)), int(rng.integers(10, 100))), (int(rng.integers(80, 130)),
                                                                               int(rng.integers(5, 95))))
        mask, blobs = finder.candidates(img)
        X.append(candidate_features(img, mask, blobs, size))
        y += [b.width_px < 16 for b in blobs]
    clf = BallClassifier(fit_forest(np.concatenate(X), np.array(y), n_trees=20, seed=1), size, 0.5)
    finder = BallFinder(yellow_table, min_roundness=0.0, classifier=clf)
    img = _scene((120, 40), (20, 70))
    seed = finder.seed_ball(img)
    ball, score = finder.classified_ball(img)
    assert seed.width_px == 18  # the seed's largest blob
    assert ball is not None and (round(ball.cx_px), round(ball.cy_px)) == (120, 40) and score >= 0.5
    assert finder.ball(img) == ball
    assert finder.classified_ball(_scene(None, (20, 70))) [0] is None  # only a square: no ball
    assert finder.classified_ball(_scene(None, None)) == (None, 0.0)


def test_classifier_refuses_a_forest_of_other_features():
    f = fit_forest(np.array([[0.0], [1.0]]), np.array([0, 1]), n_trees=1)
    with pytest.raises(ValueError, match="features"):
        BallClassifier(f, SizeModel(), 0.5)
    with pytest.raises(ValueError, match="no classifier"):
        BallFinder(ColorTable.from_hsv()).classified_ball(np.zeros((4, 4, 3), np.uint8))
