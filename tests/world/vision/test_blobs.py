import cv2
import numpy as np

from kerberos.world.vision.blobs import Blob, best_ball_blob, find_blobs, red_improvement


def _disc(shape, cx, cy, r):
    m = np.zeros(shape, np.uint8)
    cv2.circle(m, (round(cx * 16), round(cy * 16)), round(r * 16), 1, -1, cv2.LINE_8, shift=4)
    return m


def test_disc_centre_of_mass_is_sub_pixel():
    b, = find_blobs(_disc((60, 80), 40.25, 30.75, 9.0))
    assert abs(b.cx_px - 40.25) < 0.1 and abs(b.cy_px - 30.75) < 0.1
    assert b.x0 <= 32 and b.x1 >= 48 and b.width_px == b.x1 - b.x0 + 1
    assert abs(b.area_px - np.pi * 81) < 0.1 * np.pi * 81


def test_roundness_circle_high_line_low():
    disc, = find_blobs(_disc((60, 60), 30, 30, 10))
    m = np.zeros((60, 60), np.uint8)
    cv2.line(m, (5, 5), (55, 40), 1, 2)
    line, = find_blobs(m)
    square = np.zeros((60, 60), np.uint8)
    square[10:30, 10:30] = 1
    sq, = find_blobs(square)
    assert disc.roundness > 90 and line.roundness < 20 and disc.roundness > sq.roundness + 8
    assert 0 <= line.roundness <= disc.roundness <= 100


def test_half_covered_ball_is_still_fairly_round():
    m = _disc((60, 60), 30, 30, 12)
    m[:, 31:] = 0
    half, = find_blobs(m)
    assert 60 < half.roundness < 85


def test_blobs_largest_first_and_min_area():
    m = _disc((50, 100), 20, 25, 8) | _disc((50, 100), 70, 25, 4)
    m[2, 2] = 1
    blobs = find_blobs(m, min_area_px=5)
    assert len(blobs) == 2 and blobs[0].area_px > blobs[1].area_px
    assert abs(blobs[0].cx_px - 20) < 0.1 and abs(blobs[1].cx_px - 70) < 0.1
    assert len(find_blobs(m)) == 3
    assert find_blobs(np.zeros((5, 5), np.uint8)) == []


def test_blob_inside_a_ring_is_found():
    m = np.zeros((60, 60), np.uint8)
    cv2.circle(m, (30, 30), 20, 1, 2)
    m[28:33, 28:33] = 1
    blobs = find_blobs(m)
    assert len(blobs) == 2 and blobs[1].area_px == 25 and blobs[1].roundness > 70
    assert blobs[0].roundness < 50


def test_red_improvement_fills_noise_holes_without_growing():
    m = _disc((60, 60), 30, 30, 10)
    clean_area = int(m.sum())
    holes = np.random.default_rng(1).random(m.shape) < 0.1
    m[holes] = 0
    assert len(find_blobs(m)) >= 1
    closed = red_improvement(m)
    b, = find_blobs(closed)
    assert abs(b.area_px - clean_area) <= 0.03 * clean_area
    grown, = find_blobs(red_improvement(_disc((60, 60), 30, 30, 10), grow=True))
    assert grown.width_px == b.width_px + 2


def _blob(area, roundness):
    return Blob(area, 0.0, 0.0, 0, 0, 1, 1, roundness)


def test_best_ball_blob_is_the_largest_if_big_and_round():
    blobs = [_blob(30, 90.0), _blob(80, 70.0), _blob(10, 99.0)]
    assert best_ball_blob(blobs, min_area_px=20, min_roundness=50).area_px == 80
    assert best_ball_blob(blobs, min_area_px=100, min_roundness=50) is None
    # the seed tests only the largest: a flat largest blob means no ball
    assert best_ball_blob([_blob(80, 20.0), _blob(30, 90.0)], 20, 50) is None
    assert best_ball_blob([], 1, 0) is None


def test_max_blobs_keeps_the_largest():
    m = np.zeros((20, 40), np.uint8)
    m[1:3, 1:3] = 1  # 4 px
    m[5:10, 5:10] = 1  # 25 px
    m[12:15, 20:23] = 1  # 9 px
    assert [b.area_px for b in find_blobs(m)] == [25, 9, 4]
    assert [b.area_px for b in find_blobs(m, max_blobs=2)] == [25, 9]
    assert [b.area_px for b in find_blobs(m, min_area_px=5, max_blobs=5)] == [25, 9]


def _whole_frame_blobs(mask, min_area_px, max_blobs):
    """The blobs as labelling the whole frame gives them (find_blobs labels only the set pixels' box)."""
    n, labels, stats, centroids = cv2.connectedComponentsWithStatsWithAlgorithm(mask, 8, cv2.CV_32S, cv2.CCL_BBDT)
    areas = stats[1:, cv2.CC_STAT_AREA]
    keep = np.flatnonzero(areas >= min_area_px)
    keep = keep[np.argsort(-areas[keep], kind="stable")][:max_blobs] + 1
    return [(int(stats[i, 4]), int(stats[i, 0]), int(stats[i, 1]), int(stats[i, 0] + stats[i, 2] - 1),
             int(stats[i, 1] + stats[i, 3] - 1), round(float(centroids[i, 0]), 9), round(float(centroids[i, 1]), 9))
            for i in keep]


def test_labelling_the_set_pixels_box_gives_the_whole_frames_blobs_in_its_order():
    rng = np.random.default_rng(3)
    for _ in range(300):
        h, w = (int(v) for v in rng.integers(5, 120, 2))
        m = (rng.random((h, w)) < rng.uniform(0.005, 0.5)).astype(np.uint8)
        m[:int(rng.integers(0, h))] = 0  # the set pixels' box starts at odd and even corners
        m[:, :int(rng.integers(0, w))] = 0
        for min_area, max_blobs in ((1, None), (1, 24), (3, 1)):
            got = [(b.area_px, b.x0, b.y0, b.x1, b.y1, round(b.cx_px, 9), round(b.cy_px, 9))
                   for b in find_blobs(m, min_area, max_blobs)]
            assert got == _whole_frame_blobs(m, min_area, max_blobs)  # ties among equal areas included
    assert find_blobs(np.zeros((40, 40), np.uint8)) == []
