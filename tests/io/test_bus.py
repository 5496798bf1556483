"""Real zenoh sessions on loopback, scouting off: typed messages, bad payloads, inbox policies."""

import asyncio
import dataclasses
import json
import threading

import msgpack
import pytest
import zenoh

from kerberos.io import keys
from kerberos.io.bus import Bus, BusConfig, Inbox
from kerberos.io.bus import free_tcp_endpoint
from kerberos.world.messages import CoachCommand, PanCommand, PanState
from tests.support.messages import NO_CAUSE, drive, health
from tests.support.messages import robot_view as view


def test_keys_come_from_one_table():
    assert keys.key("frame", "k1", camera="left") == "kerberos/k1/camera/left/frame"
    assert keys.subscription("frame", "k1") == "kerberos/k1/camera/*/frame"
    with pytest.raises(ValueError):
        keys.key("frame", "k1", camera="Left/x")


def test_sensor_inbox_keeps_newest_command_inbox_keeps_order():
    async def go():
        inbox = Inbox()
        sensor, cmd = keys.TOPICS["pan_state"], keys.TOPICS["cmd_drive"]
        for i in range(sensor.depth + 3):
            inbox.push(sensor, "k", PanState(t_ns=i, angle_rad=0.0, rate_radps=0.0, target_rad=0.0, commanded_rad=0.0, moving=False, homing=False))
        for i in range(cmd.depth + 2):
            inbox.push(cmd, "c", drive(t_ns=i))
        got = [await inbox.get() for _ in range(len(inbox))]
        pans = [m.t_ns for t, _, m in got if t == "pan_state"]
        cmds = [m.t_ns for t, _, m in got if t == "cmd_drive"]
        assert pans == list(range(3, sensor.depth + 3))  # oldest dropped
        assert cmds == list(range(cmd.depth))  # newest refused, order kept
        assert inbox.counters.dropped_overflow == 3 + 2
    asyncio.run(go())


def _pair():
    ep = free_tcp_endpoint()
    return BusConfig(robot="t1", listen=(ep,)), BusConfig(robot="t1", connect=(ep,))


@pytest.mark.asyncio
async def test_two_sessions_exchange_typed_messages_and_drop_bad_payloads():
    a_cfg, b_cfg = _pair()
    async with Bus(a_cfg) as a, Bus(b_cfg) as b:
        inbox = Inbox()
        b.subscribe("cmd_pan", inbox)
        probe = Inbox()
        b.subscribe("health", probe)
        for _ in range(100):  # until the peers are connected and the subscriptions known
            a.publish("health", health("probe"), actor="probe")
            if len(probe):
                break
            await asyncio.sleep(0.05)
        assert len(probe)
        a.put_raw(keys.key("cmd_pan", "t1"), b"\xc1 not msgpack")
        a.put_raw(keys.key("cmd_pan", "t1"), msgpack.packb({"t_ns": 1, "target_rad": "left"}))
        a.publish("cmd_pan", PanCommand(t_ns=7, target_rad=-1.2, **NO_CAUSE))
        topic, key, msg = await asyncio.wait_for(inbox.get(), 5)
        assert (topic, key, msg) == ("cmd_pan", "kerberos/t1/cmd/pan", PanCommand(t_ns=7, target_rad=-1.2, **NO_CAUSE))
        for _ in range(50):  # raw puts travel at a lower priority than the publisher's
            if inbox.counters.dropped_bad == 2:
                break
            await asyncio.sleep(0.05)
        assert inbox.counters.dropped_bad == 2 and b.counters.dropped_bad == 2
        assert len(inbox) == 0  # nothing bad reached the inbox


async def _until_heard(sender: Bus, inbox: Inbox) -> bool:
    for _ in range(100):
        sender.publish("health", health("probe"), actor="probe")
        if len(inbox):
            return True
        await asyncio.sleep(0.05)
    return False


@pytest.mark.asyncio
async def test_a_session_started_over_is_heard_and_hears_again_with_every_declaration_renewed():
    a_cfg, b_cfg = _pair()
    async with Bus(a_cfg) as a, Bus(b_cfg) as b:
        heard_by_b, heard_by_a = Inbox(), Inbox()
        b.subscribe("health", heard_by_b)
        a.subscribe("health", heard_by_a, actor="back")
        assert await _until_heard(a, heard_by_b)
        old = b.session
        b.start_over()
        assert b.session is not old
        heard_by_b.clear()
        assert await _until_heard(a, heard_by_b)  # its subscription was declared on the new session
        for _ in range(100):  # and what it publishes reaches the other side
            b.publish("health", health("back"), actor="back")
            if len(heard_by_a):
                break
            await asyncio.sleep(0.05)
        assert len(heard_by_a)
        assert b.start_overs == 1


@pytest.mark.asyncio
async def test_a_coach_starting_over_keeps_hearing_on_its_old_session_until_the_new_one_hears():
    a_cfg, b_cfg = _pair()
    b_cfg = dataclasses.replace(b_cfg, start_over_if_unheard=True)  # a coach's bus
    async with Bus(a_cfg) as a, Bus(b_cfg) as b:
        views = Inbox()
        b.subscribe("coach_view", views)  # what only a robot publishes: heard from a peer
        for _ in range(100):
            a.publish("coach_view", view(seq=1))
            if len(views):
                break
            await asyncio.sleep(0.05)
        assert len(views)
        old = b.session
        b.start_over()
        assert b._retiring is not None and b._retiring[0] is old  # kept, still delivering
        seq = 1
        for _ in range(100):
            seq += 1
            a.publish("coach_view", view(seq=seq))
            await asyncio.sleep(0.05)
            if b._retiring is None:
                break
        assert b._retiring is None  # the new session heard the robot: the old one closed
        views.clear()
        a.publish("coach_view", view(seq=seq + 1))
        topic, _, msg = await asyncio.wait_for(views.get(), 5)
        assert msg.seq == seq + 1


@pytest.mark.asyncio
async def test_a_session_kept_from_a_start_over_is_closed_off_the_loop_and_its_error_does_not_escape():
    """Seen: closing a coach's old session under loss took 10 s, then raised, out of a loop
    callback (the coach's loop stood still meanwhile)."""
    a_cfg, b_cfg = _pair()
    started, release = threading.Event(), threading.Event()

    class SlowToClose:
        def close(self) -> None:
            started.set()
            release.wait(10)
            raise zenoh.ZError("close operation timed out!")

    async with Bus(b_cfg) as b:
        b._retiring = (SlowToClose(), [])
        b._retire()  # returns while the close still waits
        assert b._retiring is None and started.wait(10) and not release.is_set()
        release.set()
    assert not b._closers  # the bus's close joined it, and its error stayed inside


@pytest.mark.asyncio
async def test_a_coach_joining_keeps_the_first_of_its_racing_sessions_to_hear_a_robot():
    a_cfg, b_cfg = _pair()
    b_cfg = dataclasses.replace(b_cfg, start_over_if_unheard=True, join_race=3)  # a coach's bus
    async with Bus(a_cfg) as a, Bus(b_cfg) as b:
        assert len(b._spares) == 2
        first = b.session
        views, back = Inbox(), Inbox()
        b.subscribe("coach_view", views)  # what only a robot publishes: heard from a peer
        a.subscribe("coach_cmd", back)
        b.declare_alive("coordinator")
        # the first session deaf (the robot never learns of its subscription): a spare must win
        next(s for s in b._subs if s.from_peers).undeclare()
        seq = 0
        for _ in range(100):
            seq += 1
            a.publish("coach_view", view(seq=seq))
            await asyncio.sleep(0.05)
            if b.joined_by_spare:
                break
        assert b.joined_by_spare == 1 and not b._spares and b.session is not first
        views.clear()
        adopted, got = seq, []
        for _ in range(100):  # heard on the winner's subscription (best effort: one may be lost)
            seq += 1
            a.publish("coach_view", view(seq=seq))
            await asyncio.sleep(0.05)
            while len(views):
                got.append((await views.get())[2].seq)
            if got and max(got) > adopted:
                break
        assert got and max(got) > adopted
        for _ in range(100):  # and what the coach publishes goes out on the winner
            b.publish("coach_cmd", CoachCommand(t_ns=1, session=42, seq=1, boot=3, command="stop", our_score=0, their_score=0),
                      robot="t1")
            await asyncio.sleep(0.05)
            if len(back):
                break
        assert len(back)


@pytest.mark.asyncio
async def test_a_racing_join_won_by_the_first_session_closes_the_others():
    a_cfg, b_cfg = _pair()
    b_cfg = dataclasses.replace(b_cfg, start_over_if_unheard=True, join_race=2)
    async with Bus(a_cfg) as a, Bus(b_cfg) as b:
        first = b.session
        views = Inbox()
        b.subscribe("coach_view", views)
        for sp in b._spares:  # the spares deaf: the first session must win
            for z in sp.zsubs.values():
                z.undeclare()
            sp.zsubs.clear()
        for seq in range(1, 101):
            a.publish("coach_view", view(seq=seq))
            await asyncio.sleep(0.05)
            if not b._spares:
                break
        assert not b._spares and b.session is first and b.joined_by_spare == 0
        assert len(views)


def test_a_join_race_of_more_sessions_than_a_coach_needs_is_refused():
    with pytest.raises(ValueError, match="bus.join_race"):
        BusConfig(join_race=0)
    with pytest.raises(ValueError, match="bus.join_race"):
        BusConfig(join_race=9)


@pytest.mark.asyncio
async def test_publishing_the_wrong_type_is_our_bug():
    a_cfg, _ = _pair()
    async with Bus(a_cfg) as a:
        with pytest.raises(TypeError):
            a.publish("cmd_pan", PanState(t_ns=1, angle_rad=0, rate_radps=0, target_rad=0, commanded_rad=0, moving=True, homing=False))


def test_endpoint_syntax_is_checked():
    with pytest.raises(ValueError, match="endpoint"):
        BusConfig(listen=("127.0.0.1:7447",))


def test_a_session_may_connect_to_the_udp_sides_alone():
    """Every plain TCP endpoint gets its UDP companion; ``connect_udp_only`` keeps the UDP side
    alone on the connecting side (a listener still listens on both)."""
    cfg = BusConfig(listen=("tcp/10.0.0.1:7447",), connect=("tcp/10.0.0.2:7447", "udp/10.0.0.3:7447"))
    z = cfg.zenoh_config()
    assert json.loads(z.get_json("listen/endpoints")) == ["tcp/10.0.0.1:7447", "udp/10.0.0.1:7447"]
    assert json.loads(z.get_json("connect/endpoints")) == ["tcp/10.0.0.2:7447?rel=1", "udp/10.0.0.2:7447?rel=0",
                                                           "udp/10.0.0.3:7447"]
    z = dataclasses.replace(cfg, connect_udp_only=True).zenoh_config()
    assert json.loads(z.get_json("listen/endpoints")) == ["tcp/10.0.0.1:7447", "udp/10.0.0.1:7447"]
    assert json.loads(z.get_json("connect/endpoints")) == ["udp/10.0.0.2:7447", "udp/10.0.0.3:7447"]
    with pytest.raises(ValueError, match="bus.connect_udp_only"):
        BusConfig(connect_udp_only=True, udp_companions=False)


def test_links_send_keep_alives_often_enough_to_outlive_loss():
    """A UDP link that carries little else lives on keep-alives: zenoh's 4 a lease let it die
    under 30 % loss (docs/network.md); the bus asks for 12, and refuses none at all."""
    z = BusConfig().zenoh_config()
    assert int(z.get_json("transport/link/tx/keep_alive")) == 12
    assert int(z.get_json("transport/link/tx/lease")) == 3000
    with pytest.raises(ValueError, match="keep_alives_per_lease"):
        BusConfig(keep_alives_per_lease=0)
