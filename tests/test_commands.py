"""Every command behaves: a stop signal ends it quietly, leaving nothing; a user's error is one line, exit 2."""

import os
import signal
import socket
import subprocess
import sys
import time
import uuid

import pytest

from kerberos.stack.registry import ACTOR_NAMES
from tests.support.ports import free_port
from tests.support.procs import children, shm_entries, wait_exit

KERBEROS = [sys.executable, "-m", "kerberos"]
# Commands stop within a second (docs/daemon.md has the figures); the tests allow more so that
# a machine busy with other work cannot fail them: what they hold is that the stop is clean.
STOP_BOUND_S = 3.0


def robot_config(tmp_path, extra: str = "") -> tuple[str, str]:
    robot = f"test_{uuid.uuid4().hex[:8]}"
    tmp_path.mkdir(exist_ok=True)
    path = tmp_path / "k.toml"
    path.write_text(f'[bus]\nrobot = "{robot}"\n{extra}')
    return robot, str(path)


def run(args, timeout=60, **kw):
    return subprocess.run(KERBEROS + args, capture_output=True, text=True, timeout=timeout, **kw)


def test_sigterm_to_a_match_with_one_process_per_actor_leaves_no_process_and_nothing_in_shm(tmp_path):
    robot, cfg = robot_config(tmp_path)
    before_tmp = set(os.listdir("/tmp"))
    p = subprocess.Popen(KERBEROS + ["sim", "--processes", "--shots", "20", "--quiet", "--config", cfg],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while len(children(p.pid)) < len(ACTOR_NAMES) or len(shm_entries(robot)) < 6:  # the match is under way
        assert p.poll() is None and time.monotonic() < deadline, p.stderr.read()
        time.sleep(0.05)
    time.sleep(1.0)
    kids = list(children(p.pid).values())
    t0 = time.monotonic()
    p.send_signal(signal.SIGTERM)
    code = wait_exit(p, 10.0)
    took = time.monotonic() - t0
    assert code == 0 and took <= STOP_BOUND_S, (code, took)
    print(f"SIGTERM to kerberos sim --processes: stopped in {took:.2f} s")
    assert "Traceback" not in p.stderr.read()
    assert not [k for k in kids if os.path.exists(f"/proc/{k}")]
    assert shm_entries(robot) == []
    assert not [n for n in set(os.listdir("/tmp")) - before_tmp if "kerberos" in n]


@pytest.mark.parametrize("argv", [["sim", "--shots", "5", "--quiet"], ["sim", "--processes", "--quiet"],
                                  ["run"], ["watch", "--connect", "tcp/127.0.0.1:9"]], ids=lambda a: " ".join(a))
def test_ctrl_c_stops_a_command_quietly(tmp_path, argv):
    robot, cfg = robot_config(tmp_path, '[devices]\ncamera_left = "v4l2:/dev/nocamera"\n' if argv == ["run"] else "")
    p = subprocess.Popen(KERBEROS + argv + ["--config", cfg], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    time.sleep(4.0)
    assert p.poll() is None, p.stderr.read()
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    code = wait_exit(p, 10.0)
    took = time.monotonic() - t0
    err = p.stderr.read()
    assert code == 0 and took <= STOP_BOUND_S, (code, took, err[-2000:])
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert "never awaited" not in err, err  # a lockstep wait cut short leaves no coroutine behind
    assert shm_entries(robot) == []


# a Ctrl-C that lands while the command's own modules load: a finder that sends it when the
# named module is imported (after the early handlers are in: kerberos.errors comes after them)
_STOP_DURING_IMPORT = """
import importlib.abc, os, signal, sys
class Stop(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name == "kerberos.errors":
            os.kill(os.getpid(), signal.SIGINT)
        return None
sys.meta_path.insert(0, Stop())
"""


@pytest.mark.parametrize("entry", ["python -m kerberos", "the kerberos script"])
def test_ctrl_c_while_the_command_loads_is_a_quiet_stop(entry):
    """As an actor process just spawned by ``sim --processes`` met it in a CI run: the stop came
    during ``from kerberos.cli import main``, before main() could catch it (a traceback then)."""
    run = ("import runpy; runpy.run_module('kerberos', run_name='__main__', alter_sys=True)"
           if entry == "python -m kerberos" else "from kerberos.cli import main; raise SystemExit(main())")
    p = subprocess.run([sys.executable, "-c", _STOP_DURING_IMPORT + run, "--help"], capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 0 and p.stdout == "", (p.returncode, p.stdout[-500:])
    assert "Traceback" not in p.stderr and "KeyboardInterrupt" not in p.stderr, p.stderr


# a Ctrl-C that lands while a message dataclass is being built: Python 3.11 wraps what a
# descriptor's __set_name__ raises in a RuntimeError ("Error calling __set_name__"), as a CI run
# met it in an actor process of `sim --processes` importing kerberos.world.messages
_STOP_IN_SET_NAME = """
import dataclasses, os, signal, time
_set_name = dataclasses.Field.__set_name__
def set_name(self, owner, name):
    if owner.__module__ == "kerberos.world.messages" and owner.__name__ == "WorldState":
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.01)  # the handler runs here, inside __set_name__
    return _set_name(self, owner, name)
dataclasses.Field.__set_name__ = set_name
"""


def test_ctrl_c_while_an_actor_builds_its_messages_is_a_quiet_stop():
    run = "import runpy; runpy.run_module('kerberos', run_name='__main__', alter_sys=True)"
    p = subprocess.run([sys.executable, "-c", _STOP_IN_SET_NAME + run, "actor", "planner", "--parent-pid",
                        str(os.getpid())], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and p.stdout == "", (p.returncode, p.stdout[-500:], p.stderr[-2000:])
    assert "Traceback" not in p.stderr and "KeyboardInterrupt" not in p.stderr, p.stderr


def _busy_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen()
    return s


@pytest.mark.parametrize("argv, words", [
    (["sim", "--shots", "0"], "--shots: must be at least 1"),
    (["sim", "--config", "/nonexistent/kerberos.toml"], "config file /nonexistent/kerberos.toml"),
    (["sim", "--scenario", "/nonexistent/shots.json"], "scenario /nonexistent/shots.json"),
    (["sim", "--connect", "xyz/127.0.0.1:7447"], "'xyz/127.0.0.1:7447' is not a zenoh endpoint"),
    (["run", "--listen", "tcp/127.0.0.1:PORT"], "cannot listen on tcp/127.0.0.1:PORT: address already in use"),
    (["sim", "--listen", "tcp/127.0.0.1:PORT", "--quiet"], "cannot listen on tcp/127.0.0.1:PORT"),
    (["run", "--config", "CAMERA_FILE"], "no such file /nonexistent/match.avi"),
    (["watch", "--robot", "Not-A-Name"], "robot"),
    (["watch", "--robot", "nobody_here"], "no local match of robot 'nobody_here'"),
    (["coach", "--http", "localhost", "--connect", "tcp/127.0.0.1:9"], "web address 'localhost'"),
    (["coach", "--http", "localhost"], "web address 'localhost'"),  # named before the local matches are looked for
    (["bench", "predict", "--pre-kick-s", "-1"], "--pre-kick-s: must be between 0 and 60 s"),
])
def test_an_error_a_user_can_cause_is_one_line_and_exit_2(tmp_path, argv, words):
    busy = _busy_port()
    port = str(busy.getsockname()[1])
    _, camera = robot_config(tmp_path, '[devices]\ncamera_left = "file:/nonexistent/match.avi"\n')
    argv = [a.replace("PORT", port).replace("CAMERA_FILE", camera) for a in argv]
    if "--config" not in argv and argv[0] != "watch":  # a robot of its own: nothing of another run is touched
        argv += ["--config", robot_config(tmp_path / "own")[1]]
    try:
        r = run(argv)
    finally:
        busy.close()
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2, r.stderr
    assert len(lines) == 1 and words.replace("PORT", port) in lines[0], r.stderr
    assert lines[0].startswith("kerberos: ")


def test_watch_ends_when_the_match_does(tmp_path):
    robot, cfg = robot_config(tmp_path)
    ep = f"tcp/127.0.0.1:{free_port()}"
    sim = subprocess.Popen(KERBEROS + ["sim", "--shots", "1", "--quiet", "--config", cfg, "--listen", ep],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    watch = subprocess.Popen(KERBEROS + ["watch", "--robot", robot, "--connect", ep, "--topics", "decision"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert wait_exit(sim, 120) == 0, sim.stderr.read()
        assert wait_exit(watch, 10) == 0
        out, err = watch.communicate()
        assert out.count('"topic": "decision"') > 10  # it saw the match ...
        assert f"robot '{robot}' stopped" in err  # ... and knew when it was over
    finally:
        for p in (sim, watch):
            if p.poll() is None:
                p.kill()


@pytest.mark.parametrize("argv, words", [
    (["bench", "predict", "--json", "AFILE/figures.json"], "--json AFILE/figures.json: AFILE is not a folder"),
    (["bench", "predict", "--json", "TMP"], "--json TMP: is a folder, not a file"),
    (["bench", "saves", "--shots", "1", "--png", "AFILE"], "--png AFILE: is a file, not a folder"),
    (["calibrate", "colors", "--yolo", "TMP", "--out", "AFILE/t.npz"], "--out AFILE/t.npz: AFILE is not a folder"),
    (["bench", "vision", "--real", "TMP", "--table", "AFILE", "--no-speed"], "colour table AFILE: not an .npz archive"),
    (["sim", "--shots", "1", "--report", "AFILE/field.png"], "--report AFILE/field.png: AFILE is not a folder"),
])
def test_an_output_that_cannot_be_written_is_refused_before_any_work(tmp_path, argv, words):
    afile = tmp_path / "afile"
    afile.write_text("a file, where a folder or an .npz archive is wanted\n")
    subst = {"AFILE": str(afile), "TMP": str(tmp_path)}

    def fill(text):
        for k, v in subst.items():
            text = text.replace(k, v)
        return text

    r = run([fill(a) for a in argv])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2, r.stderr
    assert len(lines) == 1 and lines[0] == "kerberos: " + fill(words), r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]  # nothing made, nothing written
