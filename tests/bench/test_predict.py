"""The prediction benchmark runs end to end on a tiny configuration (behaviour, no timing goals)."""

import json

import cv2
import numpy as np

from kerberos import cli
from kerberos.bench import predict, predict_plot, predict_report
from kerberos.bench import predict_tracks as pt
from kerberos.world.ball_track import MODELS, TrackConfig


def test_predict_bench_measures_every_model_and_writes_json_and_png(tmp_path):
    result = predict.run(n_shots=16, seed=3, windows=(5, 10), timing_points=40)
    for name in MODELS:
        m = result["models"][name]
        assert m["us_per_update"] > 0 and m["polyfit_us"] > 0 and m["track_us_per_frame"] > 0
        assert 0.0 < m["ratio_to_polyfit"] < 100.0
        assert ("air" in m) == (name != "linear")
    ground = result["crossing_error_m_at_0_5s"]
    assert ground["model"]["model"] == TrackConfig().model and ground["model"]["window"] == 10
    assert 0.0 <= ground["ground"] < 1.0 and isinstance(ground["met"], bool)
    lob = result["landing_error_m_at_0_5s"]
    assert lob["lob"] is None or 0.0 <= lob["lob"] < 2.0
    counts = result["config"]["counts"]
    assert counts["ground"] + counts["lob"] == 16 and counts["clearance"] == 4
    noise = result["config"]["noise"]
    assert 0.002 < noise["p50_rel"] < 0.02 and noise["p50_rel"] < noise["p95_rel"]
    rows = result["tables"]["ground_crossing_y"]
    assert {(r["model"], r["window"]) for r in rows} >= {("linear", 5), ("linear", 10), ("kalman", 10)}
    assert all(r["p50"] is None or r["p50"] <= r["p95"] or r["p95"] is None for r in rows)
    table = predict_report.format_table(result)
    assert "us/update" in table and "crossing y error" in table and "target" in table
    path = tmp_path / "pred.json"
    predict_report.write_json(result, path)
    back = json.loads(path.read_text())
    assert back["models"]["linear"]["us_per_update"] == result["models"]["linear"]["us_per_update"]
    png = tmp_path / "pred.png"
    predict_plot.draw(result, png)
    assert cv2.imread(str(png)).shape[:2] == (720, 1120)


def test_cli_bench_predict(tmp_path, capsys):
    out = tmp_path / "p.json"
    assert cli.main(["bench", "predict", "--shots", "8", "--timing-points", "40", "--json", str(out)]) == 0
    assert "track prediction" in capsys.readouterr().out
    assert set(json.loads(out.read_text())) >= {"models", "crossing_error_m_at_0_5s", "landing_error_m_at_0_5s",
                                                "tables", "curves", "config"}


def test_a_frame_taken_in_the_step_of_a_bounce_is_at_that_bounce():
    """The truth a landing prediction is held against: the models' ``landing`` gives the next
    landing at or after now, so a frame in the very step of a bounce is at that bounce (once a
    lob's second landing was charged 1.6 m against a track that named the bounce under way)."""
    path = pt.TruePath("lob", np.array([0.0, 0.5, 0.9]), np.zeros((3, 3)),
                       ((0.5, -3.0, 0.2), (0.9, -4.0, 0.5)), ())
    assert path.next_landing(0.2) == (0.5, -3.0, 0.2)
    assert path.next_landing(0.5) == (0.5, -3.0, 0.2)
    assert path.next_landing(0.51) == (0.9, -4.0, 0.5)
    assert path.next_landing(0.95) is None


def test_the_ball_is_seen_lying_before_the_kick_and_the_shot_is_counted_from_the_kick():
    """``pre_kick_s``: frames of the ball where it is kicked from, at the cameras' rate, before
    the shot's own frames, which are the same with or without them; errors count from the kick."""
    from kerberos.sim.shots import seeded_shots
    from kerberos.world.field import FieldConfig

    field = FieldConfig()
    path = pt.true_path(seeded_shots(1, 5, field)[0], field, -5.0)
    eye = (-4.0, 0.0, 0.6)
    plain = pt.observe(path, np.random.default_rng(1), 25.0, eye, 1.0)
    seen = pt.observe(path, np.random.default_rng(1), 25.0, eye, 1.0, pre_kick_s=0.5,
                      rng_pre=np.random.default_rng(2))
    assert plain.kicked == 0 and seen.kicked == 12
    assert np.array_equal(seen.xyz[12:], plain.xyz) and np.array_equal(seen.t_s[12:], plain.t_s)
    assert np.all(seen.t_s[:12] < 0.0) and np.allclose(np.diff(seen.t_s), 0.04)
    assert np.all(np.linalg.norm(seen.xyz[:12] - path.xyz[0], axis=1) < 0.5)
    rec = predict._errors(TrackConfig(), [path], [seen], -4.0, field.ball_radius_m)[0]
    assert len(rec["ey"]) == len(rec["t"]) == plain.t_s.size
