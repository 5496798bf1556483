"""kerberos bench latency: both launch modes measured per command, with the hop floor and the stages."""

import json

from kerberos import cli


def test_bench_latency_measures_both_modes_against_a_zenoh_hop(tmp_path, capsys):
    out = tmp_path / "lat.json"
    cfg = tmp_path / "k.toml"
    cfg.write_text('[bus]\nrobot = "test_bench_latency"\n')
    assert cli.main(["bench", "latency", "--shots", "1", "--config", str(cfg), "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    for mode in ("one", "processes"):
        m = doc[mode]
        assert m["n"] > 20 and 0 < m["p50_ms"] <= m["p99_ms"]
        assert m["p50_hops"] > 1  # a command takes more than one hop from its frame
        stages = [m["stages"][k]["p50_ms"] for k in ("camera delivers (exposure)", "grabber publishes the frame",
                                                     "RPS world state", "planner's drive command")]
        assert stages == sorted(stages)  # the stages come in the order of the pipeline
    hop = doc["hop"]
    assert hop["n"] >= 390 and 0 < hop["p50_ms"] < doc["one"]["p50_ms"]
    table = capsys.readouterr().out
    assert "one process per actor" in table and "where the time goes" in table
