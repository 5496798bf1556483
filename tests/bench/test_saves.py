"""kerberos bench saves: three keepers on a stratified part of the suite; table, JSON and PNGs."""

import json

import cv2

from kerberos import cli
from kerberos.bench import saves, saves_report
from kerberos.sim.suite import CLASSES


def test_the_bench_plays_every_keeper_and_writes_table_json_and_pictures(tmp_path, capsys):
    out, png = tmp_path / "saves.json", tmp_path / "img"
    assert cli.main(["bench", "saves", "--seed", "3", "--shots", "2", "--json", str(out), "--png", str(png)]) == 0
    text = capsys.readouterr()
    assert "project / oracle saves" in text.out and "wall time" in text.out
    assert "oracle 2/2" in text.err  # the progress bar
    doc = json.loads(out.read_text())
    assert set(doc["keepers"]) == {"seed", "project", "oracle"}
    # the stack keepers see with the team's calibration of the hall's robot, as in kerberos sim
    assert doc["vision"]["stereo_calibration"].endswith("-stereo.json")
    assert doc["vision"]["fisheye_calibration"].endswith("-fisheye.json")
    for k in doc["keepers"].values():  # the classes played (two shots: the first two), none made up
        assert "save_rate" in k and set(k["classes"]) == set(CLASSES[:2])
        assert all("save_rate" in c for c in k["classes"].values())
    # every shot counts, for every keeper: two shots, the first of the first two classes
    assert [s["cls"] for s in doc["per_shot"]] == list(CLASSES[:2])
    assert all(s[k] for s in doc["per_shot"] for k in ("seed", "project", "oracle"))
    stack = doc["keepers"]["project"]
    assert stack["lockstep_timeouts"] == 0 and "sign_changes_per_s_max" in stack
    fits = stack["line_fits"]  # the keeper placed by the field's lines all along, never lost
    assert fits["fits_used"] > 20 and fits["searches"] == 0
    assert stack["kicks_on_stuck_ball"] == 0 and doc["done_when"]["project_over_oracle"] is not None
    # counted from when the stack had the placed ball (soon: its cameras see it at once), and over
    # the whole staging, which holds at least as many changes
    seen = stack["placed_ball_seen_s"]
    assert seen["never"] == [] and 0.0 <= seen["p50"] <= seen["max"] < 1.0
    whole = stack["sign_changes_per_s_max_whole_staging"]
    assert all(whole[k] >= stack["sign_changes_per_s_max"][k] for k in whole)
    # how soon after each shot the stack saw the ball move and sent the keeper (the hall's time)
    moving = stack["reaction"]["moving_s"]
    assert moving["n"] + moving["none"] == stack["on_target"] and moving["n"] >= 1
    assert 0.0 < moving["p50"] < 0.5 and "the RPS calls the ball moving" in text.out
    # the machine's speed beside the wall time: the floor timed before and after the suite
    before, after = doc["floor_us"]
    assert 0 < before and 0 < after and "floors" in text.out and "as in kerberos bench render" in text.out
    # two shots are not the whole suite: not held to its time
    assert doc["done_when"]["met_whole_suite_wall"] is None and "target under" not in text.out
    for wall_s, verdict in ((599.0, "met"), (600.0, "not met")):  # as if it had been the whole suite
        whole = dict(doc, shots=doc["suite_size"], wall_s=wall_s)
        whole["done_when"] = saves_report._done_when(whole, list(CLASSES[:2]))
        assert f"target under 600 s: {verdict})" in saves_report.format_table(whole)
    for name in ["saves.png"] + [f"saves-{c}.png" for c in CLASSES[:2]]:
        img = cv2.imread(str(png / name))
        assert img is not None and img.shape[1] > 200, name


def test_the_oracle_alone_repeats_itself():
    one = saves.run(seed=6, n_shots=10, keepers=("oracle",))
    two = saves.run(seed=6, n_shots=10, keepers=("oracle",))
    assert one["keepers"]["oracle"]["shots"] == two["keepers"]["oracle"]["shots"]
    assert one["keepers"]["oracle"]["reaction_saves"] == two["keepers"]["oracle"]["reaction_saves"]
    s = saves_report.summary(one)
    assert s["shots"] == 10 and s["keepers"]["oracle"]["of_saveable"] in (1.0, None)
    assert s["done_when"] == {}  # needs all three keepers
    # held still after the shot, the oracle saves a subset of what it saves at once, fewer the longer
    saved = {r["index"] for r in one["keepers"]["oracle"]["shots"] if r["outcome"] == "saved"}
    late = [set(one["keepers"]["oracle"]["reaction_saves"][f"{d:g}"]) for d in saves.REACTIONS_S]
    assert all(a <= saved for a in late) and all(len(b) <= len(a) for a, b in zip(late, late[1:]))
    assert [s["oracle_reaction"][f"{d:g}"]["saves"] for d in saves.REACTIONS_S] == [len(a) for a in late]
    # the deflected shot (the stratified ten of seed 6 hold one on target) by the oracle that learns a deflection at the touch
    blind = one["keepers"]["oracle"]
    assert blind["blind_of"] and set(blind["blind_saves"]) <= set(blind["blind_of"])
    row = s["oracle_deflection_blind"]["deflected"]
    assert row["on_target"] == len(blind["blind_of"]) and row["oracle_deflection_blind"] == len(blind["blind_saves"])
    assert row["oracle_deflection_blind"] <= row["oracle"]


def test_workers_that_have_reported_end_by_themselves_and_the_others_are_stopped():
    """A worker that has sent its results may still be closing its match: it is let end by itself
    (interrupted there it printed a KeyboardInterrupt's traceback once, at the end of a whole
    suite); one that has not (a stop, an error) is stopped at once."""
    import multiprocessing as mp
    import signal
    import time

    ctx = mp.get_context("spawn")
    closing, busy = ctx.Process(target=time.sleep, args=(0.5,)), ctx.Process(target=time.sleep, args=(30.0,))
    closing.start()
    busy.start()
    saves._stop([closing], [], settle_s=saves.STOP_GRACE_S)
    saves._stop([busy], [])
    assert closing.exitcode == 0  # it ended by itself
    assert busy.exitcode == -signal.SIGTERM  # stopped, not waited for (nor killed after the grace)
