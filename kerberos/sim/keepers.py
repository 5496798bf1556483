"""The keepers a simulated match can be played by (``kerberos sim --keeper``, ``kerberos bench saves``).

``seed`` and ``project`` are the same stack with different planner behaviours (config
overrides, applied like any other); ``oracle`` replaces the stack with the simulator's
oracle keeper (``kerberos.sim.oracle``), which needs no cameras.
"""

from __future__ import annotations

from kerberos.errors import UserError

KEEPERS = ("seed", "project", "oracle")
STACK_OVERRIDES: dict[str, dict[str, object]] = {
    "seed": {"planner.behaviour": "seed"},  # the decisions of the seed's chapter 6 as written
    "project": {},  # the defaults: the project's decisions
}


def stack_overrides(keeper: str) -> dict[str, object]:
    """The config overrides (``{"section.key": value}``) that make the stack keeper ``keeper``."""
    if keeper not in STACK_OVERRIDES:
        raise UserError(f"keeper {keeper!r} is not a stack keeper (one of {', '.join(STACK_OVERRIDES)})")
    return dict(STACK_OVERRIDES[keeper])
