"""The 640x480 speed rows of `kerberos bench vision` (behaviour only, no timing goals)."""

from kerberos.bench import pipeline


def test_speed_rows_report_ratios_to_their_floor_and_the_targets():
    result = pipeline.speed(n_frames=3)
    assert set(result["us"]) == {"floor 640x480 (inRange + CC)", "ball 640x480 (seed)", "stereo pair 640x480"}
    summary = pipeline.speed_summary(result)
    for name, target in pipeline.SPEED_TARGETS_US.items():
        row = summary[name]
        assert row["target_us"] == target and isinstance(row["target_met"], bool)
        assert row["p50_us"] > 0 and row["p50_over_floor"] > 0
    text = pipeline.format_speed(summary)
    assert "ball 640x480 (seed)" in text and ("met" in text)
