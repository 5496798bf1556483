"""kerberos bench vision --sim: the statistics keys, from the hall's true robot."""

import json

from kerberos import cli

KEYS = ("stereo.static.error_rel_p95", "stereo.moving.error_rel_p95", "stereo.detection_rate",
        "fisheye.bearing_err_p95_deg", "fisheye.range_rel_p95")


def test_bench_vision_sim_writes_the_keys_and_a_picture(tmp_path):
    cfg = tmp_path / "k.toml"
    cfg.write_text("[sim]\ntolerances = false\nlight = false\n")  # built to the drawing: the stack knows it
    out, png = tmp_path / "b.json", tmp_path / "e.png"
    assert cli.main(["bench", "vision", "--sim", "--no-speed", "--positions", "8", "--config", str(cfg),
                     "--json", str(out), "--error-png", str(png)]) == 0
    doc = json.loads(out.read_text())
    assert all(doc[k] is not None for k in KEYS)
    st = doc["sim"]["stereo"]
    assert st["eligible_frames"] == st["fixes"] + sum(st["misses"].values()) and doc["stereo.detection_rate"] > 0.8
    assert doc["stereo.static.error_rel_p95"] < 0.1 and doc["fisheye.bearing_err_p95_deg"] < 2.0
    assert png.stat().st_size > 1000
    rb = doc["sim"]["robots"]  # the other robots in 20 fisheye frames
    assert rb["frames"] == 20 and rb["robots"] >= 20 and sum(b["robots"] for b in rb["by_band"].values()) == rb["robots"]
    assert doc["fisheye.robots.detection_rate"] > 0.8 and doc["fisheye.robots.false_per_frame"] < 0.5
    assert rb["error_m_p95"] < 0.3
    ln = doc["sim"]["lines"]  # the keeper placed by the field's lines in 20 fisheye frames
    assert ln["frames"] == 20 and doc["fisheye.lines.fit_rate"] >= 0.9
    assert doc["fisheye.lines.pose_err_m_p95"] < 0.03 and doc["fisheye.lines.heading_err_deg_p95"] < 1.0
    se = ln["search"]  # the same frames, a lost keeper's search from 0.45 m and 15 degrees off
    assert se["found"] + se["wrong"] + se["none"] == 20 and se["found"] >= 14 and se["wrong"] == 0
