"""The coach over real sessions on loopback: found with no flags, commands through its page,
several robots at once, and only the coach's credentials may command a robot."""

import asyncio
import json
import math
import subprocess
import time
import uuid

import aiohttp
import pytest
import zenoh

from kerberos.io import codec, credentials, keys
from kerberos.world.messages import CoachCommand, DriveCommand, KickCommand, SimClock
from tests.support.coachclient import KERBEROS, Views, session, start_match, stop, wait_advertised, wait_served
from tests.support.ports import free_port

async def _page_states(url: str, command: str | None, seconds: float) -> list[dict]:
    out = []
    async with aiohttp.ClientSession() as http, http.ws_connect(url) as ws:
        if command:
            await ws.send_str(json.dumps({"type": "command", "command": command, "robot": None}))
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            msg = await ws.receive(timeout=5)
            data = json.loads(msg.data)
            if data["type"] == "state":
                out.append(data)
    return out


def test_a_local_coach_finds_the_match_with_no_flags_and_stops_and_starts_it(tmp_path, runtime):
    robot = f"test_{uuid.uuid4().hex[:8]}"
    match = start_match(tmp_path, robot)
    port = free_port()
    coach = None
    try:
        wait_advertised(robot)
        coach = subprocess.Popen(KERBEROS + ["coach", "--http", f"127.0.0.1:{port}"], stdout=subprocess.DEVNULL,
                                 stderr=subprocess.PIPE, text=True)
        url = f"http://127.0.0.1:{port}/ws"
        wait_served(port)
        states = asyncio.run(_page_states(url, None, 3.0))
        robots = [r for s in states for r in s["robots"] if r["name"] == robot]
        assert robots and robots[-1]["actors"]["running"] == robots[-1]["actors"]["total"] > 10
        poses = {tuple(r["pose"][:2]) for r in robots}
        assert robots[-1]["link"]["loss"] < 0.05 and len(states) >= 20  # ten pushes a second
        stopped = asyncio.run(_page_states(url, "stop", 3.0))
        last = [r for r in stopped[-1]["robots"] if r["name"] == robot][0]
        assert last["phase"] == "stopped" and last["wheels_mps"] == [0.0, 0.0]
        assert last["commands"]["acked"] == last["commands"]["sent"] >= 1
        kicks = last["kicks_fired"]
        later = asyncio.run(_page_states(url, None, 2.0))
        quiet = [r for s in later for r in s["robots"] if r["name"] == robot]
        assert all(r["wheels_mps"] == [0.0, 0.0] and r["kicks_fired"] == kicks for r in quiet)  # held until start
        started = asyncio.run(_page_states(url, "start", 4.0))
        again = [r for s in started for r in s["robots"] if r["name"] == robot]
        assert again[-1]["phase"] == "playing"
        assert all(h["restarts"] == 0 for h in again[-1]["actors"]["health"].values()), again[-1]["actors"]
        assert len(poses) > 1 or any(r["wheels_mps"] != [0.0, 0.0] for r in again)  # it plays again
    finally:
        stop(*(p for p in (coach, match) if p is not None))
    assert "Traceback" not in (coach.stderr.read() if coach else "")


def test_one_coach_shows_two_matches_and_the_json_says_what_it_saw(tmp_path, runtime):
    robots = [f"test_{uuid.uuid4().hex[:8]}" for _ in range(2)]
    matches = [start_match(tmp_path, r) for r in robots]
    out = tmp_path / "coach.json"
    try:
        for r in robots:
            wait_advertised(r)
        time.sleep(1.0)
        r = subprocess.run(KERBEROS + ["coach", "--headless", "--duration", "5", "--json", str(out),
                                       "--command-every", "1"], capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, r.stderr
        doc = json.loads(out.read_text())["robots"]
        assert set(robots) <= set(doc)
        for name in robots:  # both show (freshness under loss is for tests/net)
            seen = doc[name]
            assert seen["views"] >= 20 and seen["joined_s"] < 2.0
            assert seen["commands_sent"] >= 3 and seen["commands_acked"] >= seen["commands_sent"] - 1
    finally:
        stop(*matches)


def test_without_the_coachs_credentials_nothing_gets_in_and_a_replayed_command_does_nothing(tmp_path, runtime):
    robot = f"test_{uuid.uuid4().hex[:8]}"
    port = free_port()
    match = start_match(tmp_path, robot, extra=("--listen", f"tcp/127.0.0.1:{port}"))
    eps = [f"tcp/127.0.0.1:{port}"]
    try:
        wait_advertised(robot)
        for user, password in ((None, None), ("coach", "not the password"), ("intruder", "x")):
            with pytest.raises(zenoh.ZError):
                session(eps, user, password, mode="client").close()
        s = session(eps, "coach", credentials.local_users().password("coach"))
        try:
            views = Views(s, robot)
            v = views.wait(lambda v: v.phase == "playing")
            cmd = s.declare_publisher(keys.key("coach_cmd", robot), reliability=zenoh.Reliability.BEST_EFFORT)

            def send(c: CoachCommand) -> bytes:
                payload = codec.encode(c)
                for _ in range(10):  # best effort: as the coach, send again until it shows
                    cmd.put(payload)
                    time.sleep(0.05)
                return payload

            stop_payload = send(CoachCommand(t_ns=1, session=42, seq=1, boot=v.boot, command="stop", our_score=0,
                                             their_score=0))
            views.wait(lambda v: v.phase == "stopped" and v.acked_seq == 1 and v.left_mps == v.right_mps == 0.0)
            send(CoachCommand(t_ns=2, session=42, seq=2, boot=v.boot, command="start", our_score=0, their_score=0))
            applied = views.wait(lambda v: v.phase == "playing" and v.acked_seq == 2).applied
            for _ in range(20):  # the old stop again, as a replay would bring it
                cmd.put(stop_payload)
                time.sleep(0.02)
            send(CoachCommand(t_ns=3, session=43, seq=1, boot=v.boot + 1, command="stop", our_score=0,
                              their_score=0))  # a command for another life of the robot
            time.sleep(1.0)
            after = views.wait(lambda v: True)
            assert after.phase == "playing" and after.applied == applied
            # the coach may not command the boards nor steer the simulator: dropped by the robot.
            # Stopped first, the keeper kicks and drives nothing itself: whatever moves now came in.
            send(CoachCommand(t_ns=4, session=42, seq=3, boot=v.boot, command="stop", our_score=0, their_score=0))
            held = views.wait(lambda v: v.phase == "stopped" and v.acked_seq == 3 and v.left_mps == v.right_mps == 0.0)
            time.sleep(0.5)
            held = views.wait(lambda v: True)
            kicks = held.kicks_fired
            for topic, msg in (("cmd_kick", KickCommand(t_ns=1, kicker="both", duration_ms=200, cause_camera="none",
                                                         cause_seq=0, cause_t_ns=0)),
                               ("cmd_drive", DriveCommand(t_ns=1, target_x_m=0.0, target_y_m=2.0, target_theta_rad=0.0,
                                                          mode="fast", max_speed_mps=1.8, cause_camera="none",
                                                          cause_seq=0, cause_t_ns=0)),
                               ("sim_clock", SimClock(t_ns=10**15))):
                for _ in range(50):
                    s.put(keys.key(topic, robot), codec.encode(msg))
            time.sleep(1.0)
            final = views.wait(lambda v: True)
            assert final.kicks_fired == kicks and final.left_mps == final.right_mps == 0.0
            assert math.hypot(final.self_x_m - held.self_x_m, final.self_y_m - held.self_y_m) < 0.05  # not driven
        finally:
            s.close()
    finally:
        stop(match)
