"""deploy/: the robot's, the router's and the coach's configs, and a team that meets through
the router they describe (real sessions: `kerberos router`, a realtime match, `kerberos coach`).
"""

import json
import subprocess
import time
from pathlib import Path

import pytest
import zenoh

from kerberos import config as config_mod
from kerberos.errors import ConfigError
from tests.support.coachclient import KERBEROS, session, stop
from tests.support.ports import free_port
from tests.support.procs import wait_exit

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"
USERS = "/etc/kerberos/users.txt"


def load(name: str, text: str | None = None):
    return config_mod.load(text if text is not None else (DEPLOY / name).read_text())


def test_every_deploy_config_loads_and_the_robot_and_router_authenticate():
    robot, router, coach = load("robot.toml"), load("router.toml"), load("coach.toml")
    load("sim.toml")
    for cfg in (robot, router):
        assert cfg.bus.users_file == USERS and cfg.bus.acl and cfg.bus.listen
    assert (robot.bus.user, robot.bus.password_file) == ("robot", USERS)
    assert coach.bus.user == "coach" and coach.bus.password_file and not coach.bus.password
    assert coach.bus.connect and not coach.bus.listen


def test_credentials_are_examples_only():
    lines = [ln for ln in (DEPLOY / "users.txt.example").read_text().splitlines() if ln and not ln.startswith("#")]
    assert sorted(ln.split(":")[0] for ln in lines) == ["coach", "robot"]
    assert all("CHANGE-ME" in ln.split(":", 1)[1] for ln in lines)
    tracked = subprocess.run(["git", "ls-files", "deploy"], cwd=DEPLOY.parent, capture_output=True, text=True,
                             check=True).stdout.split()
    assert not [f for f in tracked if f.endswith(("users.txt", ".password"))]


def test_a_robot_joined_to_a_router_refuses_access_rules_of_its_own():
    text = (DEPLOY / "robot.toml").read_text().replace('listen = ["tcp/0.0.0.0:7447"]',
                                                       'connect = ["tcp/10.0.0.1:7447"]')
    with pytest.raises(ConfigError, match="bus.acl with bus.connect"):
        load("robot.toml", text)
    load("robot.toml", text.replace("acl = true", "acl = false"))


def _coach(tmp_path: Path, endpoint: str, users: Path, name: str, duration_s: float = 4.0,
           command_every_s: float = 0.5) -> tuple[dict, float]:
    out = tmp_path / f"{name}.json"
    started = time.monotonic()
    p = subprocess.run(KERBEROS + ["coach", "--headless", "--duration", str(duration_s), "--command-every",
                                   str(command_every_s), "--json", str(out), "--connect", endpoint, "--user", "coach",
                                   "--password-file", str(users)],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    return json.loads(out.read_text())["robots"], started


def test_robots_and_a_late_coach_meet_through_the_router(tmp_path, monkeypatch):
    monkeypatch.setenv("KERBEROS_RUNTIME_DIR", str(tmp_path / "run"))
    users = tmp_path / "users.txt"
    users.write_text("robot:robot-secret\ncoach:coach-secret\n")
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router_cfg = tmp_path / "router.toml"
    router_cfg.write_text((DEPLOY / "router.toml").read_text().replace(USERS, str(users))
                          .replace("tcp/0.0.0.0:7447", endpoint))
    robot_cfg = tmp_path / "robot.toml"
    robot_cfg.write_text(f'[bus]\nrobot = "team_a"\nconnect = ["{endpoint}"]\nuser = "robot"\n'
                         f'password_file = "{users}"\nusers_file = "{users}"\n')
    router = subprocess.Popen(KERBEROS + ["router", "--config", str(router_cfg)], stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True)
    match = None
    try:
        assert "listening on" in router.stderr.readline()
        with pytest.raises(zenoh.ZError):  # no credentials, no session
            session([endpoint], user=None).close()
        match = subprocess.Popen(KERBEROS + ["sim", "--clock", "realtime", "--shots", "40", "--quiet", "--config",
                                             str(robot_cfg)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                 text=True)
        # the match is under way when the coach comes: a first coach waits until it hears the robot
        # (on a loaded machine the match's start, its colour calibration and stack, took over 10 s)
        up, t0 = {}, time.monotonic()
        while "team_a" not in up and time.monotonic() - t0 < 60.0:
            assert match.poll() is None, match.stderr.read()
            up, _ = _coach(tmp_path, endpoint, users, "warm-up", duration_s=2.0, command_every_s=0.0)
        assert "team_a" in up, "the match was not heard through the router within 60 s"
        print(f"the match was heard through the router {time.monotonic() - t0:.1f} s after it started")
        for name in ("late", "restarted"):
            robots, started = _coach(tmp_path, endpoint, users, name)
            assert match.poll() is None, match.stderr.read()
            r = robots["team_a"]
            first_s = r["views_t_age"][0][0] - started
            print(f"coach ({name}) through the router: first view {first_s:.2f} s after its process started, "
                  f"{r['joined_s']:.2f} s after its session; {r['view_rate_hz']} views/s, "
                  f"commands {r['commands_acked']}/{r['commands_sent']} acknowledged")
            # at once: the robot's state is there as soon as the coach's session is (its process
            # start, Python and its imports, is not the link's)
            assert r["joined_s"] <= 1.0 and first_s <= 10.0 and r["view_rate_hz"] >= 10
            assert r["commands_sent"] >= 3 and r["commands_acked"] == r["commands_sent"]
    finally:
        stop(*(p for p in (match, router) if p is not None))
    assert wait_exit(router, 5) == 0
