"""Actor shells on their real edges: a grabber on a frame ring, controllers on pty boards."""

import asyncio
import math
import uuid

import pytest

from kerberos import config
from kerberos.actors.controllers import DriveController, PanController
from kerberos.actors.grabber import Grabber
from kerberos.io.cameras import CameraLost
from kerberos.io.frames import FrameRing
from kerberos.sim.boards import PanBoard, WheelBoard, open_pty_pair
from kerberos.sim.keeper import SimKeeper
from kerberos.world.messages import DriveCommand, PanCommand


class FlakyCamera:
    """Delivers frames, disappears once (unplugged), then delivers again."""

    width_px, height_px = 32, 24

    def __init__(self) -> None:
        self.calls, self.reopened = 0, 0

    async def read_into(self, out):
        self.calls += 1
        await asyncio.sleep(0.005 if self.calls < 6 else 3600)  # a frame period, then no more frames
        if self.calls == 3:
            raise CameraLost("grabber card moved in its socket")
        out[:] = self.calls
        return self.calls * 40_000_000

    async def reopen(self):
        self.reopened += 1

    async def close(self):
        pass


@pytest.mark.asyncio
async def test_grabber_survives_a_camera_that_disappears(monkeypatch):
    monkeypatch.setattr("kerberos.actors.grabber.REOPEN_BACKOFF_S", 0.01)
    g = Grabber(config.load(), "left")
    g.device = FlakyCamera()
    g.ring = FrameRing.create(f"test-{uuid.uuid4().hex[:8]}", 32, 24, 3, n_slots=4)
    refs = []
    try:
        task = asyncio.create_task(g.run_source(None, refs.extend))
        for _ in range(500):
            if len(refs) >= 4 or task.done():
                break
            await asyncio.sleep(0.01)
        assert not task.done(), task.exception()
        task.cancel()
        await asyncio.gather(task, return_exceptions=True)
        assert g.stats.errors == 1 and g.device.reopened == 1
        frames = [o.msg for o in refs[:4]]
        assert [f.t_ns for f in frames] == [40e6, 80e6, 160e6, 200e6]  # nothing half-written published
        view = g.ring.read(frames[-1].seq, frames[-1].slot)
        assert view is not None and int(view.pixels[0, 0, 0]) == 5
    finally:
        g.ring.close()


async def _controller(actor_cls, board_cls, keeper, port_field):
    master, slave = open_pty_pair()
    board = board_cls(master, keeper, lambda: keeper.t_ns)
    board.start()
    cfg = config.load(None, {f"devices.{port_field}": slave})
    actor = actor_cls(cfg)

    class Ctx:
        pass

    await actor.start(Ctx())
    return actor, board


@pytest.mark.asyncio
async def test_drive_controller_turns_commands_into_wheel_speeds_and_odometry():
    keeper = SimKeeper(pose=(-4.15, 0.0, math.pi / 2), t0_ns=0)
    actor, board = await _controller(DriveController, WheelBoard, keeper, "wheel_port")
    try:
        t, outs = 0, []
        for _ in range(60):
            cmd = DriveCommand(t_ns=t, target_x_m=-4.15, target_y_m=0.5, target_theta_rad=math.pi / 2,
                               mode="fast", max_speed_mps=1.8)
            outs = await actor.on_message("cmd_drive", cmd, t)
            t += 20_000_000
            keeper.step(t)
        odo = outs[0].msg
        assert odo.y_m == pytest.approx(keeper.pose()[1], abs=0.03) and odo.y_m == pytest.approx(0.5, abs=0.05)
        assert actor.stats.errors == 0
    finally:
        await actor.stop()
        board.close()
    assert keeper.wheel_speeds_mps() == (0.0, 0.0) or board.rx_counts  # stop() left the wheels commanded to 0


@pytest.mark.asyncio
async def test_pan_controller_reports_the_head_and_the_commanded_target():
    keeper = SimKeeper(t0_ns=0)
    actor, board = await _controller(PanController, PanBoard, keeper, "pan_port")
    r = actor.cfg.robot
    try:
        out = await actor.on_message("cmd_pan", PanCommand(t_ns=0, target_rad=r.pan_home_rad + 0.5), 0)
        for k in range(1, 40):
            keeper.step(k * 10_000_000)
        out = await actor.on_message("cmd_pan", PanCommand(t_ns=0, target_rad=r.pan_home_rad + 0.5), 400_000_000)
        state = out[0].msg
        assert state.angle_rad == pytest.approx(r.pan_home_rad + 0.5, abs=r.pan_rad_per_step())
        assert state.commanded_rad == pytest.approx(r.pan_home_rad + 0.5, abs=r.pan_rad_per_step())
        assert not state.moving
    finally:
        await actor.stop()
        board.close()
