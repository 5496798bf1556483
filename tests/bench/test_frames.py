"""The frames benchmark runs end to end with a tiny frame count (behaviour, no timing goals)."""

from kerberos.bench import frames as bench


def test_benchmark_reports_every_option_against_the_floor():
    result = bench.run(n_frames=20, width=64, height=48)
    assert result["frame"]["bytes"] == 64 * 48 * 3
    assert result["floor"]["p50_us"] > 0 and result["floor"]["fps"] > 0
    for option in ("ring", "zenoh_put", "zenoh_put_tcp"):
        o = result["options"][option]
        assert "error" not in o, o
        assert o["latency_p50_us"] > 0 and o["latency_p99_us"] >= o["latency_p50_us"]
        assert o["throughput_fps"] > 0
        assert o["frames"] == 40 and o["missed"] == o["torn"] == o["bad_checksum"] == 0
    assert result["options"]["ring"]["commit_to_view_p50_us"] > 0
    assert result["options"]["zenoh_put_tcp"]["payload_in_shm"] == 0
    assert "zenoh_shm" in result["options"]  # figures, or the error it met
    table = bench.format_table(result)
    assert all(name in table for name in bench.OPTIONS) and "floor" in table


def test_pipeline_bench_reports_every_step_against_its_floor():
    from kerberos.bench.pipeline import format_table, run

    result = run(n_frames=3)
    assert {"floor", "render stereo (one camera)", "render fisheye", "render stereo (one camera), standing",
            "render fisheye, standing", "stereo locate (pair)", "fisheye locate",
            "colour table classify 320x240", "RPS update + planner decision"} == set(result["us"])
    assert all(len(t) == 3 and (t > 0).all() for t in result["us"].values())
    assert "p50 / floor" in format_table(result)
