"""The one registry of actors: name, class and config section. Every other list derives from it.

B-Human style, the graph of what actors consume and produce is checked at start-up: a
consumed topic that no launched actor produces is an error, and so is a port whose device
can never be opened (a camera spec that cannot work).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from kerberos.actors.base import Actor, CameraPort
from kerberos.actors.coach_link import CoachLink
from kerberos.actors.controllers import DriveController, KickerController, PanController
from kerberos.actors.coordinator import CoordinatorActor
from kerberos.actors.game import GameActor
from kerberos.actors.grabber import Grabber
from kerberos.actors.locators import FisheyeLocator, StereoLocator
from kerberos.actors.planner import PlannerActor
from kerberos.actors.rps import RPSKeeper
from kerberos.errors import ConfigError, UserError
from kerberos.io import keys
from kerberos.io.cameras import check_camera_spec


@dataclass(frozen=True, slots=True)
class ActorSpec:
    """One actor of the stack: its name, its class, and the config section that shapes it."""

    name: str
    cls: type[Actor]
    section: str
    kwargs: tuple[tuple[str, Any], ...] = ()
    nice: int = 0  # its process's scheduling niceness with one process per actor (lower: sooner)

    def make(self, cfg) -> Actor:
        actor = self.cls(cfg, **dict(self.kwargs))
        if actor.name != self.name:
            raise RuntimeError(f"registry says {self.name!r}, the actor calls itself {actor.name!r}")
        return actor


# The controllers' loops run before vision when the cores are busy: their work is small and
# late is worse than never (seed 7.1). Needs root, CAP_SYS_NICE or LimitNICE (deploy/).
CONTROL_NICE = -10

REGISTRY: tuple[ActorSpec, ...] = (
    ActorSpec("grabber_left", Grabber, "devices", (("camera", "left"),)),
    ActorSpec("grabber_right", Grabber, "devices", (("camera", "right"),)),
    ActorSpec("grabber_fisheye", Grabber, "devices", (("camera", "fisheye"),)),
    ActorSpec("stereo_locator", StereoLocator, "vision"),
    ActorSpec("fisheye_locator", FisheyeLocator, "vision"),
    ActorSpec("rps", RPSKeeper, "rps"),
    ActorSpec("planner", PlannerActor, "planner"),
    ActorSpec("pan", PanController, "devices", nice=CONTROL_NICE),
    ActorSpec("kicker", KickerController, "devices", nice=CONTROL_NICE),
    ActorSpec("drive", DriveController, "drive", nice=CONTROL_NICE),
    ActorSpec("game", GameActor, "bus"),
    ActorSpec("coach_link", CoachLink, "bus"),
)
ACTOR_NAMES: tuple[str, ...] = tuple(s.name for s in REGISTRY)

# the coach beside the field (5.1.2): a remote actor on the same runtime
COACH_REGISTRY: tuple[ActorSpec, ...] = (
    ActorSpec("coordinator", CoordinatorActor, "coach"),
)
REGISTRIES = {"robot": REGISTRY, "coach": COACH_REGISTRY}


def spec(name: str, reg: tuple[ActorSpec, ...] = REGISTRY) -> ActorSpec:
    for s in reg:
        if s.name == name:
            return s
    raise ConfigError(f"launch.actors: unknown actor {name!r}; known: {', '.join(s.name for s in reg)}")


def resolve(names: tuple[str, ...] | list[str], reg: tuple[ActorSpec, ...] = REGISTRY) -> list[ActorSpec]:
    """The specs of ``names`` (empty: the whole stack), in registry order."""
    chosen = [spec(n, reg) for n in names] if names else list(reg)
    if len({s.name for s in chosen}) != len(chosen):
        raise ConfigError("launch.actors names an actor twice")
    return chosen


class GraphError(UserError):
    """The actor graph cannot work: a consumed topic nobody produces, a port that cannot open."""


def check_graph(specs: list[ActorSpec], cfg, side: str = "robot") -> list[Actor]:
    """Build each actor once and check the graph; returns the actors built (for reuse).

    ``side``: whose stack this is ("robot" or "coach"); a topic the other side produces
    (the coach's commands for a robot, the robots' views for a coach) comes over the link.
    """
    actors = [s.make(cfg) for s in specs]
    produced = {t for a in actors for t in a.produces}
    for a in actors:
        for topic, _ in a.consumes:
            t = keys.TOPICS[topic]
            if t.kind not in ("sensor", "command"):
                raise GraphError(f"actor {a.name} consumes device topic {topic!r}: declare a port instead")
            if topic not in produced and t.producer == side:  # "runner" topics: every runner publishes them
                raise GraphError(f"actor {a.name} consumes {topic!r} but no launched actor produces it")
        for port in a.ports.values():
            if isinstance(port, CameraPort):
                check_camera_spec(getattr(cfg.devices, f"camera_{port.camera}"))
    return actors
