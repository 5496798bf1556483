"""The simulated hall as devices: its world, its cameras' sensor rings, its boards on ptys.

The hall owns the far ends of the robot's devices only: it renders each camera frame into
the camera's sensor ring (``kerberos-<robot>-sim_<camera>``, like a driver's DMA buffers)
and announces it with an ``Exposure``; its wheel, pan and kicker boards answer the real
serial protocol on pty pairs. ``stack_config()`` is the deploy config that names those
devices for the stack: the same stack as on the robot, which knows nothing of the hall.

Its zenoh session is a router the stack connects to; in a simulated match it is the only
session that puts on the simulator's keys (clock, exposures).
"""

from __future__ import annotations

import asyncio
import dataclasses
import logging
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from kerberos import config as config_mod
from kerberos.io import credentials
from kerberos.io.bus import Bus, free_tcp_endpoint
from kerberos.io.frames import FrameRing, cleanup_stale, ring_name
from kerberos.sim.boards import (
    BoardThread,
    KickerBoard,
    PanBoard,
    WheelBoard,
    open_pty_pair,
)
from kerberos.sim.keeper import SimKeeper
from kerberos.sim.light import Light
from kerberos.sim.render import Renderer
from kerberos.sim.scene import RobotBox
from kerberos.sim.tolerances import TrueRobot
from kerberos.sim.world import SimWorld
from kerberos.world.field import Color
from kerberos.world.messages import Exposure, SimClock
from kerberos.world.planner import base_pose

log = logging.getLogger(__name__)

T0_NS = 1_000_000_000  # lockstep time starts at 1 s (0 would look like "never")
CAMERAS = ("left", "right", "fisheye")
SENSOR_SLOTS = 4
BOARD_SWITCH_INTERVAL_S = 0.0005


class Hall:
    """The simulated world and its devices; ``open()`` before use, ``close()`` always."""

    def __init__(self, cfg, lockstep: bool) -> None:
        self.cfg, self.lockstep = cfg, lockstep
        self.rng = np.random.default_rng(cfg.sim.seed)
        self.t0_ns = T0_NS if lockstep else time.monotonic_ns()
        c = cfg
        # the robot as built: the hall renders, drives and pans with it; the stack has only the drawing
        self.body = TrueRobot.draw(c.robot, c.sim.robot_seed) if c.sim.tolerances else TrueRobot.exact(c.robot)
        self.stamp = self.body.clocks.make_stamper()  # each camera's own clock
        start = base_pose(c.field, c.planner)  # the referee puts the keeper on its base position
        # ... by hand, as near as a person does (sim.placement_error_*: 0 by default); the stack is not told
        way = float(np.random.default_rng([c.sim.seed, 441]).uniform(0.0, 2.0 * np.pi))
        put = (start.x_m + c.sim.placement_error_m * np.cos(way), start.y_m + c.sim.placement_error_m * np.sin(way),
               start.theta_rad + np.radians(c.sim.placement_error_deg))
        self.keeper = SimKeeper(c.robot, c.field, tuple(float(v) for v in put), self.t0_ns, body=self.body)
        # opponents stand on the flanks of our half: in the cameras' view, out of most shooting lanes
        opp = tuple(RobotBox(float(self.rng.uniform(-1.0, 2.0)),
                             float(self.rng.choice((-1.0, 1.0)) * self.rng.uniform(1.0, 2.1)),
                             float(self.rng.uniform(-np.pi, np.pi)), marker=Color.MAGENTA)
                    for _ in range(c.sim.opponents))
        self.world = SimWorld(c.field, self.body.robot, self.keeper, self.t0_ns, int(c.sim.physics_dt_ms * 1e6), opp)
        self.light = Light.draw(c.sim.seed) if c.sim.light else None  # the venue's light, per match
        self.renderer = Renderer(c.field, c.robot, seed=c.sim.seed, noise_sigma=c.sim.noise_sigma, body=self.body,
                                 light=self.light)
        # the hall's router: the stack's sessions join it on a loopback endpoint of its own, a
        # coach on the --listen endpoints; both authenticated (robot, coach), unless --open
        self.endpoint = free_tcp_endpoint()
        self.bus = Bus(dataclasses.replace(_secured(c.bus), listen=(self.endpoint, *c.bus.listen), mode="router"))
        self.sensors: dict[str, FrameRing] = {}
        # realtime: the boards answer on a thread of their own; this lock keeps the world whole
        self.world_lock = threading.RLock()
        self._board_thread: BoardThread | None = None
        self.boards: dict = {}
        self.ports: dict[str, str] = {}
        self.exposed = {cam: 0 for cam in CAMERAS}
        # realtime: frames are rendered on a thread of their own (expose_off_loop)
        self._render_pool = ThreadPoolExecutor(1, thread_name_prefix="sim-render")

    # --- life ---------------------------------------------------------------------------

    def open(self) -> None:
        """Create the sensor rings and the boards' ptys, open the router (inside the loop)."""
        c, r = self.cfg, self.cfg.robot
        cleanup_stale(prefix=f"kerberos-{c.bus.robot}-")  # rings left by a crashed run (logged there)
        sizes = {"left": (r.stereo_width_px, r.stereo_height_px), "right": (r.stereo_width_px, r.stereo_height_px),
                 "fisheye": (r.fisheye_size_px, r.fisheye_size_px)}
        for cam, (w, h) in sizes.items():
            self.sensors[cam] = FrameRing.create(ring_name(c.bus.robot, f"sim_{cam}"), w, h, 3, n_slots=SENSOR_SLOTS)
        latency = int(c.sim.latency_ms * 1e6) if self.lockstep else 0
        now = (lambda: self.world.t_ns) if self.lockstep else self._realtime_now
        extra = {"pan": {"miscount_rate": c.sim.pan_miscount_rate, "seed": c.sim.seed}}
        for name, cls in (("wheel", WheelBoard), ("pan", PanBoard), ("kicker", KickerBoard)):
            master, slave = open_pty_pair()
            self.boards[name] = cls(master, self.keeper, now, latency, lock=self.world_lock, **extra.get(name, {}))
            self.ports[f"{name}_port"] = slave
        self.world.board_ticks = [b.tick for b in self.boards.values()]
        self.bus.open()
        # local coaches find the match here (kerberos coach, kerberos watch with no flags)
        credentials.advertise(self.cfg.bus.robot, [*self.cfg.bus.listen, self.endpoint])
        if self.lockstep:  # the barrier waits on the boards from this loop
            for b in self.boards.values():
                b.start()
        else:
            self._board_thread = BoardThread(list(self.boards.values()))
            self._board_thread.start()
            # the boards' thread shares the interpreter with rendering and (in `kerberos sim`) the
            # stack: let it have the GIL within half a millisecond, as a board's processor would answer
            sys.setswitchinterval(BOARD_SWITCH_INTERVAL_S)

    def close(self) -> None:
        credentials.withdraw(self.cfg.bus.robot)
        self._render_pool.shutdown(wait=True)  # a frame being rendered is finished before its ring goes
        if self._board_thread is not None:
            self._board_thread.stop()
        for b in self.boards.values():
            b.close()
        for ring in self.sensors.values():
            ring.close()
        self.bus.close()

    def stack_config(self):
        """The deploy config for the stack on this hall's devices (a realtime or lockstep match).

        The user's config with only the devices (the hall's) and the bus (its router) changed:
        the robot is the drawing and the calibration files are the user's (``vision.*``), and
        nothing of the hall (the true robot ``self.body``, the boards' latency ``sim.latency_ms``)
        goes in; the stack measures the pan board's latency itself.
        """
        c = self.cfg
        return dataclasses.replace(
            c, devices=dataclasses.replace(c.devices, camera_left="sim", camera_right="sim", camera_fisheye="sim",
                                           **self.ports),
            bus=self.bus.cfg.for_child(self.endpoint))

    def write_deploy_file(self, path) -> None:
        """``stack_config()`` as a TOML deploy file for ``kerberos run --config PATH``."""
        data = config_mod.to_dict(self.stack_config())
        data.pop("sim")  # the hall's own business
        Path(path).write_text(config_mod.dumps(
            data, "Written by `kerberos hall`: the stack's deploy file for this hall's simulated devices."))

    def _realtime_now(self) -> int:
        """Realtime: a board answers with the world as it is now, not as of the last capture."""
        self.world.advance_to(time.monotonic_ns())
        return self.world.t_ns

    # --- cameras ------------------------------------------------------------------------

    def publish_clock(self, t_ns: int) -> None:
        self.bus.publish("sim_clock", SimClock(t_ns=t_ns))

    async def expose_off_loop(self, cam: str, t_ns: int, stamp_ns: int | None = None) -> int:
        """``expose`` on the hall's render thread: in realtime the stack in this process shares
        the event loop, and rendering on it (about 10 ms a frame) held the stack's messages
        30 ms in every 40. Cancelled, it still waits for the frame (``close`` also does)."""
        fut = asyncio.get_running_loop().run_in_executor(self._render_pool, self.expose, cam, t_ns, stamp_ns)
        try:
            return await asyncio.shield(fut)
        except asyncio.CancelledError:
            await asyncio.wait({fut})
            raise

    def expose(self, cam: str, t_ns: int, stamp_ns: int | None = None) -> int:
        """Render camera ``cam`` at the world's present moment into its sensor ring, announce it.

        ``stamp_ns`` is the capture time the camera's own clock puts on the frame
        (``self.stamp(cam, t_ns)``); by default the true time ``t_ns``.
        Returns the wall time (monotonic ns) of the announcement: when the frame was there.
        """
        stamp_ns = t_ns if stamp_ns is None else stamp_ns
        ring = self.sensors[cam]
        seq, _, view = ring.begin_write()
        with self.world_lock:  # a snapshot of the moment; rendering it needs no lock
            scene, pan, rate = self.world.scene(), self.keeper.pan_rad(), self.keeper.pan_rate_radps()
        if cam == "fisheye":
            self.renderer.render_fisheye(scene, view)
        else:
            self.renderer.render_stereo(cam, scene, pan, rate, view)
        ring.commit(seq, stamp_ns)
        self.exposed[cam] += 1
        wall_ns = time.monotonic_ns()
        self.bus.publish("exposure", Exposure(camera=cam, seq=seq, t_ns=stamp_ns), camera=cam)
        return wall_ns


def _secured(bus):
    """The hall's bus: authentication and access rules with the local users, unless opened."""
    if bus.open:
        log.warning("robot %s is served without authentication (bus.open): anyone who reaches %s may "
                    "read it and command it", bus.robot, ", ".join(bus.listen) or "its endpoint")
        return bus
    if bus.users_file:
        return bus
    users = credentials.local_users()
    # joined to a team router, the router's access rules hold (kerberos.io.link: no acl with connect)
    return dataclasses.replace(bus, users_file=str(users.path), acl=not bus.connect, user="robot",
                               password_file=str(users.path))
