"""A simulated match: the simulated hall at the io boundary, the real stack above it.

The simulator owns the devices' far ends only: it exposes rendered frames into the
cameras' sensor rings (announced by ``Exposure``), and its boards answer the real serial
protocol on pty pairs. The actors above (grabbers, locators, RPS, planner, controllers)
are exactly those of the robot, in this process or one process each.

Clock modes:

- ``lockstep``: simulation time advances only when the stack has answered a frame. Each
  right-camera frame (completing a stereo pair) and each fisheye frame is answered by one
  ``Decision``; the simulator waits for it, for the board commands it caused and for the
  controllers' state messages, then applies the commands ``latency_ms`` after the capture.
  A seed gives the same match on a busy or an idle machine.
- ``realtime``: simulation time is the host's monotonic clock; nothing waits.
"""

from __future__ import annotations

import asyncio
import dataclasses
import logging
import tempfile
import time
from pathlib import Path

import numpy as np

from kerberos.io import launch
from kerberos.io.bus import Bus, Inbox
from kerberos.io.clock import LockstepClock
from kerberos.io.frames import FrameRing, cleanup_stale, ring_name
from kerberos.io.protocol import MsgType
from kerberos.sim.boards import KickerBoard, PanBoard, WheelBoard, open_pty_pair
from kerberos.sim.keeper import SimKeeper
from kerberos.sim.referee import ShotReferee, on_target
from kerberos.sim.render import Renderer
from kerberos.sim.scene import RobotBox
from kerberos.sim.results import MatchResult, ShotRecord
from kerberos.sim.world import SimWorld, Truth, ball_in_robot_frame
from kerberos.world.field import Color
from kerberos.world.messages import Exposure, SimClock

log = logging.getLogger(__name__)

T0_NS = 1_000_000_000  # lockstep time starts at 1 s (0 would look like "never")
HEALTH_WAIT_S = 60.0
CAMERAS = ("left", "right", "fisheye")
PATH_SAMPLE_NS = 40_000_000
AIRBORNE_M = 0.05  # ball centre this far above rolling height: in the air


class Match:
    def __init__(self, cfg, shots, progress=None, log_dir: Path | None = None) -> None:
        self.cfg, self.shots, self.progress = cfg, shots, progress
        self.log_dir = log_dir
        self.lockstep = cfg.launch.clock == "lockstep"
        self.result = MatchResult(clock=cfg.launch.clock, processes=cfg.launch.processes, seed=cfg.sim.seed)
        self._rng = np.random.default_rng(cfg.sim.seed)
        self._truth: dict[tuple[str, int], Truth] = {}
        self._decisions: dict[tuple[str, int], object] = {}  # (source, t_obs) -> Decision
        self._pending: dict[tuple[str, int], int] = {}  # realtime: answer -> exposure wall ns
        self._states_seen = {"odometry": 0, "pan_state": 0}  # controllers' answers, counted
        self._local_clock: LockstepClock | None = None
        self._measuring: set[asyncio.Task] = set()
        self._changed = asyncio.Event()

    # --- set-up -----------------------------------------------------------------------

    def _build_world(self, t0_ns: int) -> None:
        c = self.cfg
        d = c.drive
        self.keeper = SimKeeper(c.robot, c.field, (d.start_x_m, d.start_y_m, d.start_theta_rad), t0_ns)
        # opponents stand on the flanks of our half: in the cameras' view, out of most shooting lanes
        opp = tuple(RobotBox(float(self._rng.uniform(-1.0, 2.0)),
                             float(self._rng.choice((-1.0, 1.0)) * self._rng.uniform(1.0, 2.1)),
                             float(self._rng.uniform(-np.pi, np.pi)), marker=Color.MAGENTA)
                    for _ in range(c.sim.opponents))
        self.world = SimWorld(c.field, c.robot, self.keeper, t0_ns, int(c.sim.physics_dt_ms * 1e6), opp)
        self.renderer = Renderer(c.field, c.robot, seed=c.sim.seed, noise_sigma=c.sim.noise_sigma)
        self.rig = c.robot.stereo_rig()

    def _open_devices(self) -> None:
        c = self.cfg
        robot = c.bus.robot
        r = c.robot
        for name in cleanup_stale(prefix=f"kerberos-{robot}-"):  # left by a crashed run
            log.warning("removed stale frame ring %s", name)
        sizes = {"left": (r.stereo_width_px, r.stereo_height_px), "right": (r.stereo_width_px, r.stereo_height_px),
                 "fisheye": (r.fisheye_size_px, r.fisheye_size_px)}
        self.sensors = {cam: FrameRing.create(ring_name(robot, f"sim_{cam}"), w, h, 3, n_slots=4)
                        for cam, (w, h) in sizes.items()}
        latency = int(c.sim.latency_ms * 1e6) if self.lockstep else 0
        now = (lambda: self.world.t_ns) if self.lockstep else self._realtime_now
        ports = {}
        self.boards = {}
        for name, cls in (("wheel", WheelBoard), ("pan", PanBoard), ("kicker", KickerBoard)):
            master, slave = open_pty_pair()
            self.boards[name] = cls(master, self.keeper, now, latency)
            ports[f"{name}_port"] = slave
        self.world.board_ticks = [b.tick for b in self.boards.values()]
        self.endpoint = c.bus.listen[0] if c.bus.listen else launch.free_tcp_endpoint()
        self.stack_cfg = dataclasses.replace(
            c, devices=dataclasses.replace(c.devices, **ports),
            vision=dataclasses.replace(c.vision, pan_latency_ms=c.sim.latency_ms if self.lockstep else 0.0),
            bus=dataclasses.replace(c.bus, listen=(), connect=(self.endpoint,), mode="client"))

    def _realtime_now(self) -> int:
        """Realtime: a board answers with the world as it is now, not as of the last capture."""
        self.world.advance_to(time.monotonic_ns())
        return self.world.t_ns

    async def _start_stack(self, bus: Bus) -> None:
        """Actors in child processes (spawned before our session opens) or in this loop."""
        names = list(self.cfg.launch.actors)
        self.procs, self.actor_tasks = [], []
        if self.cfg.launch.processes:  # never fork after a zenoh session is open
            tmp = Path(tempfile.mkdtemp(prefix="kerberos-match-"))
            cfg_path = launch.write_child_config(self.stack_cfg, tmp / "config.json")
            self.procs = launch.spawn_actor_processes(names, cfg_path, self.log_dir)
        bus.open()
        for b in self.boards.values():
            b.start()
        self._watch(bus)
        if not self.cfg.launch.processes:
            clock = launch.make_clock(self.stack_cfg)
            if isinstance(clock, LockstepClock):
                # actors in this process share the simulator's clock: it is set directly,
                # before each exposure, so no actor can see a frame before its time
                self._local_clock = clock
            self.actor_tasks = await launch.run_actors_here(self.stack_cfg, names, bus, clock)
        await self._wait_healthy(names)

    async def _wait_healthy(self, names) -> None:
        deadline = time.monotonic() + HEALTH_WAIT_S
        while not set(names) <= self._seen_actors:
            if time.monotonic() > deadline:
                missing = sorted(set(names) - self._seen_actors)
                raise RuntimeError(f"actors never reported healthy: {', '.join(missing)}")
            for p in getattr(self, "procs", []):
                if p.poll() is not None:
                    raise RuntimeError(f"an actor process exited early with code {p.returncode} "
                                       f"(logs: {self.log_dir or 'pass --log-dir'})")
            await asyncio.sleep(0.05)

    # --- bus watchers -------------------------------------------------------------------

    def _watch(self, bus: Bus) -> None:
        self._seen_actors: set[str] = set()
        self._health: dict[str, object] = {}
        self._inbox = Inbox()
        for topic in ("decision", "odometry", "pan_state", "ball_stereo", "ball_fisheye", "health"):
            bus.subscribe(topic, self._inbox)
        self._watcher = asyncio.create_task(self._watch_loop())

    async def _watch_loop(self) -> None:
        while True:
            topic, _, msg = await self._inbox.get()
            if topic == "decision":
                self._decisions[(msg.obs_source, msg.t_ns)] = msg
                if not self.lockstep:
                    self._realtime_latency((msg.obs_source, msg.t_ns))
                self.result.situations[msg.situation] = self.result.situations.get(msg.situation, 0) + 1
            elif topic in ("odometry", "pan_state"):
                self._states_seen[topic] += 1
            elif topic == "health":
                self._seen_actors.add(msg.actor)
                self._health[msg.actor] = msg
            else:
                self._score_observation(msg)
            self._changed.set()

    def _score_observation(self, obs) -> None:
        cam = "left" if obs.source == "stereo" else "fisheye"
        truth = self._truth.get((cam, obs.t_ns))
        self.result.processed[cam] += 1
        if obs.source == "stereo":
            self.result.processed["right"] += 1
        if truth is None or not truth.ball_in_play or not obs.seen:
            return
        local = ball_in_robot_frame(truth)
        seen = np.array([obs.x_m, obs.y_m, obs.z_m])
        if obs.source == "stereo":
            head = self.cfg.robot.T_robot_head(0.0)[:3, 3]  # on the pan axis: the same for any pan
            dist = float(np.linalg.norm(local - head))
            self.result.stereo_errors.append((dist, float(np.linalg.norm(seen - local))))
        else:  # the fisheye measures a ball on the floor; in the air only its bearing holds (seed 4.4.3)
            dist = float(np.hypot(local[0], local[1]))
            err = float(np.hypot(*(seen[:2] - local[:2])))
            airborne = truth.ball_xyz_m[2] > self.cfg.field.ball_radius_m + AIRBORNE_M
            (self.result.fisheye_air_errors if airborne else self.result.fisheye_errors).append((dist, err))

    async def _until(self, cond, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while not cond():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            self._changed.clear()
            try:
                await asyncio.wait_for(self._changed.wait(), left)
            except asyncio.TimeoutError:
                return cond()
        return True

    # --- the match ----------------------------------------------------------------------

    async def run(self) -> MatchResult:
        t0 = T0_NS if self.lockstep else time.monotonic_ns()
        self._build_world(t0)
        self._open_devices()
        # the simulator's session routes: actor processes connect to it and reach each other through it
        bus = Bus(dataclasses.replace(self.cfg.bus, listen=(self.endpoint,), mode="router"))
        try:
            await self._start_stack(bus)
            wall0 = time.monotonic()
            await self._play(bus)
            self.result.wall_s = time.monotonic() - wall0
            await self._collect_health()
        finally:
            await self._shutdown(bus)
        return self.result

    async def _collect_health(self) -> None:
        await asyncio.sleep(min(1.5, self.cfg.launch.health_period_s * 1.5))
        self.result.health = {k: dataclasses.asdict(v) for k, v in self._health.items()}
        self.result.board_errors = {k: b.parser.counters.crc_errors for k, b in self.boards.items()}

    async def _shutdown(self, bus: Bus) -> None:
        for t in getattr(self, "actor_tasks", []):
            t.cancel()
        await asyncio.gather(*getattr(self, "actor_tasks", []), return_exceptions=True)
        if self.procs:
            await asyncio.to_thread(launch.stop_processes, self.procs)
        if hasattr(self, "_watcher"):
            self._watcher.cancel()
        for b in getattr(self, "boards", {}).values():
            b.close()
        for ring in getattr(self, "sensors", {}).values():
            ring.close()
        bus.close()

    async def _play(self, bus: Bus) -> None:
        period = int(1e9 / self.cfg.vision.frame_rate_hz)
        self._next = {"left": self.world.t_ns + period,
                      "right": self.world.t_ns + period + int(period * self._rng.uniform(0.2, 0.9)),
                      "fisheye": self.world.t_ns + period + period // 2}
        self._period = period
        self._last_left_ns = 0
        for i, shot in enumerate(self.shots):
            record = await self._play_shot(bus, i, shot)
            self.result.shots.append(record)
            if self.progress:
                self.progress(i + 1, len(self.shots), self.result)

    async def _play_shot(self, bus: Bus, index: int, shot) -> ShotRecord:
        w = self.world
        await self._run_for(bus, int(self.cfg.sim.pause_between_shots_s * 1e9))
        w.place_shot(shot)
        statics = w.obstacles()[1:]  # the oracle replays the shot without the keeper
        on = on_target(shot, self.cfg.field, statics, self.cfg.sim.shot_timeout_s)
        ref = ShotReferee(shot, w.t_ns, self.cfg.field, statics, target=on, timeout_s=self.cfg.sim.shot_timeout_s)
        rec = ShotRecord(index=index, kind=shot.kind, from_m=tuple(shot.from_m),
                         velocity_mps=tuple(shot.velocity_mps), on_target=on)
        outcome = None
        while outcome is None:
            events = await self._next_capture(bus)
            if not rec.ball_path or w.t_ns - rec.ball_path[-1][0] >= PATH_SAMPLE_NS:
                rec.ball_path.append((w.t_ns, w.ball.x_m, w.ball.y_m, w.ball.z_m))
                kx, ky, _ = self.keeper.pose()
                rec.keeper_path.append((w.t_ns, kx, ky))
            outcome = ref.update(w.t_ns, w.ball, events)
        rec.end, rec.outcome, rec.duration_s = outcome.reason, outcome.result, outcome.duration_s
        w.park_ball()
        return rec

    async def _run_for(self, bus: Bus, duration_ns: int) -> None:
        end = self.world.t_ns + duration_ns
        while self.world.t_ns < end:
            await self._next_capture(bus)

    async def _next_capture(self, bus: Bus):
        cam = min(self._next, key=self._next.get)
        t = self._next[cam]
        self._next[cam] += self._period
        if not self.lockstep:
            await asyncio.sleep(max(0.0, (t - time.monotonic_ns()) / 1e9))
            t = max(t, self.world.t_ns)  # the boards may have moved the world on meanwhile
        self.world.advance_to(t)
        await self._expose(bus, cam, t)
        return self.world.take_events()

    async def _expose(self, bus: Bus, cam: str, t: int) -> None:
        ring = self.sensors[cam]
        seq, slot, view = ring.begin_write()
        scene = self.world.scene()
        if cam == "fisheye":
            self.renderer.render_fisheye(scene, view)
        else:
            self.renderer.render_stereo(cam, scene, self.keeper.pan_rad(), self.keeper.pan_rate_radps(), view)
        ring.commit(seq, t)
        self._truth[(cam, t)] = self.world.truth()
        self.result.exposed[cam] += 1
        answer = {"right": ("stereo", self._last_left_ns), "fisheye": ("fisheye", t)}.get(cam)
        if cam == "left":
            self._last_left_ns = t
        counts = self._rx_counts()
        states_before = dict(self._states_seen)
        if self._local_clock is not None:
            self._local_clock.advance(t)
        bus.publish("sim_clock", SimClock(t_ns=t))
        wall = time.monotonic_ns()
        bus.publish("exposure", Exposure(camera=cam, seq=seq, t_ns=t), camera=cam)
        if answer is not None:
            if self.lockstep:
                await self._barrier(answer, t, wall, counts, states_before)
            else:
                self._pending[answer] = wall
        self._forget_old_truth(t)

    def _rx_counts(self) -> dict[str, int]:
        b = self.boards
        return {"wheel": b["wheel"].rx_counts[MsgType.SET_WHEEL_SPEEDS],
                "pan": b["pan"].rx_counts[MsgType.SET_PAN_TARGET],
                "kicker": b["kicker"].rx_counts[MsgType.FIRE]}

    async def _barrier(self, answer, t: int, wall_ns: int, counts: dict[str, int],
                       states_before: dict[str, int]) -> None:
        """Lockstep: wait until the stack answered this frame and its commands reached the boards."""
        timeout = self.cfg.sim.barrier_timeout_s
        if not await self._until(lambda: answer in self._decisions, timeout):
            self.result.lockstep_timeouts += 1
            log.warning("no decision for %s frame at t=%d within %.1fs", answer[0], answer[1], timeout)
            return
        decision = self._decisions.pop(answer)
        wheel, pan, kicker = self.boards["wheel"], self.boards["pan"], self.boards["kicker"]
        waits = [("wheel command", wheel.wait_rx(MsgType.SET_WHEEL_SPEEDS, counts["wheel"], timeout)),
                 ("pan command", pan.wait_rx(MsgType.SET_PAN_TARGET, counts["pan"], timeout))]
        if decision.kick != "none":
            waits.append(("kick command", kicker.wait_rx(MsgType.FIRE, counts["kicker"], timeout)))
        seen = dict(states_before)
        waits.append(("odometry and pan state", self._until(
            lambda: all(self._states_seen[k] > seen[k] for k in seen), timeout)))
        for what, wait in waits:
            if not await wait:
                self.result.lockstep_timeouts += 1
                log.warning("lockstep: no %s for the %s frame at t=%d within %.1fs (latest %s)",
                            what, answer[0], t, timeout, self._states_seen)
            elif what == "wheel command":
                self.result.latencies_ms.append((wheel.last_rx_wall_ns - wall_ns) / 1e6)

    def _realtime_latency(self, answer) -> None:
        """Realtime: the wheel command of a decision is the first SET after its frame."""
        wall = self._pending.pop(answer, None)
        self._decisions.pop(answer, None)
        if wall is None:
            return
        wheel = self.boards["wheel"]
        n = wheel.rx_counts[MsgType.SET_WHEEL_SPEEDS]

        async def measure() -> None:
            if wheel.last_rx_wall_ns is not None and wheel.last_rx_wall_ns > wall:
                self.result.latencies_ms.append((wheel.last_rx_wall_ns - wall) / 1e6)
            elif await wheel.wait_rx(MsgType.SET_WHEEL_SPEEDS, n, 1.0):
                self.result.latencies_ms.append((wheel.last_rx_wall_ns - wall) / 1e6)

        task = asyncio.get_running_loop().create_task(measure())
        self._measuring.add(task)  # keep a reference until it is done
        task.add_done_callback(self._measuring.discard)

    def _forget_old_truth(self, t: int) -> None:
        if len(self._truth) > 4096:
            horizon = t - 5_000_000_000
            self._truth = {k: v for k, v in self._truth.items() if k[1] >= horizon}
