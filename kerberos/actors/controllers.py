"""Controller actors for the three boards on serial lines (seed 2.3.5): drive, pan, kicker.

Each owns one serial link (a real port, or the simulator's pty) and answers every command
from the planner with one request to its board; the board's reply becomes a state message
(odometry, pan state, kicker state). A board that times out or NAKs is counted and logged;
the next command tries again. On exit the wheels are stopped and the head is left still.
"""

from __future__ import annotations

import logging

from kerberos.actors.base import Actor, Out
from kerberos.io.protocol import FIRE_LEFT, FIRE_RIGHT, PeerError
from kerberos.io.serial_link import KickerBoardClient, PanBoardClient, SerialLink, WheelBoardClient
from kerberos.world.drive import BaseLineDrive, Odometer, Pose
from kerberos.world.messages import KickerState, Odometry, PanState

log = logging.getLogger(__name__)

_KICK_MASK = {"left": FIRE_LEFT, "right": FIRE_RIGHT, "both": FIRE_LEFT | FIRE_RIGHT}


class _BoardActor(Actor):
    port_field = ""
    client_cls = WheelBoardClient

    async def start(self, ctx) -> None:
        path = getattr(self.cfg.devices, self.port_field)
        self.link = await SerialLink.open(path, baudrate=self.cfg.devices.baudrate)
        self.board = self.client_cls(self.link)
        await self.board.verify()

    async def _ask(self, call, *args):
        try:
            return await call(*args)
        except PeerError as exc:
            self.stats.errors += 1
            log.warning("%s: board error: %s", self.name, exc)
            return None

    async def stop(self) -> None:
        link = getattr(self, "link", None)
        if link is not None:
            try:
                await self._safe()
            finally:
                await link.close()

    async def _safe(self) -> None:
        """Leave the actuator safe."""


class DriveController(_BoardActor):
    """Wheel speeds towards the planner's target; odometry from the encoders."""

    name = "drive"
    consumes = (("cmd_drive", {}),)
    produces = ("odometry",)
    port_field = "wheel_port"
    client_cls = WheelBoardClient
    tick_period_s = 0.02  # realtime: keep the board's watchdog fed between commands

    async def start(self, ctx) -> None:
        await super().start(ctx)
        d = self.cfg.drive
        self.odo = Odometer(self.cfg.robot, Pose(d.start_x_m, d.start_y_m, d.start_theta_rad))
        self.control = BaseLineDrive(self.cfg.robot, d)
        self.cmd = None

    async def on_message(self, topic, msg, now_ns):
        self.cmd = msg
        return await self._step(now_ns)

    async def on_tick(self, now_ns):
        return await self._step(now_ns) if self.cmd is not None else []

    async def _step(self, now_ns: int) -> list[Out]:
        c = self.cmd
        left, right = self.control.wheel_speeds(self.odo.pose, c.target_x_m, c.target_y_m,
                                                c.target_theta_rad, c.mode, now_ns)
        status = await self._ask(self.board.set_speeds, left, right)
        if status is None:
            return []
        p = self.odo.update(status.ticks_left, status.ticks_right, now_ns)
        ls, rs = status.speeds_mps
        return [Out("odometry", Odometry(t_ns=now_ns, x_m=p.x_m, y_m=p.y_m, theta_rad=p.theta_rad,
                                         v_mps=self.odo.v_mps, omega_radps=self.odo.omega_radps,
                                         left_mps=ls, right_mps=rs))]

    async def _safe(self) -> None:
        await self._ask(self.board.set_speeds, 0.0, 0.0)


class PanController(_BoardActor):
    """Stereo head pan: target angle to stepper steps (0 steps = pan home)."""

    name = "pan"
    consumes = (("cmd_pan", {}),)
    produces = ("pan_state",)
    port_field = "pan_port"
    client_cls = PanBoardClient

    async def on_message(self, topic, msg, now_ns):
        r = self.cfg.robot
        steps = r.pan_steps(msg.target_rad)
        status = await self._ask(self.board.set_target, steps, int(r.pan_max_speed_radps / r.pan_rad_per_step()))
        if status is None:
            return []
        return [Out("pan_state", PanState(
            t_ns=now_ns, angle_rad=r.pan_angle(status.position_steps),
            rate_radps=status.speed_sps * r.pan_rad_per_step(), target_rad=r.pan_angle(status.target_steps),
            commanded_rad=r.pan_angle(steps), moving=status.moving))]


class KickerController(_BoardActor):
    """The two pneumatic kickers' valves."""

    name = "kicker"
    consumes = (("cmd_kick", {}),)
    produces = ("kicker_state",)
    port_field = "kicker_port"
    client_cls = KickerBoardClient

    async def on_message(self, topic, msg, now_ns):
        status = await self._ask(self.board.fire, _KICK_MASK[msg.kicker], msg.duration_ms)
        if status is None:
            return []
        if status.refused:
            self.stats.extra["refused"] = self.stats.extra.get("refused", 0) + 1
        return [Out("kicker_state", KickerState(t_ns=now_ns, pressure_bar=status.pressure_bar,
                                                kicks_fired=status.kicks_fired, ready=status.ready))]
