"""Controller actors for the three boards on serial lines (seed 2.3.5): drive, pan, kicker.

Each drives one board (its declared port: a real port or the simulator's pty, opened and
checked by the runner) and answers every command from the planner with one request to its
board; the board's reply becomes a state message (odometry, pan state, kicker state). A
board that NAKs or misses a reply is counted and logged at a bounded rate; the next command
tries again, and a board that stops answering altogether is a lost device the runner
reopens. Each command's capture-to-serial-write latency is recorded (realtime only: in
lockstep capture times are the simulator's). On exit the wheels are stopped.
"""

from __future__ import annotations

import logging

from kerberos.actors.base import Actor, BoardPort, Out
from kerberos.io.devices import DeviceLost
from kerberos.io.protocol import FIRE_LEFT, FIRE_RIGHT, PeerError
from kerberos.io.ratelog import RateLimitedLog
from kerberos.world.drive import BaseLineDrive, Odometer
from kerberos.world.messages import KickerState, Odometry, PanState
from kerberos.world.pan import LatencyMeter, PanGlitchDetector
from kerberos.world.planner import base_pose

log = logging.getLogger(__name__)
_rlog = RateLimitedLog(log)

_KICK_MASK = {"left": FIRE_LEFT, "right": FIRE_RIGHT, "both": FIRE_LEFT | FIRE_RIGHT}


class _BoardActor(Actor):
    board_kind = ""

    def __init__(self, cfg) -> None:
        super().__init__(cfg)
        self.ports = {"board": BoardPort(self.board_kind)}
        self.board = None
        self._realtime = False

    async def start(self, ctx) -> None:
        self.board = ctx.port("board")
        self._realtime = not getattr(ctx.clock, "lockstep", False)

    async def _ask(self, call, *args):
        """The board's reply, or None after a NAK or a missed reply (counted, logged)."""
        try:
            return await call(*args)
        except PeerError as exc:
            self.stats.errors += 1
            _rlog.warning(f"board:{self.name}", "%s: board error: %s", self.name, exc)
            return None

    def _carried_out(self, cmd) -> None:
        """Record the latency from the capture of the frame that caused ``cmd`` to its write."""
        if self._realtime and cmd.cause_camera != "none":
            self.stats.latency_ms.add((self.board.link.last_write_ns - cmd.cause_t_ns) / 1e6)

    async def stop(self) -> None:
        if self.board is not None:
            try:
                await self._safe()
            except DeviceLost:
                pass  # nothing to leave safe on a line that has gone

    async def _safe(self) -> None:
        """Leave the actuator safe."""


class DriveController(_BoardActor):
    """Wheel speeds towards the planner's target; odometry from the encoders."""

    name = "drive"
    consumes = (("cmd_drive", {}),)
    produces = ("odometry",)
    board_kind = "wheel"
    tick_period_s = 0.02  # realtime: the control loop, odometry at 50 Hz and the board's watchdog fed

    def __init__(self, cfg) -> None:
        super().__init__(cfg)
        start = base_pose(cfg.field, cfg.planner)
        self.odo = Odometer(cfg.robot, start)
        self.control = BaseLineDrive(cfg.robot, cfg.drive)
        self.cmd = None

    async def start(self, ctx) -> None:
        await super().start(ctx)
        self.odo.rebase()  # a board that was reconnected may count its ticks from anew

    async def on_message(self, topic, msg, now_ns):
        self.cmd = msg
        out = await self._step(now_ns)
        self._carried_out(msg)
        return out

    async def on_tick(self, now_ns):
        # every tick, also just after a command: the control loop's period is the tick's, 20 ms,
        # whatever the planner sends between (a tick skipped after a command made it 20-30 ms)
        return await self._step(now_ns)

    async def _step(self, now_ns: int) -> list[Out]:
        c = self.cmd
        p = self.odo.pose
        if c is None:  # nothing commanded yet: hold still
            left, right = self.control.wheel_speeds(p, p.x_m, p.y_m, p.theta_rad, "stop", 0.0, now_ns)
        else:
            left, right = self.control.wheel_speeds(p, c.target_x_m, c.target_y_m, c.target_theta_rad,
                                                    c.mode, c.max_speed_mps, now_ns)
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
    """Stereo head pan: target angle to stepper steps (0 steps = pan home).

    The seed's stepper "sometimes returned the wrong angle" (7.1): a reported position the
    head cannot have reached since the last report is a miscount; the head is re-homed and
    the pan state says ``homing`` until it is back, so no frame is located with a wrong pan.
    Steps lost without a jump the board would show are seen by the cameras instead
    (``kerberos.world.pan_check``); a command carries them (``count_offset_rad``) and the board
    is asked for the target plus them, so that the head points where the planner wants; a
    command about a frame from before the last homing run carries an offset the run undid.

    The board's command-to-motion latency is measured from its replies (``LatencyMeter``: each
    status names the request whose target it took up, and when) and goes out in every pan
    state; in realtime the time from this message to the request's write is added (in
    lockstep the stack's time stands still while it answers a frame).
    """

    name = "pan"
    consumes = (("cmd_pan", {}),)
    produces = ("pan_state",)
    board_kind = "pan"

    def __init__(self, cfg) -> None:
        super().__init__(cfg)
        r = cfg.robot
        self.glitches = PanGlitchDetector(r.pan_max_speed_radps / r.pan_rad_per_step(),
                                          r.pan_accel_radps2 / r.pan_rad_per_step())
        self.latency = LatencyMeter()
        self._homed_ns = 0  # when the last homing run ended (stack time)

    async def start(self, ctx) -> None:
        await super().start(ctx)
        self.glitches.reset()

    async def on_message(self, topic, msg, now_ns):
        r = self.cfg.robot
        offset = msg.count_offset_rad if msg.cause_t_ns >= self._homed_ns else 0.0
        steps = r.pan_steps(msg.target_rad + offset)
        host_s = 0.0
        if self.glitches.homing:
            status = await self._ask(self.board.status)
        else:
            status = await self._ask(self.board.set_target, steps, int(r.pan_max_speed_radps / r.pan_rad_per_step()))
            self._carried_out(msg)
            if status is not None:
                self.latency.sent(self.board.link.last_seq, status.board_time_us)
                if self._realtime:
                    host_s = max(0.0, (self.board.link.last_write_ns - now_ns) / 1e9)
        if status is None:
            return []
        self.latency.report(status.target_seq, status.target_taken_us)
        self.stats.extra["latency_ms"] = round(self.latency.latency_s * 1e3, 3)
        was_homing = self.glitches.homing
        if self.glitches.check(status.position_steps, status.speed_sps, status.homing, status.board_time_us):
            self.stats.extra["pan_glitches"] = self.stats.extra.get("pan_glitches", 0) + 1
            self.stats.errors += 1
            _rlog.warning(f"glitch:{self.name}", "%s: the stepper reported an impossible jump to %d steps; re-homing",
                          self.name, status.position_steps)
            status = await self._ask(self.board.home) or status
        elif was_homing and not self.glitches.homing:
            self._homed_ns = now_ns
        return [Out("pan_state", PanState(
            t_ns=now_ns, angle_rad=r.pan_angle(status.position_steps),
            rate_radps=status.speed_sps * r.pan_rad_per_step(), target_rad=r.pan_angle(status.target_steps),
            commanded_rad=r.pan_angle(steps), moving=status.moving, homing=self.glitches.homing,
            latency_ms=min(1000.0, (self.latency.latency_s + host_s) * 1e3)))]


class KickerController(_BoardActor):
    """The two pneumatic kickers' valves."""

    name = "kicker"
    consumes = (("cmd_kick", {}),)
    produces = ("kicker_state",)
    board_kind = "kicker"

    async def on_message(self, topic, msg, now_ns):
        status = await self._ask(self.board.fire, _KICK_MASK[msg.kicker], msg.duration_ms)
        self._carried_out(msg)
        if status is None:
            return []
        if status.refused:
            self.stats.extra["refused"] = self.stats.extra.get("refused", 0) + 1
        return [Out("kicker_state", KickerState(t_ns=now_ns, pressure_bar=status.pressure_bar,
                                                kicks_fired=status.kicks_fired, ready=status.ready))]
