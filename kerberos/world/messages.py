"""Messages between actors: frozen, slotted dataclasses with units in their field names.

``t_ns`` is always the capture time of the data a message is about (monotonic clock, or
simulation time in lockstep mode), never the time it was processed. Ranges given with
``rng`` are checked by the decoder in ``kerberos.io.codec``; a payload outside them is
dropped and counted, never handed to an actor.
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, field

import numpy as np

_BIG = 1e9
_T_MAX = 2**63 - 1


def rng(lo: float, hi: float, default=MISSING):
    """A dataclass field with a valid range, checked on decode."""
    return field(default=default, metadata={"range": (lo, hi)})


def choice(*values: str, default=MISSING):
    """A string field restricted to a set of values, checked on decode."""
    return field(default=default, metadata={"choices": frozenset(values)})


def flag():
    """A boolean field (no range)."""
    return field(metadata={})


def text(max_len: int = 64):
    """A free string field of bounded length."""
    return field(metadata={"max_len": max_len})


def named(max_entries: int = 32):
    """Figures by name, ``((name, value), ...)``: lower_snake_case names, finite values."""
    return field(default=(), metadata={"max_entries": max_entries, "range": (-_BIG * 1e3, _BIG * 1e3)})


def points(max_entries: int = 8, limit: float = 100.0):
    """Points in a plane, ``((x, y), ...)``, finite, each coordinate within +-``limit``."""
    return field(default=(), metadata={"max_entries": max_entries, "range": (-limit, limit), "points": True})


MAX_LINE_POINTS = 160


def pack_points_mm(xy_m) -> bytes:
    """Points (n, 2) in metres as little-endian int16 millimetres (within +-32.7 m)."""
    a = np.clip(np.rint(np.asarray(xy_m, np.float64).reshape(-1, 2) * 1000.0), -32767, 32767)
    return a.astype("<i2").tobytes()


def unpack_points_mm(data: bytes):
    """The (n, 2) float64 metres of ``pack_points_mm``; a trailing partial point is ignored."""
    n = len(data) // 4
    return np.frombuffer(data[:4 * n], "<i2").reshape(n, 2).astype(np.float64) / 1000.0


def POS():  # noqa: N802 - reads like a unit
    return rng(-100.0, 100.0)


def VEL():  # noqa: N802
    return rng(-50.0, 50.0)


def ANGLE():  # noqa: N802
    return rng(-10.0, 10.0)


def TIME():  # noqa: N802
    return rng(0, _T_MAX)


def SEQ():  # noqa: N802
    return rng(0, _T_MAX)


def VAR_M2():  # noqa: N802 - a variance (m^2, m^2/s^2), 0 when unknown
    return rng(0.0, 1e4, default=0.0)


def COV():  # noqa: N802 - a covariance (m^2/s)
    return rng(-1e4, 1e4, default=0.0)


CAMERAS = ("left", "right", "fisheye")
DRIVE_MODES = ("position", "fast", "stop", "halt")


def CAUSE_CAMERA(default=MISSING):  # noqa: N802
    """The camera of the newest frame behind a result; "none" for a result no frame caused."""
    return choice(*CAMERAS, "none", default=default)


# Where the RPS's ball came from: a camera, the team (the coach's forwarding), or its track alone.
BALL_SOURCES = ("stereo", "fisheye", "network", "prediction", "none")
# The planner's situations: the seed's table (6.2) and the project's (docs/decisions.md); idle when stopped.
SITUATIONS = ("unknown", "far", "close", "behind", "stuck", "shot", "idle")


# --- simulator devices (seen only by kerberos.io sim drivers and the sim itself) ---------

@dataclass(frozen=True, slots=True)
class SimClock:
    """Simulation time in lockstep mode; actors' clocks follow it."""

    t_ns: int = TIME()


@dataclass(frozen=True, slots=True)
class Exposure:
    """A simulated camera finished exposing a frame into its sensor ring."""

    camera: str = choice(*CAMERAS)
    seq: int = SEQ()
    t_ns: int = TIME()


# --- frames -----------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class FrameRef:
    """A frame written once into a camera's shared-memory ring; readers map it, no copy."""

    camera: str = choice(*CAMERAS)
    seq: int = SEQ()
    slot: int = rng(0, 1024)
    t_ns: int = TIME()
    width_px: int = rng(1, 8192)
    height_px: int = rng(1, 8192)


# --- perception -------------------------------------------------------------------------

MISS_REASONS = ("", "no_blob", "no_blob_left", "no_blob_right", "border", "pan_fast", "unsynced", "rays_apart",
                "implausible", "homing", "in_body", "in_air", "outside_lens", "pan_slip")


@dataclass(frozen=True, slots=True)
class BallObservation:
    """Where one ball locator saw the ball, in robot-local coordinates (seed 4.3.5, 4.4.2)."""

    source: str = choice("stereo", "fisheye")
    frame_seq: int = SEQ()
    t_ns: int = TIME()
    seen: bool = flag()
    x_m: float = POS()
    y_m: float = POS()
    z_m: float = POS()
    distance_m: float = rng(0.0, 100.0)
    bearing_rad: float = ANGLE()
    sigma_m: float = rng(0.0, 100.0)
    blob_area_px: int = rng(0, 10_000_000)
    disparity_px: float = rng(-10_000.0, 10_000.0)
    # the newest frame this observation was made from and its capture time: set by the
    # locator actor, which knows the frames (the pure locators leave "none")
    cause_camera: str = CAUSE_CAMERA(default="none")
    cause_seq: int = rng(0, _T_MAX, default=0)
    cause_t_ns: int = rng(0, _T_MAX, default=0)
    # why a frame gave no fix ("" when seen): for the statistics of misses
    miss: str = choice(*MISS_REASONS, default="")
    # stereo: how far the pan board's count is off the head (steps the stepper lost, seen by
    # the two cameras: kerberos.world.pan_check), as the locator knows it after this frame
    pan_offset_rad: float = rng(-10.0, 10.0, default=0.0)
    # fisheye: the robots seen in the same frame (seed 7.2: "the positions of other robots can be
    # very useful"), each the floor point of its footprint's centre, robot-local, nearest first
    obstacles_xy_m: tuple[tuple[float, float], ...] = points(8)
    # fisheye: floor points of the field's white lines in the same frame, robot-local (seed 4.4.1:
    # "the local view of the lines of the field", for the RPS's self-localisation): little-endian
    # int16 (x, y) pairs in millimetres, at most 160 (``pack_points_mm``; a tuple of tuples of
    # floats cost 1.1 ms to encode and decode, these bytes nothing)
    lines_xy_mm: bytes = field(default=b"", metadata={"max_len": 4 * MAX_LINE_POINTS})


@dataclass(frozen=True, slots=True)
class Odometry:
    """The keeper's pose from wheel odometry, integrated by the drive controller."""

    t_ns: int = TIME()
    x_m: float = POS()
    y_m: float = POS()
    theta_rad: float = ANGLE()
    v_mps: float = VEL()
    omega_radps: float = rng(-100.0, 100.0)
    left_mps: float = VEL()
    right_mps: float = VEL()


@dataclass(frozen=True, slots=True)
class PanState:
    """Stereo head pan as the pan board reported it, and the target last commanded.

    ``target_rad`` is what the board is moving to now; ``commanded_rad`` what the
    controller just sent, which the board takes up only after the actuation latency
    ``latency_ms`` (measured by the controller from the board's replies).
    """

    t_ns: int = TIME()
    angle_rad: float = ANGLE()
    rate_radps: float = rng(-100.0, 100.0)
    target_rad: float = ANGLE()
    commanded_rad: float = ANGLE()
    moving: bool = flag()
    homing: bool = flag()  # the board lost count and drives to its home switch: angle unknown
    latency_ms: float = rng(0.0, 1000.0, default=0.0)  # the board's command-to-motion latency, as measured


@dataclass(frozen=True, slots=True)
class KickerState:
    """Pneumatic kickers: remaining air and readiness."""

    t_ns: int = TIME()
    pressure_bar: float = rng(0.0, 20.0)
    kicks_fired: int = rng(0, 1_000_000)
    ready: bool = flag()


@dataclass(frozen=True, slots=True)
class WorldState:
    """The RPS (seed ch. 5) as published: merged ball, its track and the keeper itself."""

    t_ns: int = TIME()
    obs_source: str = choice("stereo", "fisheye", "none")
    obs_frame_seq: int = SEQ()
    ball_valid: bool = flag()
    ball_source: str = choice(*BALL_SOURCES)
    ball_x_m: float = POS()
    ball_y_m: float = POS()
    ball_z_m: float = POS()
    ball_vx_mps: float = VEL()
    ball_vy_mps: float = VEL()
    ball_vz_mps: float = VEL()
    ball_moving: bool = flag()
    ball_ttl_s: float = rng(-100.0, 100.0)
    ball_age_s: float = rng(0.0, 1e6)
    self_x_m: float = POS()
    self_y_m: float = POS()
    self_theta_rad: float = ANGLE()
    self_v_mps: float = VEL()
    pan_rad: float = ANGLE()  # the head's angle: the board's count less pan_offset_rad
    cause_camera: str = CAUSE_CAMERA()  # the newest frame behind the observation this state is for
    cause_seq: int = SEQ()
    cause_t_ns: int = TIME()
    # the ball's uncertainty at t_ns (seed 5.2's fit, per axis: the axes of its fits are
    # independent): variances of position and velocity and their covariance, and how long
    # the present track has been followed (it restarts at a kick or rebound) with how many points
    ball_var_x_m2: float = VAR_M2()
    ball_var_y_m2: float = VAR_M2()
    ball_var_z_m2: float = VAR_M2()
    ball_var_vx_m2ps2: float = VAR_M2()
    ball_var_vy_m2ps2: float = VAR_M2()
    ball_var_vz_m2ps2: float = VAR_M2()
    ball_cov_x_vx_m2ps: float = COV()
    ball_cov_y_vy_m2ps: float = COV()
    ball_cov_z_vz_m2ps: float = COV()
    ball_track_age_s: float = rng(0.0, 1e6, default=0.0)
    ball_track_points: int = rng(0, 1_000_000, default=0)
    pan_offset_rad: float = rng(-10.0, 10.0, default=0.0)  # the pan board's count less the head's angle
    # other robots on the field (the RPS's "evils" and "goods", 5.1: one list, no team told apart),
    # field coordinates, from the fisheye's newest frame while it is younger than rps.obstacle_ttl_s
    obstacles_xy_m: tuple[tuple[float, float], ...] = points(8)
    # the odometry's frame to the field's (kerberos.world.localization.OdometryFix, about the
    # keeper's home): the self pose above is corrected by it; the drive's targets are sent back
    # through it, into the frame the drive's odometry counts in
    odom_fix_x_m: float = rng(-100.0, 100.0, default=0.0)
    odom_fix_y_m: float = rng(-100.0, 100.0, default=0.0)
    odom_fix_theta_rad: float = rng(-10.0, 10.0, default=0.0)


# --- decisions and commands -------------------------------------------------------------



@dataclass(frozen=True, slots=True)
class Decision:
    """What the planner decided for one world state (seed ch. 6), for logs and the coach."""

    t_ns: int = TIME()
    obs_source: str = choice("stereo", "fisheye", "none")
    obs_frame_seq: int = SEQ()
    situation: str = choice(*SITUATIONS)
    target_x_m: float = POS()
    target_y_m: float = POS()
    intercept_t_s: float = rng(-1.0, 1000.0)
    kick: str = choice("none", "left", "right", "both")
    pan_target_rad: float = ANGLE()
    drive_mode: str = choice(*DRIVE_MODES)
    cause_camera: str = CAUSE_CAMERA()
    cause_seq: int = SEQ()
    cause_t_ns: int = TIME()


@dataclass(frozen=True, slots=True)
class DriveCommand:
    """Go to a point of the base line (planner to drive controller)."""

    t_ns: int = TIME()
    target_x_m: float = POS()
    target_y_m: float = POS()
    target_theta_rad: float = ANGLE()
    mode: str = choice(*DRIVE_MODES)  # "halt": wheels to zero at once (the coach's stop)
    max_speed_mps: float = rng(0.0, 10.0)
    cause_camera: str = CAUSE_CAMERA()  # the newest frame that caused this command (latency)
    cause_seq: int = SEQ()
    cause_t_ns: int = TIME()


@dataclass(frozen=True, slots=True)
class PanCommand:
    """Point the stereo head (planner to pan controller), robot-frame angle."""

    t_ns: int = TIME()
    target_rad: float = ANGLE()
    cause_camera: str = CAUSE_CAMERA()
    cause_seq: int = SEQ()
    cause_t_ns: int = TIME()
    # the board's count less the head's angle, as the cameras see it: the controller asks the
    # board for target_rad plus this, so that the head, not the count, points at the target
    count_offset_rad: float = rng(-10.0, 10.0, default=0.0)


@dataclass(frozen=True, slots=True)
class KickCommand:
    """Fire one or both pneumatic kickers (planner to kicker controller)."""

    t_ns: int = TIME()
    kicker: str = choice("left", "right", "both")
    duration_ms: int = rng(1, 1000)
    cause_camera: str = CAUSE_CAMERA()
    cause_seq: int = SEQ()
    cause_t_ns: int = TIME()


ACTOR_STATES = ("starting", "running", "waiting_device", "restarting", "stopped")


def COUNT():  # noqa: N802
    return rng(0, 2**62)


@dataclass(frozen=True, slots=True)
class ActorHealth:
    """Per-actor counters and state, published on a slow timer and on exit.

    ``state``: ``waiting_device`` while a device the actor reads is missing (named in
    ``device``); ``restarting`` between a crash and the restart. ``refused`` counts messages
    that broke the actor's invariants (refused at its edge, never raised). Latency is
    capture-to-serial-write of the commands this actor carried out (controllers only;
    0 samples elsewhere and in lockstep, where capture times are simulated).
    """

    t_ns: int = TIME()
    robot: str = text()
    actor: str = text()
    state: str = choice(*ACTOR_STATES)
    device: str = text(128)  # the device waited for, or "" when none is missing
    handled: int = COUNT()
    dropped_bad: int = COUNT()
    dropped_overflow: int = COUNT()
    refused: int = COUNT()
    frames_torn: int = COUNT()
    errors: int = COUNT()
    device_losses: int = COUNT()
    restarts: int = COUNT()
    last_error: str = text(200)
    latency_n: int = COUNT()
    latency_p50_ms: float = rng(0.0, 1e6)
    latency_p99_ms: float = rng(0.0, 1e6)
    # the actor's own counters and figures (the RPS keeper's fixes used and refused by reason,
    # a locator's pan offset...): ActorStats.extra, sorted by name
    figures: tuple[tuple[str, float], ...] = named()


# --- the coach (seed 5.1.2: the coordinator beside the field) ----------------------------

GAME_PHASES = ("playing", "stopped", "kickoff")
COACH_COMMANDS = ("start", "stop", "kickoff", "score")
ID = 2**62  # session ids, boot ids, sequence numbers: random or counted, below this


@dataclass(frozen=True, slots=True)
class CoachCommand:
    """A command of the coach to one robot (5.1.2: start, stop, game state).

    It is applied once, in the order of ``seq``, per coach ``session`` (a random id of the
    coach process), and only by the robot process whose ``boot`` id it names (from the
    robot's view), so a command replayed later, or into another life of the robot, does
    nothing. The coach sends it again until the robot's view acknowledges it.
    """

    t_ns: int = TIME()  # the coach's clock when it was first sent (for its own latency figures)
    session: int = rng(1, ID)
    seq: int = rng(1, ID)
    boot: int = rng(1, ID)
    command: str = choice(*COACH_COMMANDS)
    our_score: int = rng(0, 1000)  # the score the coordinator keeps (5.1.2), with "score"
    their_score: int = rng(0, 1000)


@dataclass(frozen=True, slots=True)
class GameState:
    """The game as this robot plays it: the phase the planner obeys and what it acknowledged.

    Without a coach a robot plays (``playing``); ``stopped`` holds the wheels at zero and
    fires no kicker until ``start``; ``kickoff`` drives to the base position.
    """

    t_ns: int = TIME()
    boot: int = rng(1, ID)  # this robot process's random id
    phase: str = choice(*GAME_PHASES)
    our_score: int = rng(0, 1000)
    their_score: int = rng(0, 1000)
    coach_session: int = rng(0, ID)  # the coach session last heard (0: none)
    acked_seq: int = rng(0, ID)  # every command of that session up to this one is applied
    applied: int = rng(0, ID)  # commands applied since the robot started, every session
    refused: int = rng(0, ID)  # commands refused: a replay, another boot, a gap too far ahead


@dataclass(frozen=True, slots=True)
class RobotView:
    """What a robot tells the coach, many times a second, fire and forget (5.1.2).

    ``t_ns`` is when the robot published it (its monotonic clock) and ``seq`` counts its
    views, so the coach can tell their age and how many the link lost.
    """

    t_ns: int = TIME()
    seq: int = SEQ()
    robot: str = text()
    boot: int = rng(1, ID)
    self_x_m: float = POS()
    self_y_m: float = POS()
    self_theta_rad: float = ANGLE()
    ball_valid: bool = flag()
    ball_source: str = choice(*BALL_SOURCES)
    ball_x_m: float = POS()
    ball_y_m: float = POS()
    ball_z_m: float = POS()
    ball_vx_mps: float = VEL()
    ball_vy_mps: float = VEL()
    ball_age_s: float = rng(0.0, 1e6)
    situation: str = choice(*SITUATIONS)
    target_x_m: float = POS()  # where the planner sends the keeper: the predicted track's crossing
    target_y_m: float = POS()
    intercept_t_s: float = rng(-1.0, 1000.0)
    left_mps: float = VEL()  # the wheels as the drive board measured them
    right_mps: float = VEL()
    kicks_fired: int = rng(0, 1_000_000)
    phase: str = choice(*GAME_PHASES)
    our_score: int = rng(0, 1000)
    their_score: int = rng(0, 1000)
    coach_session: int = rng(0, ID)
    acked_seq: int = rng(0, ID)
    applied: int = rng(0, ID)
    actors_running: int = rng(0, 64)
    actors_total: int = rng(0, 64)
    obstacles_xy_m: tuple[tuple[float, float], ...] = points(8)  # other robots its fisheye sees (field)


@dataclass(frozen=True, slots=True)
class TeamBall:
    """A ball another robot sees, forwarded by the coach (5.1.7: network information)."""

    t_ns: int = TIME()  # the coach's clock when it sent it
    from_robot: str = text()
    x_m: float = POS()
    y_m: float = POS()
    age_s: float = rng(0.0, 1e6)  # how old the sighting was when the coach sent it


@dataclass(frozen=True, slots=True)
class Thumbnail:
    """A small JPEG of a camera, about twice a second, only while a coach looks."""

    t_ns: int = TIME()
    camera: str = choice(*CAMERAS)
    jpeg: bytes = field(metadata={"max_len": 48_000})


ALL_MESSAGES = (SimClock, Exposure, FrameRef, BallObservation, Odometry, PanState, KickerState,
                WorldState, Decision, DriveCommand, PanCommand, KickCommand, ActorHealth,
                CoachCommand, GameState, RobotView, TeamBall, Thumbnail)
