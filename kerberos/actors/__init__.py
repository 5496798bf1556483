"""The actors of Kerberos, one module each, and the registry that builds them by name."""

from __future__ import annotations


def make_actor(name: str, cfg):
    """Build the actor called ``name`` (see kerberos.config.ACTORS) from the config."""
    from kerberos.actors.controllers import DriveController, KickerController, PanController
    from kerberos.actors.grabber import Grabber
    from kerberos.actors.locators import FisheyeLocator, StereoLocator
    from kerberos.actors.planner import PlannerActor
    from kerberos.actors.rps import RPSKeeper

    if name.startswith("grabber_"):
        return Grabber(cfg, name.removeprefix("grabber_"))
    table = {"stereo_locator": StereoLocator, "fisheye_locator": FisheyeLocator, "rps": RPSKeeper,
             "planner": PlannerActor, "drive": DriveController, "pan": PanController,
             "kicker": KickerController}
    try:
        return table[name](cfg)
    except KeyError:
        raise ValueError(f"unknown actor {name!r}") from None
