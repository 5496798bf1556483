"""Configuration: TOML with embedded defaults; an unknown key is an error naming the key.

Every section is a frozen dataclass; a file only states what differs from the defaults.
A simulated match is just another deploy file (``deploy/sim.toml``), the robot another
(``deploy/robot.toml``).
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import tomllib
import typing
from dataclasses import dataclass
from dataclasses import field as _field
from pathlib import Path
from typing import Any

from kerberos.errors import ConfigError
from kerberos.io.link import BusConfig
from kerberos.world.coordinator import CoordinatorConfig
from kerberos.world.drive import DriveConfig
from kerberos.world.field import FieldConfig
from kerberos.world.planner import PlannerConfig
from kerberos.world.robot import RobotConfig
from kerberos.world.rps import RPSConfig

@dataclass(frozen=True, slots=True)
class DevicesConfig:
    """Where each device is: ``sim`` (the simulator's, found by name) or a real path."""

    camera_left: str = "sim"
    camera_right: str = "sim"
    camera_fisheye: str = "sim"
    wheel_port: str = "sim"
    pan_port: str = "sim"
    kicker_port: str = "sim"
    baudrate: int = 115200
    camera_pixel_format: str = ""  # V4L2 fourcc for the real cameras ("MJPG", "YUYV"); "" = driver's


@dataclass(frozen=True, slots=True)
class VisionConfig:
    stereo_min_area_px: int = 6
    fisheye_min_area_px: int = 3
    stereo_min_roundness: float = 45.0
    fisheye_min_roundness: float = 40.0
    fisheye_robots: bool = True  # the fisheye also finds the other robots (black), for the RPS and planner
    ring_slots: int = 4
    frame_rate_hz: float = 25.0  # the cameras' (seed 4.3.5: 25 Hz), set on real cameras at open
    stereo_calibration: str = ""  # `kerberos calibrate stereo` file; empty: the nominal rig of RobotConfig
    color_table: str = ""  # `kerberos calibrate colors` file; empty: the default HSV table
    ball_classifier: str = ""  # `kerberos calibrate ball` file; empty: the seed's best ball blob
    fisheye_calibration: str = ""  # `kerberos calibrate fisheye` file (polar or opencv model); empty: the drawing's

    def __post_init__(self) -> None:
        if not 1.0 <= self.frame_rate_hz <= 1000.0:
            raise ConfigError(f"vision.frame_rate_hz must be within 1..1000, got {self.frame_rate_hz}")

    @property
    def frame_period_ns(self) -> int:
        """The one statement of the cameras' frame period: 1 / frame_rate_hz."""
        return round(1e9 / self.frame_rate_hz)


@dataclass(frozen=True, slots=True)
class LaunchConfig:
    clock: str = "lockstep"  # or "realtime"
    processes: bool = False  # one process per actor
    actors: tuple[str, ...] = ()  # empty: every actor of the registry (kerberos.stack.registry)
    health_period_s: float = 1.0
    restart_limit: int = 5  # more crashes of one actor than this within the window: give up
    restart_window_s: float = 60.0
    watchdog_window_s: float = 1.0  # the control loop is alive if each stage acted this recently

    def __post_init__(self) -> None:
        if self.clock not in ("lockstep", "realtime"):
            raise ConfigError(f"launch.clock must be 'lockstep' or 'realtime', got {self.clock!r}")
        for name in ("health_period_s", "restart_window_s", "watchdog_window_s"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"launch.{name} must be positive, got {getattr(self, name)}")


@dataclass(frozen=True, slots=True)
class SimConfig:
    shots: int = 20
    seed: int = 7
    latency_ms: float = 40.0  # modelled frame-to-actuator latency in lockstep mode
    physics_dt_ms: float = 2.0
    shot_timeout_s: float = 6.0
    pause_between_shots_s: float = 1.0
    noise_sigma: float = 6.0
    opponents: int = 2  # robots standing on the field besides the shooter
    barrier_timeout_s: float = 5.0
    pan_miscount_rate: float = 0.0  # chance per pan command that the stepper board loses count (7.1)
    stack_wait_s: float = 60.0  # the stack's actors must all report within this
    scenario: str = ""  # path of a JSON scenario; empty: the seeded shot mix
    tolerances: bool = True  # the hall's robot differs from the drawing by a real build's errors (sim.tolerances)
    robot_seed: int = 2001  # which build: the same robot whatever the match's seed
    light: bool = True  # the hall's light varies (brightness, colour temperature, unevenness), seeded per match
    # what the stack is told of this robot and light (kerberos.sim.team_calibration): "auto", calibrated as a
    # team does (the shipped files of build 2001, else calibrated at the start); "none", vision.* as they are
    calibration: str = "auto"
    # the keeper put down this far off its base position (a seeded direction) and turned this much:
    # what odometry alone never learns (seed 4.4.1); 0 by default, so that the suites stay as they were
    placement_error_m: float = 0.0
    placement_error_deg: float = 0.0

    def __post_init__(self) -> None:
        if self.placement_error_m < 0 or self.placement_error_m > 1.0 or abs(self.placement_error_deg) > 45.0:
            raise ConfigError("sim.placement_error_m must be in [0, 1] and sim.placement_error_deg within +-45, got "
                              f"{self.placement_error_m}, {self.placement_error_deg}")
        if self.shots < 1:
            raise ConfigError(f"sim.shots must be at least 1, got {self.shots}")
        if self.calibration not in ("auto", "none"):
            raise ConfigError(f"sim.calibration must be 'auto' or 'none', got {self.calibration!r}")


@dataclass(frozen=True, slots=True)
class CoachConfig:
    """The coach beside the field (``kerberos coach``)."""

    http: str = "127.0.0.1:8080"  # where its page is served
    headless: bool = False  # no page: for measurements (--headless --duration --json)
    duration_s: float = 0.0  # headless: stop after this long (0: until a signal)
    command_every_s: float = 0.0  # headless: a harmless command (the score) this often, to measure commands
    coordinator: CoordinatorConfig = _field(default_factory=CoordinatorConfig)


@dataclass(frozen=True, slots=True)
class KerberosConfig:
    bus: BusConfig = _field(default_factory=BusConfig)
    launch: LaunchConfig = _field(default_factory=LaunchConfig)
    devices: DevicesConfig = _field(default_factory=DevicesConfig)
    field: FieldConfig = _field(default_factory=FieldConfig)
    robot: RobotConfig = _field(default_factory=RobotConfig)
    vision: VisionConfig = _field(default_factory=VisionConfig)
    rps: RPSConfig = _field(default_factory=RPSConfig)
    planner: PlannerConfig = _field(default_factory=PlannerConfig)
    drive: DriveConfig = _field(default_factory=DriveConfig)
    sim: SimConfig = _field(default_factory=SimConfig)
    coach: CoachConfig = _field(default_factory=CoachConfig)


def load(text: str | None = None, overrides: dict[str, Any] | None = None) -> KerberosConfig:
    """Defaults, then the TOML ``text``, then ``overrides`` (``{"sim.shots": 5}`` style)."""
    data: dict[str, Any] = {}
    if text:
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"config is not valid TOML: {exc}") from None
    for dotted, value in (overrides or {}).items():
        section, _, name = dotted.partition(".")
        data.setdefault(section, {})[name] = value
    return build(KerberosConfig, data, "")


def load_file(path, overrides: dict[str, Any] | None = None) -> KerberosConfig:
    """``load`` of a TOML file; a file that cannot be read is a ConfigError naming it."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ConfigError(f"config file {path}: {exc.strerror or exc}") from None
    return load(text, overrides)


def to_dict(cfg) -> dict[str, Any]:
    """A config as plain data (for handing to child processes as JSON)."""
    return {f.name: (to_dict(v) if dataclasses.is_dataclass(v := getattr(cfg, f.name)) else
                     list(v) if isinstance(v, tuple) else v) for f in dataclasses.fields(cfg)}


def build(cls, data: dict[str, Any], where: str):
    """Build dataclass ``cls`` from ``data``; unknown or mistyped keys raise ConfigError."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where or 'config'}: expected a table, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    kwargs = {}
    for k, v in data.items():
        path = f"{where}.{k}" if where else k
        if k not in names:
            near = difflib.get_close_matches(k, names, n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise ConfigError(f"unknown config key {path!r}{hint}")
        kwargs[k] = _value(hints[k], v, path)
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where or 'config'}: {exc}") from None


def _value(t, v, path: str):
    if dataclasses.is_dataclass(t):
        return build(t, v, path)
    origin = typing.get_origin(t)
    if origin is tuple:
        if not isinstance(v, (list, tuple)):
            raise ConfigError(f"{path}: expected a list, got {type(v).__name__}")
        args = typing.get_args(t)
        item_t = args[0]
        if len(args) > 1 and args[1] is not Ellipsis and len(args) != len(v):
            raise ConfigError(f"{path}: expected {len(args)} values, got {len(v)}")
        return tuple(_value(item_t, x, f"{path}[{i}]") for i, x in enumerate(v))
    if t is float and isinstance(v, int) and not isinstance(v, bool):
        return float(v)
    if t in (int, float, str, bool) and (not isinstance(v, t) or (t is int and isinstance(v, bool))):
        raise ConfigError(f"{path}: expected {t.__name__}, got {type(v).__name__} {v!r}")
    return v


def dumps(sections: dict[str, dict[str, Any]], comment: str = "") -> str:
    """TOML text of ``{section: {key: value}}``: str, int, float, bool, lists of them and
    nested tables (``[rps.track]``); None (a default meaning "derived") is left out."""
    lines = [f"# {c}" for c in comment.splitlines()]

    def table(name: str, values: dict) -> None:
        lines.append(f"\n[{name}]")
        lines.extend(f"{k} = {_toml_value(v)}" for k, v in values.items() if v is not None and not isinstance(v, dict))
        for k, v in values.items():
            if isinstance(v, dict):
                table(f"{name}.{k}", v)

    for section, values in sections.items():
        table(section, values)
    return "\n".join(lines).lstrip("\n") + "\n"


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a TOML basic string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")
