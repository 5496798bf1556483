import numpy as np
import pytest

from kerberos.world.field import NOMINAL_BGR, Color
from kerberos.world.vision.colors import LUT_SIZE, ColorTable, fit_hsv, hue_arc, rgb555_index

CLASSES = list(NOMINAL_BGR)


def _noisy(bgr, offset: int, n: int, rng) -> np.ndarray:
    base = np.clip(np.asarray(bgr, dtype=np.float64) + offset, 0, 255)
    return np.clip(base + rng.normal(0.0, 6.0, (n, 3)), 0, 255).astype(np.uint8)


def test_index_is_15_bit_rgb555():
    px = np.array([[[0, 0, 0], [255, 255, 255], [8, 0, 0], [0, 8, 0], [0, 0, 8], [7, 15, 255]]], np.uint8)
    assert rgb555_index(px).tolist() == [[0, LUT_SIZE - 1, 1 << 10, 1 << 5, 1, (1 << 5) | 31]]


def test_nominal_colours_map_to_their_class(table):
    img = np.array([[NOMINAL_BGR[c] for c in CLASSES]], np.uint8)
    assert table.classify(img).tolist() == [[int(c) for c in CLASSES]]


@pytest.mark.parametrize("offset", [-20, 0, 20])
def test_noisy_and_brighter_or_darker_colours_keep_their_class(table, offset):
    rng = np.random.default_rng(offset + 100)
    for c in CLASSES:
        got = table.classify(_noisy(NOMINAL_BGR[c], offset, 4000, rng)[None]).ravel()
        assert np.mean(got == c) > 0.995, c.name


def test_ball_colour_is_not_confused_with_magenta_yellow_white(table):
    rng = np.random.default_rng(7)
    ball = np.concatenate([_noisy(NOMINAL_BGR[Color.ORANGE], o, 4000, rng) for o in (-20, 0, 20)])
    assert not np.isin(table.classify(ball[None]), [Color.MAGENTA, Color.YELLOW, Color.WHITE]).any()
    for c in (Color.MAGENTA, Color.YELLOW, Color.WHITE):
        other = np.concatenate([_noisy(NOMINAL_BGR[c], o, 4000, rng) for o in (-20, 0, 20)])
        assert not (table.classify(other[None]) == Color.ORANGE).any(), c.name


def test_mask_selects_one_colour(table):
    img = np.zeros((2, 3, 3), np.uint8)
    img[0, 1] = NOMINAL_BGR[Color.ORANGE]
    img[1, 2] = NOMINAL_BGR[Color.ORANGE]
    img[1, 0] = NOMINAL_BGR[Color.YELLOW]
    m = table.mask(img, Color.ORANGE)
    assert m.dtype == np.uint8 and m.tolist() == [[0, 1, 0], [0, 0, 1]]


def test_from_samples_calibrates_rgb_sets():
    rng = np.random.default_rng(3)
    samples = {c: _noisy(NOMINAL_BGR[c], 0, 500, rng) for c in CLASSES}
    table = ColorTable.from_samples(samples, radius=2)
    for c in CLASSES:
        assert np.mean(table.classify(_noisy(NOMINAL_BGR[c], 0, 2000, rng)[None]) == c) > 0.98, c.name
    # a colour far from every labelled set stays unknown: the RGB-set filter does not generalise
    far = np.array([[[128, 128, 128], [0, 255, 0]]], np.uint8)
    assert (table.classify(far) == Color.UNKNOWN).all()


def test_from_samples_votes_are_normalised_per_class():
    # 1000 green samples in G bin 17 and 10 orange ones in G bin 19: the tent of radius 2
    # reaches the orange cell from the green one, and raw counts would swamp it
    green = np.tile(np.array([[40, 17 * 8, 32]], np.uint8), (1000, 1))
    orange = np.tile(np.array([[40, 19 * 8, 32]], np.uint8), (10, 1))
    table = ColorTable.from_samples({Color.GREEN: green, Color.ORANGE: orange}, radius=2)
    probe = np.array([[[40, g * 8, 32] for g in (17, 19, 15, 21, 23)]], np.uint8)
    assert table.classify(probe).tolist() == [[Color.GREEN, Color.ORANGE, Color.GREEN, Color.ORANGE,
                                               Color.UNKNOWN]]


def test_table_is_validated_and_copied():
    with pytest.raises(ValueError):
        ColorTable(np.zeros(100, np.uint8))
    with pytest.raises(ValueError):
        ColorTable(np.full(LUT_SIZE, len(Color), np.int64))
    mine = np.full(LUT_SIZE, Color.GREEN, np.int64)
    table = ColorTable(mine)
    mine[:] = Color.BLUE
    assert (table.lut == Color.GREEN).all() and not table.lut.flags.writeable
    assert table.mask(np.zeros((1, 1, 3), np.uint8), Color.GREEN).tolist() == [[1]]


def test_index_by_opencv_packing_equals_the_numpy_shifts():
    rng = np.random.default_rng(11)
    img = rng.integers(0, 256, (37, 53, 3), dtype=np.uint8)
    s = img >> 3
    expected = (s[..., 0].astype(np.uint16) << 10) | (s[..., 1].astype(np.uint16) << 5) | s[..., 2]
    assert np.array_equal(rgb555_index(img), expected)
    assert np.array_equal(rgb555_index(img[3:20:2, 5:40:3]), expected[3:20:2, 5:40:3])  # strided view
    assert np.array_equal(rgb555_index(img.reshape(-1, 3)), expected.ravel())
    assert rgb555_index(np.zeros((0, 3), np.uint8)).shape == (0,)


def test_background_votes_keep_a_class_only_where_it_is_likelier_by_the_weight():
    ball = np.tile(np.array([[40, 200, 220]], np.uint8), (100, 1))
    # background: 1 % of its pixels share the ball's cell, the rest elsewhere
    bg = np.concatenate([np.tile(np.array([[40, 200, 220]], np.uint8), (10, 1)),
                         np.tile(np.array([[40, 150, 30]], np.uint8), (990, 1))])
    probe = np.array([[[40, 200, 220], [40, 150, 30]]], np.uint8)
    for weight, ball_kept in ((1.0, True), (50.0, True), (200.0, False)):
        t = ColorTable.from_samples({Color.ORANGE: ball}, radius=0, background=bg, background_weight=weight)
        assert (t.classify(probe)[0, 0] == Color.ORANGE) == ball_kept, weight
        assert t.classify(probe)[0, 1] == Color.UNKNOWN


def test_hue_arc_is_the_shortest_and_may_wrap():
    assert hue_arc(np.array([350.0, 355.0, 0.0, 5.0, 10.0]), 1.0) == (350.0, 10.0)
    assert hue_arc(np.array([10.0, 20.0, 30.0, 200.0]), 0.75) == (10.0, 30.0)


def test_fit_hsv_learns_the_ball_hue_and_survives_light_changes():
    rng = np.random.default_rng(5)
    yellow = _noisy((40, 200, 220), 0, 3000, rng)
    green = _noisy((40, 150, 30), 0, 3000, rng)
    th = fit_hsv({Color.ORANGE: yellow, Color.GREEN: green})
    (c1, lo1, hi1), (c2, lo2, hi2) = th.hues
    assert (c1, c2) == (Color.ORANGE, Color.GREEN) and lo1 < 55 < hi1 < lo2 < 120 < hi2
    table = ColorTable.from_hsv(th)
    for scale in (0.7, 1.0, 1.3):
        lit = np.clip(yellow * scale, 0, 255).astype(np.uint8)[None]
        assert np.mean(table.classify(lit) == Color.ORANGE) > 0.95, scale
