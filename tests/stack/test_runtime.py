"""Supervision on real zenoh sessions and ptys: restarts, refusals, missing and lost devices."""

import asyncio
import os
import uuid

import numpy as np
import pytest

from kerberos import config
from kerberos.actors.base import Actor
from kerberos.io import keys
from kerberos.io.bus import Bus
from kerberos.io.clock import LockstepClock, MonotonicClock
from kerberos.io.frames import FrameRing, ring_name
from kerberos.sim.boards import WheelBoard, open_pty_pair
from kerberos.sim.keeper import SimKeeper
from kerberos.stack import registry
from kerberos.stack.runtime import RestartLimitExceeded, Supervisor
from kerberos.world.messages import FrameRef
from tests.support.messages import drive

TIMEOUT_S = 10.0


def robot() -> str:
    return f"test_{uuid.uuid4().hex[:8]}"


async def until(cond, timeout_s: float = TIMEOUT_S, what: str = "") -> None:
    for _ in range(int(timeout_s / 0.01)):
        if cond():
            return
        await asyncio.sleep(0.01)
    raise AssertionError(f"timed out waiting for {what or cond}")


class Crashy(Actor):
    """Takes drive commands and does nothing with them, but raises on one with y = 13 m (a bug)."""

    name = "crashy"
    consumes = (("cmd_drive", {}),)
    produces = ()
    made = 0

    def __init__(self, cfg) -> None:
        super().__init__(cfg)
        Crashy.made += 1

    async def on_message(self, topic, msg, now_ns):
        if msg.target_y_m == 13.0:
            raise ZeroDivisionError("a bug")
        return []


def supervisor(bus, cls, cfg, clock=None):
    return Supervisor(registry.ActorSpec(cls.name, cls, "launch"), cfg, bus, clock or MonotonicClock())


@pytest.mark.asyncio
async def test_an_actor_that_raises_is_restarted_while_the_others_keep_running():
    cfg = config.load(None, {"bus.robot": robot()})
    Crashy.made = 0
    async with Bus(cfg.bus) as bus:
        crashy, other = supervisor(bus, Crashy, cfg), supervisor(bus, Crashy, cfg)
        other.name = "other"
        tasks = [asyncio.create_task(s.run()) for s in (crashy, other)]
        try:
            await until(lambda: crashy.state == other.state == "running", what="both running")
            crashy.inbox.push(_topic("cmd_drive"), "k", drive(y_m=13.0))
            await until(lambda: crashy.restarts == 1 and crashy.state == "running", what="restart")
            assert Crashy.made == 3  # two first actors, one rebuilt after the crash
            assert crashy.last_error == "ZeroDivisionError: a bug"
            assert other.restarts == 0 and other.state == "running"
            crashy.inbox.push(_topic("cmd_drive"), "k", drive(y_m=1.0))  # the new actor works
            await until(lambda: crashy.stats.handled >= 1, what="handled after restart")
            health = crashy.health()
            assert (health.restarts, health.state, health.last_error) == (1, "running", "ZeroDivisionError: a bug")
        finally:
            for t in tasks:
                t.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)


@pytest.mark.asyncio
async def test_past_the_restart_limit_the_supervisor_gives_up():
    cfg = config.load(None, {"bus.robot": robot(), "launch.restart_limit": 2})
    async with Bus(cfg.bus) as bus:
        s = supervisor(bus, Crashy, cfg)
        task = asyncio.create_task(s.run())
        await until(lambda: s.state == "running")
        for _ in range(3):
            restarts = s.restarts
            s.inbox.push(_topic("cmd_drive"), "k", drive(y_m=13.0))
            await until(lambda: s.restarts > restarts or task.done())
            if not task.done():
                await until(lambda: s.state == "running" or task.done())
        with pytest.raises(RestartLimitExceeded, match="crashy crashed 3 times"):
            await asyncio.wait_for(task, TIMEOUT_S)


@pytest.mark.asyncio
async def test_a_frame_ref_that_breaks_the_locators_ring_is_refused_not_raised():
    cfg = config.load(None, {"bus.robot": robot()})
    ring = FrameRing.create(ring_name(cfg.bus.robot, "fisheye"), 400, 400, 3, n_slots=4)
    try:
        ring.write(np.zeros(ring.shape, np.uint8), 1_000)
        async with Bus(cfg.bus) as bus:
            s = Supervisor(registry.spec("fisheye_locator"), cfg, bus, LockstepClock(2_000))
            task = asyncio.create_task(s.run())
            try:
                await until(lambda: s.state == "running")
                bad = [FrameRef(camera="fisheye", seq=1, slot=3, t_ns=1_000, width_px=400, height_px=400),
                       FrameRef(camera="fisheye", seq=1, slot=0, t_ns=1_000, width_px=320, height_px=240),
                       FrameRef(camera="fisheye", seq=1, slot=0, t_ns=60_000_000_000, width_px=400, height_px=400)]
                for n, ref in enumerate(bad, 1):  # one at a time: the sensor inbox keeps only the newest
                    s.inbox.push(_topic("frame"), "kerberos/x/camera/fisheye/frame", ref)
                    await until(lambda: s.stats.refused == n, what=f"refusal {n}")
                good = FrameRef(camera="fisheye", seq=1, slot=0, t_ns=1_000, width_px=400, height_px=400)
                s.inbox.push(_topic("frame"), "kerberos/x/camera/fisheye/frame", good)
                await until(lambda: s.stats.handled == 1, what="the good frame handled")
                assert s.restarts == 0 and s.state == "running"
            finally:
                task.cancel()
                await asyncio.gather(task, return_exceptions=True)
    finally:
        ring.close()


def _topic(name):
    return keys.TOPICS[name]


class _Board:
    """A simulated wheel board on a pty, reachable through a stable path (as udev gives)."""

    def __init__(self, link: str) -> None:
        self.link = link
        self.keeper = SimKeeper(t0_ns=0)
        self.board = None

    def plug(self) -> None:
        master, slave = open_pty_pair()
        self.board = WheelBoard(master, self.keeper, lambda: self.keeper.t_ns)
        self.board.start()
        tmp = f"{self.link}.new"
        os.symlink(slave, tmp)
        os.replace(tmp, self.link)

    def unplug(self) -> None:
        os.unlink(self.link)
        self.board.close()


@pytest.mark.asyncio
async def test_a_missing_board_is_waited_for_and_a_port_that_vanishes_and_returns_is_reconnected(tmp_path):
    port = str(tmp_path / "kerberos-wheel")
    cfg = config.load(None, {"bus.robot": robot(), "devices.wheel_port": port, "launch.clock": "realtime"})
    board = _Board(port)
    async with Bus(cfg.bus) as bus:
        s = Supervisor(registry.spec("drive"), cfg, bus, MonotonicClock())
        task = asyncio.create_task(s.run())
        try:
            await until(lambda: s.state == "waiting_device", what="waiting for the missing board")
            assert port in s.health().device
            board.plug()
            await until(lambda: s.state == "running", what="the board found once it is there")
            await until(lambda: board.board.rx_counts[0x10] > 5, what="the drive ticking on the board")
            board.unplug()
            await until(lambda: s.state == "waiting_device", what="the lost port noticed")
            assert s.device_losses == 1 and s.restarts == 0
            board.plug()
            await until(lambda: s.state == "running", what="reconnected")
            await until(lambda: board.board.rx_counts[0x10] > 5, what="the drive ticking on the new board")
            assert s.restarts == 0  # a lost device is not a crash
        finally:
            task.cancel()
            await asyncio.gather(task, return_exceptions=True)
            if board.board is not None:
                board.board.close()
