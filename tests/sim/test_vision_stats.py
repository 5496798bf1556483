"""Honest statistics: every eligible frame counts, misses by reason, errors by band and motion."""

import math

import pytest

from kerberos.sim.vision_stats import CameraStats, bearing_error_deg, motion


def test_detection_rate_counts_misses_and_errors_go_by_band_and_motion():
    s = CameraStats()
    s.fix(1.0, 0.0, 0.01)
    s.fix(3.0, 0.0, 0.02)
    s.fix(6.0, 2.0, 0.05)
    s.miss("border")
    s.miss("border")
    s.miss("no_observation")
    s.other_fixes += 1
    out = s.summary()
    assert out["eligible_frames"] == 6 and out["fixes"] == 3 and out["detection_rate"] == 0.5
    assert out["misses"] == {"border": 2, "no_observation": 1} and out["fixes_of_ineligible_frames"] == 1
    assert out["static"]["n"] == 2 and out["moving"]["n"] == 1 and out["fast"]["n"] == 0
    assert out["static"]["0.5-2m"]["n"] == 1 and out["static"]["2-4m"]["error_rel_p95"] == pytest.approx(0.02)
    assert out["moving"]["4-8m"]["error_rel_p50"] == pytest.approx(0.05)


def test_motion_classes_and_bearing_error():
    assert (motion(0.1), motion(3.0), motion(7.0)) == ("static", "moving", "fast")
    assert bearing_error_deg((1.0, 0.01), (1.0, -0.01)) == pytest.approx(math.degrees(0.02), rel=1e-3)
    assert bearing_error_deg((-1.0, 0.001), (-1.0, -0.001)) == pytest.approx(math.degrees(0.002), rel=1e-2)
