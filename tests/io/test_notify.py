"""The sd_notify client against a real datagram socket, by path and in the abstract namespace."""

import os
import socket
import threading

import pytest

from kerberos.io.notify import NOTIFY_ENV, STATUS_MAX_BYTES, Notifier, without_notify_env
from tests.support.notify import FakeNotifySocket


@pytest.fixture(params=["path", "abstract"])
def fake(request, tmp_path):
    with FakeNotifySocket(tmp_path if request.param == "path" else None) as f:
        yield f


def test_ready_watchdog_status_stopping_arrive_in_order(fake):
    with Notifier.from_environ(fake.environ()) as n:
        assert n.enabled
        assert n.ready()
        assert n.watchdog()
        assert n.status("7/10 actors up; drive: no reply")
        assert n.stopping()
        fake.wait_for("STOPPING")
    got = [m.fields for m in fake.messages]
    assert got == [{"READY": "1"}, {"WATCHDOG": "1"}, {"STATUS": "7/10 actors up; drive: no reply"},
                   {"STOPPING": "1"}]
    assert {m.pid for m in fake.messages} == {os.getpid()}
    assert n.sent == 4 and n.send_errors == 0


def test_ready_and_stopping_may_carry_a_status(fake):
    with Notifier.from_environ(fake.environ()) as n:
        n.ready("all actors up")
        n.stopping("SIGTERM")
        fake.wait_for("STOPPING")
    assert [m.fields for m in fake.messages] == [{"READY": "1", "STATUS": "all actors up"},
                                                 {"STOPPING": "1", "STATUS": "SIGTERM"}]


def test_status_is_one_bounded_line(fake):
    with Notifier.from_environ(fake.environ()) as n:
        n.status("camera_left: gone\nREADY=1")  # a newline would start a new assignment
        n.status("x" * 5000)
        msgs = fake.wait_for_count("STATUS", 2)
    assert msgs[0].fields == {"STATUS": "camera_left: gone READY=1"}
    assert len(msgs[1].fields["STATUS"]) == STATUS_MAX_BYTES


def test_receive_times_are_monotonic(fake):
    with Notifier.from_environ(fake.environ()) as n:
        for _ in range(3):
            n.watchdog()
        pings = fake.wait_for_count("WATCHDOG", 3)
    t = [m.t_s for m in pings]
    assert t == sorted(t) and t == fake.times("WATCHDOG")
    assert fake.wait_for("WATCHDOG", after_s=t[0]) is pings[1]


def test_without_notify_socket_everything_is_a_no_op():
    n = Notifier.from_environ({"WATCHDOG_USEC": "3000000"})
    assert not n.enabled
    assert n.watchdog_period_s() is None
    assert not n.ready() and not n.watchdog() and not n.status("x") and not n.stopping()
    assert n.sent == 0 and n.send_errors == 0


def test_send_errors_are_counted_not_raised(tmp_path):
    gone = tmp_path / "nobody-listens"
    n = Notifier(str(gone))
    assert not n.ready()
    assert not n.watchdog()
    assert n.send_errors == 2 and n.sent == 0
    assert "FileNotFoundError" in n.last_error or "ConnectionRefusedError" in n.last_error


def test_a_full_queue_does_not_block(tmp_path):
    with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM) as listener:  # bound, never read
        listener.bind(str(tmp_path / "s"))
        n = Notifier(str(tmp_path / "s"))
        for _ in range(10_000):
            if not n.watchdog():
                break
        assert n.send_errors == 1 and "BlockingIOError" in n.last_error
        n.close()


def test_unsupported_address_is_a_counted_error():
    n = Notifier("vsock:2:1234")
    assert n.enabled and not n.ready()
    assert n.send_errors == 1 and "unsupported NOTIFY_SOCKET" in n.last_error


@pytest.mark.parametrize("env, period", [
    ({"WATCHDOG_USEC": "3000000"}, 1.5),
    ({"WATCHDOG_USEC": "3000000", "WATCHDOG_PID": "OURS"}, 1.5),
    ({"WATCHDOG_USEC": "3000000", "WATCHDOG_PID": "1"}, None),  # another process's watchdog
    ({"WATCHDOG_USEC": "0"}, None),
    ({"WATCHDOG_USEC": "soon"}, None),
    ({"WATCHDOG_USEC": "3000000", "WATCHDOG_PID": "me"}, None),
    ({}, None),
])
def test_watchdog_period_is_half_the_timeout_and_only_ours(env, period):
    env = {k: str(os.getpid()) if v == "OURS" else v for k, v in env.items()}
    n = Notifier.from_environ({"NOTIFY_SOCKET": "/run/systemd/notify", **env})
    assert n.watchdog_period_s() == period


def test_child_environment_drops_the_notify_variables():
    env = {"PATH": "/usr/bin", "NOTIFY_SOCKET": "@x", "WATCHDOG_USEC": "1", "WATCHDOG_PID": "2"}
    assert without_notify_env(env) == {"PATH": "/usr/bin"}
    assert set(NOTIFY_ENV) <= set(env)


def test_fake_socket_reports_what_never_arrived(fake_notify):
    Notifier.from_environ(fake_notify.environ()).status("starting")
    with pytest.raises(AssertionError, match="no READY=1 .* received \\[{'STATUS': 'starting'}\\]"):
        fake_notify.wait_for("READY", "1", timeout_s=0.2)
    with pytest.raises(AssertionError, match="0 of 2 WATCHDOG"):
        fake_notify.wait_for_count("WATCHDOG", 2, timeout_s=0.1)


def test_fake_socket_notices_pings_that_should_have_stopped(fake_notify):
    n = Notifier.from_environ(fake_notify.environ())
    fake_notify.expect_none("WATCHDOG", for_s=0.05)  # silence: passes
    n.status("frozen")
    fake_notify.expect_none("WATCHDOG", for_s=0.05)  # other keys do not count
    timer = threading.Timer(0.05, n.watchdog)
    timer.start()
    with pytest.raises(AssertionError, match="WATCHDOG arrived"):
        fake_notify.expect_none("WATCHDOG", for_s=5.0)
    timer.join()


def test_fake_socket_environ_is_what_systemd_sets(fake_notify):
    env = fake_notify.environ(watchdog_sec=3.0, watchdog_pid=os.getpid())
    assert env == {"NOTIFY_SOCKET": fake_notify.address, "WATCHDOG_USEC": "3000000",
                   "WATCHDOG_PID": str(os.getpid())}
    assert Notifier.from_environ(env).watchdog_period_s() == 1.5


def test_notify_is_a_leaf_of_io():
    """Anything may call the notifier; it imports nothing of kerberos and no event loop."""
    from tests.test_layers import ROOT, imports

    bad = [n for n in imports(ROOT / "io" / "notify.py") if n.split(".")[0] in ("kerberos", "asyncio")]
    assert not bad
