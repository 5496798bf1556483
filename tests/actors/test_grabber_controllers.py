"""Actor shells on their real edges: a grabber on a frame ring, controllers on pty boards."""

import asyncio
import math
import uuid

import pytest

from kerberos import config
from kerberos.actors.controllers import DriveController, PanController
from kerberos.actors.grabber import Grabber
from kerberos.io.cameras import CameraLost
from kerberos.io.clock import LockstepClock
from kerberos.io.frames import FrameRing
from kerberos.io.devices import DeviceLost
from kerberos.io.serial_link import LOST_AFTER_TIMEOUTS, open_board
from kerberos.stack.ports import BOARD_CLIENTS
from kerberos.sim.boards import PanBoard, WheelBoard, open_pty_pair
from kerberos.sim.keeper import SimKeeper
from kerberos.world.messages import DriveCommand, PanCommand
from tests.support.messages import NO_CAUSE


class FlakyCamera:
    """Delivers frames, disappears once (unplugged), then delivers again."""

    width_px, height_px = 32, 24

    def __init__(self) -> None:
        self.calls = 0

    async def read_into(self, out):
        self.calls += 1
        await asyncio.sleep(0.001)  # a frame period
        if self.calls == 3:
            raise CameraLost("camera_left", "grabber card moved in its socket")
        out[:] = self.calls
        return self.calls * 40_000_000


@pytest.mark.asyncio
async def test_grabber_keeps_its_ring_when_the_camera_is_lost_and_reopened():
    g = Grabber(config.load(), "left")
    g.device = FlakyCamera()
    g.ring = FrameRing.create(f"test-{uuid.uuid4().hex[:8]}", 32, 24, 3, n_slots=4)
    refs = []
    try:
        with pytest.raises(CameraLost):  # the runner reopens the port and runs the source again
            await g.run_source(None, refs.extend)
        task = asyncio.create_task(g.run_source(None, refs.extend))
        while len(refs) < 4:
            await asyncio.sleep(0.002)
        task.cancel()
        await asyncio.gather(task, return_exceptions=True)
        frames = [o.msg for o in refs[:4]]
        assert [f.t_ns for f in frames] == [40e6, 80e6, 160e6, 200e6]  # nothing half-written published
        assert [f.seq for f in frames] == [1, 2, 3, 4]  # the slot begun for the lost frame was reused
        view = g.ring.read(frames[-1].seq, frames[-1].slot)
        assert view is not None and int(view.pixels[0, 0, 0]) == 5
    finally:
        g.ring.close()


class Ctx:
    def __init__(self, board):
        self.ports = {"board": board}
        self.clock = LockstepClock()

    def port(self, name):
        return self.ports[name]


async def _controller(actor_cls, board_cls, keeper, port_field, latency_ns=0):
    master, slave = open_pty_pair()
    board = board_cls(master, keeper, lambda: keeper.t_ns, latency_ns)
    board.start()
    cfg = config.load(None, {f"devices.{port_field}": slave})
    actor = actor_cls(cfg)
    client = await open_board(BOARD_CLIENTS[actor.board_kind], slave)
    await actor.start(Ctx(client))
    return actor, board


@pytest.mark.asyncio
async def test_drive_controller_turns_commands_into_wheel_speeds_and_odometry():
    keeper = SimKeeper(pose=(-4.15, 0.0, math.pi / 2), t0_ns=0)
    actor, board = await _controller(DriveController, WheelBoard, keeper, "wheel_port")
    try:
        t, outs = 0, []
        for _ in range(60):
            cmd = DriveCommand(t_ns=t, target_x_m=-4.15, target_y_m=0.5, target_theta_rad=math.pi / 2,
                               mode="fast", max_speed_mps=1.8, **NO_CAUSE)
            outs = await actor.on_message("cmd_drive", cmd, t)
            t += 20_000_000
            keeper.step(t)
        odo = outs[0].msg
        assert odo.y_m == pytest.approx(keeper.pose()[1], abs=0.03) and odo.y_m == pytest.approx(0.5, abs=0.05)
        assert actor.stats.errors == 0
    finally:
        await actor.stop()
        await actor.board.close()
        board.close()
    keeper.step(t + 500_000_000)
    assert keeper.wheel_speeds_mps() == (0.0, 0.0)  # stop() left the wheels commanded to 0


@pytest.mark.asyncio
async def test_pan_controller_reports_the_head_and_the_commanded_target():
    keeper = SimKeeper(t0_ns=0)
    actor, board = await _controller(PanController, PanBoard, keeper, "pan_port")
    r = actor.cfg.robot
    try:
        out = await actor.on_message("cmd_pan", PanCommand(t_ns=0, target_rad=r.pan_home_rad + 0.5, **NO_CAUSE), 0)
        for k in range(1, 40):
            keeper.step(k * 10_000_000)
        out = await actor.on_message("cmd_pan", PanCommand(t_ns=0, target_rad=r.pan_home_rad + 0.5, **NO_CAUSE), 400_000_000)
        state = out[0].msg
        assert state.angle_rad == pytest.approx(r.pan_home_rad + 0.5, abs=r.pan_rad_per_step())
        assert state.commanded_rad == pytest.approx(r.pan_home_rad + 0.5, abs=r.pan_rad_per_step())
        assert not state.moving and not state.homing
    finally:
        await actor.stop()
        await actor.board.close()
        board.close()


@pytest.mark.asyncio
async def test_pan_controller_measures_the_boards_latency_from_its_replies():
    keeper = SimKeeper(t0_ns=0)
    actor, board = await _controller(PanController, PanBoard, keeper, "pan_port", latency_ns=37_000_000)
    r = actor.cfg.robot
    try:
        states = []
        for k in range(12):  # a command every 20 ms, each to a new place, as a tracking head gets them
            t = k * 20_000_000
            keeper.step(t)
            cmd = PanCommand(t_ns=t, target_rad=r.pan_home_rad + 0.02 * k, **NO_CAUSE)
            states.append((await actor.on_message("cmd_pan", cmd, t))[0].msg)
        assert states[0].latency_ms == 0.0  # nothing taken up yet: nothing known
        assert states[-1].latency_ms == pytest.approx(37.0, abs=0.01)  # the board's clock is in microseconds
        assert actor.latency.samples >= 8
    finally:
        await actor.stop()
        await actor.board.close()
        board.close()


@pytest.mark.asyncio
async def test_a_stepper_that_loses_count_is_noticed_and_the_head_re_homed():
    """Seed 7.1: the stereo camera motor "sometimes returned the wrong angle"."""
    keeper = SimKeeper(t0_ns=0)
    actor, board = await _controller(PanController, PanBoard, keeper, "pan_port")
    r = actor.cfg.robot
    target = r.pan_home_rad + 0.3
    t = 0

    async def command():
        nonlocal t
        t += 20_000_000
        keeper.step(t)
        return (await actor.on_message("cmd_pan", PanCommand(t_ns=t, target_rad=target, **NO_CAUSE), t))[0].msg

    try:
        for _ in range(30):  # the head gets there
            state = await command()
        assert not state.homing and board.offset_steps == 0
        board.miscount_rate = 1.0  # the next command makes the board lose count
        state = await command()
        board.miscount_rate = 0.0
        assert board.miscounts == 1 and state.homing and actor.stats.extra["pan_glitches"] == 1
        for _ in range(60):  # homing runs to the switch, then the head goes back to its target
            state = await command()
        assert not state.homing and board.offset_steps == 0
        assert keeper.pan_rad() == pytest.approx(target, abs=r.pan_rad_per_step())  # truly there again
    finally:
        await actor.stop()
        await actor.board.close()
        board.close()


@pytest.mark.asyncio
async def test_the_head_is_aimed_past_the_steps_the_cameras_saw_it_lose_until_it_is_re_homed():
    """Steps lost without a jump are seen by the cameras (``kerberos.world.pan_check``); the
    command carries them and the board is asked for the target plus them. A homing run undoes
    them: a command about a frame from before the run ended carries an offset no longer true."""
    keeper = SimKeeper(t0_ns=0)
    actor, board = await _controller(PanController, PanBoard, keeper, "pan_port")
    r = actor.cfg.robot
    target, lost = r.pan_home_rad + 0.3, -0.2
    t = 0

    async def command(cause_t_ns=None):
        nonlocal t
        t += 20_000_000
        keeper.step(t)
        cause = {**NO_CAUSE, "cause_t_ns": t if cause_t_ns is None else cause_t_ns}
        cmd = PanCommand(t_ns=t, target_rad=target, count_offset_rad=lost, **cause)
        return (await actor.on_message("cmd_pan", cmd, t))[0].msg

    try:
        state = await command()
        assert state.commanded_rad == pytest.approx(target + lost, abs=r.pan_rad_per_step())
        board.miscount_rate = 1.0  # the board loses count at the next command: re-homed
        state = await command()
        board.miscount_rate = 0.0
        assert state.homing
        while state.homing:
            state = await command()
        homed = t
        state = await command(cause_t_ns=homed - 40_000_000)  # seen before the run ended: its offset is gone
        assert state.commanded_rad == pytest.approx(target, abs=r.pan_rad_per_step())
        state = await command(cause_t_ns=homed + 20_000_000)  # seen after: the cameras' offset again
        assert state.commanded_rad == pytest.approx(target + lost, abs=r.pan_rad_per_step())
    finally:
        await actor.stop()
        await actor.board.close()
        board.close()


@pytest.mark.asyncio
async def test_a_board_that_stops_answering_is_a_lost_device():
    keeper = SimKeeper(pose=(-4.15, 0.0, math.pi / 2), t0_ns=0)
    actor, board = await _controller(DriveController, WheelBoard, keeper, "wheel_port")
    try:
        cmd = DriveCommand(t_ns=0, target_x_m=-4.15, target_y_m=0.2, target_theta_rad=math.pi / 2,
                           mode="position", max_speed_mps=1.0, **NO_CAUSE)
        assert await actor.on_message("cmd_drive", cmd, 0)
        board._stop_reading()  # the board hangs: the line is there, nothing answers
        outs = [await actor.on_message("cmd_drive", cmd, k) for k in range(1, LOST_AFTER_TIMEOUTS)]
        assert outs == [[]] * (LOST_AFTER_TIMEOUTS - 1) and actor.stats.errors == LOST_AFTER_TIMEOUTS - 1
        with pytest.raises(DeviceLost, match="stopped answering"):
            await actor.on_message("cmd_drive", cmd, 99)
    finally:
        await actor.board.close()
        board.close()
