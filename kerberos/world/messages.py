"""Messages between actors: frozen, slotted dataclasses with units in their field names.

``t_ns`` is always the capture time of the data a message is about (monotonic clock, or
simulation time in lockstep mode), never the time it was processed. Ranges given with
``rng`` are checked by the decoder in ``kerberos.io.codec``; a payload outside them is
dropped and counted, never handed to an actor.
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, field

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


def CAUSE_CAMERA(default=MISSING):  # noqa: N802
    """The camera of the newest frame behind a result; "none" for a result no frame caused."""
    return choice(*CAMERAS, "none", default=default)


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
    controller just sent, which the board may take up only after the actuation latency.
    """

    t_ns: int = TIME()
    angle_rad: float = ANGLE()
    rate_radps: float = rng(-100.0, 100.0)
    target_rad: float = ANGLE()
    commanded_rad: float = ANGLE()
    moving: bool = flag()
    homing: bool = flag()  # the board lost count and drives to its home switch: angle unknown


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
    ball_source: str = choice("stereo", "fisheye", "prediction", "none")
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
    pan_rad: float = ANGLE()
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


# --- decisions and commands -------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class Decision:
    """What the planner decided for one world state (seed ch. 6), for logs and the coach."""

    t_ns: int = TIME()
    obs_source: str = choice("stereo", "fisheye", "none")
    obs_frame_seq: int = SEQ()
    situation: str = choice("unknown", "far", "close", "behind", "stuck", "shot", "idle")
    target_x_m: float = POS()
    target_y_m: float = POS()
    intercept_t_s: float = rng(-1.0, 1000.0)
    kick: str = choice("none", "left", "right", "both")
    pan_target_rad: float = ANGLE()
    drive_mode: str = choice("position", "fast", "stop")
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
    mode: str = choice("position", "fast", "stop")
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


ALL_MESSAGES = (SimClock, Exposure, FrameRef, BallObservation, Odometry, PanState, KickerState,
                WorldState, Decision, DriveCommand, PanCommand, KickCommand, ActorHealth)
