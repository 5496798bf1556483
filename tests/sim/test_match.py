"""Whole matches: the real stack over real zenoh sessions, shared memory and ptys."""

import asyncio
import json
import random
import re
import uuid

import cv2
import pytest

from kerberos import cli, config
from kerberos.io.bus import Bus
from kerberos.sim.match import run_match
from kerberos.sim.results import format_table
from kerberos.stack.registry import ACTOR_NAMES
from kerberos.sim.shots import load_scenario

SCENARIO = {"shots": [
    {"from_m": [-1.0, 0.8, 0.11], "velocity_mps": [-3.5, -0.7, 0.0]},
    {"from_m": [-0.5, -1.0, 0.11], "velocity_mps": [-4.0, 0.3, 0.0]},
    {"from_m": [-1.5, 0.0, 0.11], "velocity_mps": [-3.6, 0.2, 3.0]},
]}


def robot_name() -> str:
    """A robot name of its own, so that rings and keys never meet another match on this host."""
    return f"test_{uuid.uuid4().hex[:8]}"


def play(overrides, scenario=SCENARIO):
    cfg = config.load(None, {"bus.robot": robot_name(), **overrides})
    return asyncio.run(run_match(cfg, load_scenario(scenario, cfg.field))).summary()


def test_short_match_with_one_process_per_actor_saves_and_localises():
    # a robot built to its drawing: the stack, uncalibrated, knows it exactly (the robot as
    # built and its calibration are tested in tests/calib/test_sim_calib.py). The seed's
    # decisions; the project's are held to the same bound below, a known failure.
    s = play({"launch.processes": True, "sim.tolerances": False, "sim.light": False, "planner.behaviour": "seed"})
    assert s["processes"] is True and s["shots"] == 3 and s["lockstep_timeouts"] == 0
    assert s["saves"] >= 1
    assert s["stereo"]["n"] > 10 and s["stereo"]["relative"]["p95"] <= 0.10
    v = s["vision"]["stereo"]  # every eligible frame counted, misses included
    assert v["eligible_frames"] == v["fixes"] + sum(v["misses"].values()) > 10 and v["detection_rate"] > 0.5
    assert s["robot_build"]["tolerances"] is False
    assert s["fisheye"]["n"] > 10 and s["fisheye"]["relative"]["p50"] <= 0.05
    for cam in ("left", "right", "fisheye"):
        assert s["frames"][cam]["processed"] > 50
    assert s["latency_ms"]["p50"] > 0
    assert set(s["health"]) == set(ACTOR_NAMES)  # every actor process reported its counters
    assert all(h["dropped_bad"] == 0 for h in s["health"].values())
    fixes = s["health"]["rps"]["figures"]  # the RPS's own counters came across in its health
    assert fixes["fixes_used"] > 10 and {"fixes_unseen", "fixes_outside", "fixes_late"} <= set(fixes)
    row = re.search(r"RPS fixes used / refused\s+(\d+) \(\d+ late\) / ", format_table(s))
    assert row and int(row.group(1)) == fixes["fixes_used"]
    assert fixes["track_resets"] >= 3 and {"track_dropped", "track_reverted"} <= set(fixes)  # each of the 3 shots restarted it
    row = re.search(r"ball track resets \(undone\) / points dropped looking back\s+(\d+) \((\d+)\) / (\d+)",
                    format_table(s))
    assert row and [int(g) for g in row.groups()] == [fixes[k] for k in ("track_resets", "track_reverted", "track_dropped")]


def test_the_projects_smooth_head_localises_a_moving_ball_as_well():
    """Held since the firmware's ramp is within the motor's torque (1500 deg/s^2): 10.0 % here;
    at 2700 deg/s^2 it was 14.8 % (the prediction a half-step off between a pair's captures,
    docs/vision.md)."""
    s = play({"sim.tolerances": False, "sim.light": False})
    assert s["stereo"]["n"] > 10 and s["stereo"]["relative"]["p95"] <= 0.10


def delayed_delivery(monkeypatch, max_s: float, seed: int = 1) -> list[int]:
    """Every message reaches its actor up to ``max_s`` late, at random, in order per topic and
    subscriber (as zenoh keeps it) but not across topics: how a loaded machine may deliver.
    Returns a one-item counter of the messages delayed."""
    rng, delayed = random.Random(seed), [0]
    plain = Bus._deliverer

    def deliverer(self, topic, inbox):
        deliver, last = plain(self, topic, inbox), [0.0]

        def later(key, payload):
            loop = asyncio.get_running_loop()
            last[0] = max(last[0], loop.time() + rng.uniform(0.0, max_s))
            delayed[0] += 1
            loop.call_at(last[0], deliver, key, payload)
        return later

    monkeypatch.setattr(Bus, "_deliverer", deliverer)
    return delayed


def test_lockstep_gives_the_same_match_twice_and_the_same_as_processes(monkeypatch):
    one = play({})
    with monkeypatch.context() as m:  # the second time on a machine that delivers late and out of step
        delayed = delayed_delivery(m, 0.03)
        again = play({})
    assert delayed[0] > 1000
    for key in ("per_shot", "stereo", "fisheye", "frames", "situations"):
        assert one[key] == again[key], key
    assert one["per_shot"] == play({"launch.processes": True})["per_shot"]


def test_cli_replays_a_scenario_with_json_and_picture(tmp_path, capsys):
    scenario = tmp_path / "shots.json"
    scenario.write_text(json.dumps({"shots": SCENARIO["shots"][:1]}))
    out, png = tmp_path / "out.json", tmp_path / "out.png"
    cfg = tmp_path / "k.toml"
    cfg.write_text(f'[bus]\nrobot = "{robot_name()}"\n')
    assert cli.main(["sim", "--scenario", str(scenario), "--json", str(out), "--report", str(png), "--quiet",
                     "--config", str(cfg)]) == 0
    table = capsys.readouterr().out
    assert "save rate" in table and "stereo error" in table and "latency" in table
    doc = json.loads(out.read_text())
    assert doc["shots"] == 1 and doc["per_shot"][0]["outcome"] in ("goal", "saved", "off_target")
    assert doc["per_shot"][0]["from_m"] == SCENARIO["shots"][0]["from_m"]
    img = cv2.imread(str(png))
    assert img is not None and img.shape[0] > 300 and img.shape[1] > 600


@pytest.mark.parametrize("text, words", [
    ('{"shots": [{"from_m": [0, 0], "velocity_mps": [1, 0, 0]}]}', "from_m"),
    ('{"shots": [{"from": [0, 0, 0.11], "velocity_mps": [1, 0, 0]}]}', "from"),
    ('not json', "scenario"),
])
def test_cli_refuses_a_bad_scenario_with_a_clear_error(tmp_path, capsys, text, words):
    scenario = tmp_path / "bad.json"
    scenario.write_text(text)
    assert cli.main(["sim", "--scenario", str(scenario), "--quiet"]) == 2
    assert words in capsys.readouterr().err


def test_cli_refuses_a_config_with_a_typo(tmp_path, capsys):
    cfg = tmp_path / "k.toml"
    cfg.write_text("[sim]\nshot = 3\n")
    assert cli.main(["sim", "--config", str(cfg), "--quiet"]) == 2
    assert "unknown config key 'sim.shot' (did you mean 'shots'?)" in capsys.readouterr().err


class _Unheard:
    """Traffic's bus, for a test of its wait alone: nothing is ever heard."""

    def subscribe(self, topic, inbox):
        return None


def test_a_stop_that_meets_news_from_the_stack_still_stops_the_match():
    # Python 3.11's asyncio.wait_for returns the result and drops the cancel when the two land
    # in one loop iteration; in a lockstep match news comes every few ms, and Ctrl-C went unheard
    # (CI, 2 of 3 clean runs). Traffic.until must pass the cancel on however the two meet.
    from kerberos.sim.match import Traffic
    from kerberos.sim.results import MatchResult

    async def main():
        traffic = Traffic(_Unheard(), None, MatchResult(clock="lockstep", processes=False, seed=1))
        waiter = asyncio.create_task(traffic.until(lambda: False, 3.0))
        await asyncio.sleep(0)  # the waiter waits on the event
        traffic.changed.set()
        waiter.cancel()
        with pytest.raises(asyncio.CancelledError):
            await waiter

    asyncio.run(main())


# (metres and degrees off; the odometry's error below at least; fits taken at least; searches that found it)
@pytest.mark.parametrize("off_m, off_deg, odo_min_m, fits_min, searched", [
    (0.15, 4.0, 0.08, 100, 0),
    (0.45, 15.0, 0.2, 80, 1),  # the first 1.7 s lost: fewer fits taken
])
def test_a_keeper_put_down_off_its_spot_finds_itself_by_the_field_lines(off_m, off_deg, odo_min_m, fits_min, searched):
    """The referee puts the keeper down off its base position and turned; nobody tells the stack.
    Odometry alone stays that far off all match; the RPS, correcting it by the lines the fisheye
    sees (seed 4.4.1), gets there within three seconds and stays within centimetres: 15 cm and 4
    degrees off by the fit, a few millimetres a frame; 45 cm and 15 degrees off, beyond the fit's
    reach, by the search of a lost keeper (one jump)."""
    from kerberos.sim.team_calibration import SHIPPED

    calibrated = {f"vision.{k}": str(v) for k, v in SHIPPED.items()}  # as the team calibrated this build
    cfg = config.load(None, {"bus.robot": robot_name(), "sim.placement_error_m": off_m,
                             "sim.placement_error_deg": off_deg, **calibrated})
    result = asyncio.run(run_match(cfg, load_scenario(SCENARIO, cfg.field)))
    s = result.summary()
    pose = s["self_pose"]
    assert pose["n"] > 100  # every fisheye frame's state scored
    assert pose["odometry"]["error_m"]["p50"] > 0.8 * off_m and pose["odometry"]["error_deg"]["p50"] > 0.5 * off_deg
    t0 = result.pose_errors[0][0]
    late = [e for e in result.pose_errors if e[0] - t0 > 3.0]
    assert len(late) > 40
    assert max(e[1] for e in late) < 0.03 and max(e[2] for e in late) < 1.0  # the RPS: m, deg
    assert min(e[3] for e in late) > odo_min_m  # odometry alone, at the same frames
    fits = s["health"]["rps"]["figures"]
    assert fits["fits_used"] > fits_min and fits["fits_used"] > 5 * fits["fits_refused"]
    assert fits["relocalised"] == searched and (fits["searches"] == 0) == (searched == 0)
    assert "keeper pose error (RPS: odometry + lines)" in format_table(s)
