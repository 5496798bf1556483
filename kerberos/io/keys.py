"""The one table of key expressions: ``kerberos/<robot>/<area>/<name>``.

Every topic has a message type, a kind and a priority:

- ``sensor`` topics feed inboxes that keep only the newest samples (drop oldest);
- ``command`` topics feed inboxes that keep order and count every drop;
- ``device`` topics are a device's own signals (the simulator's clock and exposures): no
  actor consumes them; the drivers behind an actor's ports and the runner's clock do;
- ``liveliness`` keys are zenoh liveliness tokens, one per running actor;
- priority and congestion control are zenoh's: sensors are dropped under congestion,
  commands block briefly rather than vanish;
- ``lossy`` topics cross the coach's wireless link (``kerberos/<robot>/coach/...``): sent
  best effort (on the link's UDP side, where there is one), dropped under congestion,
  never blocking, each sample standing on its own (docs/network.md). Their priorities are
  below every control topic's.

Subscribe with wildcards (``subscription``); never publish on one.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from kerberos.world import messages as m

NAME_RE = re.compile(r"^[a-z0-9_]+$")  # every part of a key: robot, camera, actor


@dataclass(frozen=True, slots=True)
class Topic:
    name: str
    key: str  # template with {robot} (and {camera}/{actor} where present)
    type: type | None  # None for liveliness tokens
    kind: str  # "sensor" | "command" | "device" | "liveliness"
    priority: str  # "real_time" | "interactive_high" | "data_high" | "data" | "data_low" | "background"
    depth: int = 4  # inbox depth for subscribers
    lossy: bool = False  # crosses the coach's link: best effort, never blocks
    producer: str = "robot"  # who publishes it: a robot's actors, the coach's, or every runner ("runner")


TOPICS: dict[str, Topic] = {t.name: t for t in (
    Topic("sim_clock", "kerberos/{robot}/sim/clock", m.SimClock, "device", "real_time", 1),
    Topic("exposure", "kerberos/{robot}/sim/exposure/{camera}", m.Exposure, "device", "data_high", 2),
    Topic("frame", "kerberos/{robot}/camera/{camera}/frame", m.FrameRef, "sensor", "data_high", 2),
    Topic("ball_stereo", "kerberos/{robot}/vision/stereo/ball", m.BallObservation, "sensor", "data_high", 4),
    Topic("ball_fisheye", "kerberos/{robot}/vision/fisheye/ball", m.BallObservation, "sensor", "data_high", 4),
    Topic("odometry", "kerberos/{robot}/drive/odometry", m.Odometry, "sensor", "data_high", 8),
    Topic("pan_state", "kerberos/{robot}/pan/state", m.PanState, "sensor", "data_high", 4),
    Topic("kicker_state", "kerberos/{robot}/kicker/state", m.KickerState, "sensor", "data", 2),
    Topic("world_state", "kerberos/{robot}/rps/state", m.WorldState, "sensor", "data_high", 4),
    Topic("decision", "kerberos/{robot}/plan/decision", m.Decision, "sensor", "data", 8),
    Topic("cmd_drive", "kerberos/{robot}/cmd/drive", m.DriveCommand, "command", "real_time", 8),
    Topic("cmd_pan", "kerberos/{robot}/cmd/pan", m.PanCommand, "command", "real_time", 8),
    Topic("cmd_kick", "kerberos/{robot}/cmd/kick", m.KickCommand, "command", "real_time", 8),
    Topic("health", "kerberos/{robot}/health/{actor}", m.ActorHealth, "sensor", "data_low", 16, producer="runner"),
    Topic("alive", "kerberos/{robot}/alive/{actor}", None, "liveliness", "data_low", producer="runner"),
    Topic("game_state", "kerberos/{robot}/game/state", m.GameState, "sensor", "data", 2),
    Topic("coach_view", "kerberos/{robot}/coach/view", m.RobotView, "sensor", "data_low", 32, lossy=True),
    Topic("thumbnail", "kerberos/{robot}/coach/thumbnail", m.Thumbnail, "sensor", "background", 1, lossy=True),
    Topic("team_ball", "kerberos/{robot}/coach/team_ball", m.TeamBall, "sensor", "data_low", 1, lossy=True,
          producer="coach"),
    Topic("coach_cmd", "kerberos/{robot}/coach/cmd", m.CoachCommand, "command", "data", 16, lossy=True,
          producer="coach"),
)}

ANY_ROBOT = "*"  # the robot part of a subscription that hears every robot (the coach)


def robot_of(key_expr: str) -> str:
    """The robot a concrete key belongs to: ``kerberos/<robot>/...``."""
    return key_expr.split("/", 2)[1]


def key(topic: str, robot: str, **parts: str) -> str:
    """The concrete key expression to publish on; every part must be lower_snake_case."""
    t = TOPICS[topic]
    for name, value in (("robot", robot), *parts.items()):
        if not NAME_RE.match(value):
            raise ValueError(f"key part {name}={value!r} must be lower_snake_case")
    return t.key.format(robot=robot, **parts)


def subscription(topic: str, robot: str, **parts: str) -> str:
    """A key expression to subscribe to; missing parts become ``*`` wildcards."""
    t = TOPICS[topic]
    fill = {p: parts.get(p, "*") for p in ("camera", "actor") if "{" + p + "}" in t.key}
    if robot != ANY_ROBOT and not NAME_RE.match(robot):
        raise ValueError(f"robot {robot!r} must be lower_snake_case")
    return t.key.format(robot=robot, **fill)
