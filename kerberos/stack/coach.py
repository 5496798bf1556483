"""``kerberos coach`` and ``kerberos router``: the coach's side of the team network.

The coach is a remote actor (the coordinator) on the same runtime as a robot's: a
``LocalStack`` of the coach's registry on a bus that joins the robots, or the team's router.
With no endpoints given it joins every local match it finds in the user's runtime directory
(``kerberos.io.credentials``), with the local coach's credentials: a local match and a local
coach work together with no flags.

``kerberos router`` is a zenoh router for the team: robots and coaches connect to it and meet
there; it authenticates them and applies the access rules (``kerberos.io.acl``).
"""

from __future__ import annotations

import asyncio
import dataclasses
import json
import logging
import sys
from pathlib import Path

from kerberos.errors import UserError
from kerberos.io import credentials
from kerberos.io.bus import Bus
from kerberos.io.clock import MonotonicClock
from kerberos.stack.launch import LocalStack
from kerberos.stack.ports import parse_address

log = logging.getLogger(__name__)


def coach_bus(cfg, robot: str | None = None):
    """The coach's bus: as configured, or every local match (of ``robot``) with the local coach's credentials."""
    bus = cfg.bus
    if not bus.user and not bus.open:
        local = credentials.runtime_dir() / credentials.USERS_FILE
        if local.exists():  # this user's own matches are authenticated with these
            bus = dataclasses.replace(bus, user="coach", password_file=str(local))
    bus = dataclasses.replace(bus, start_over_if_unheard=True)  # a coach may start over; a robot never
    if bus.connect or bus.listen:
        return dataclasses.replace(bus, mode="peer")  # peer: a link to every endpoint, both sides of each
    matches = [m for m in credentials.local_matches() if robot is None or m["robot"] == robot]
    if not matches:
        which = f"of robot {robot!r} " if robot else ""
        raise UserError(f"no local match {which}is running, and no --connect ENDPOINT was given")
    endpoints = tuple(dict.fromkeys(ep for m in matches for ep in m["endpoints"]))
    log.info("coaching the local matches of %s", ", ".join(m["robot"] for m in matches))
    return dataclasses.replace(bus, mode="peer", connect=endpoints)


async def run_coach(cfg, json_path: Path | None = None) -> int:
    """Until a signal, or ``coach.duration_s``; then the headless report in ``json_path``."""
    if not cfg.coach.headless:
        parse_address(cfg.coach.http)  # a bad --http is named before anything else is tried
    cfg = dataclasses.replace(cfg, bus=coach_bus(cfg))
    async with Bus(cfg.bus) as bus:
        stack = LocalStack(cfg, bus, MonotonicClock(), side="coach")
        task = asyncio.create_task(stack.run(), name="coach")
        try:
            up = asyncio.create_task(stack.wait_up())
            await asyncio.wait({task, up}, return_when=asyncio.FIRST_COMPLETED)
            up.cancel()
            if task.done():
                task.result()  # the page could not be served: say why
            if not cfg.coach.headless:
                print(f"kerberos coach: the page is at http://{cfg.coach.http}/", file=sys.stderr, flush=True)
            if cfg.coach.duration_s > 0:
                done, _ = await asyncio.wait({task}, timeout=cfg.coach.duration_s)
                if task in done:
                    task.result()  # it failed: say why
            else:
                await task
        finally:
            task.cancel()
            await asyncio.gather(task, return_exceptions=True)
            actor = stack.supervisors[0].actor
            report = actor.core.report() if actor is not None else {}
            if json_path is not None:
                json_path.write_text(json.dumps({"robots": report}, indent=1) + "\n")
            for name, r in report.items():
                print(f"kerberos coach: {name}: {r['views']} views, {r['view_rate_hz']:.0f} a second, "
                      f"age p50 {r['view_age_p50_s'] * 1e3:.0f} ms p99 {r['view_age_p99_s'] * 1e3:.0f} ms; "
                      f"commands {r['commands_acked']}/{r['commands_sent']} acknowledged", file=sys.stderr)
    return 0


async def run_router(cfg) -> int:
    """A router for the team until a signal: robots and coaches meet here, authenticated."""
    bus_cfg = dataclasses.replace(cfg.bus, mode="router")
    if not bus_cfg.listen:
        raise UserError("kerberos router: give the endpoints to listen on (--listen or bus.listen)")
    if not (bus_cfg.users_file or bus_cfg.open):
        raise UserError("kerberos router: bus.users_file is needed to authenticate robots and coaches "
                        "(or bus.open = true to serve anyone)")
    if bus_cfg.users_file:
        bus_cfg = dataclasses.replace(bus_cfg, acl=True)
    else:
        log.warning("the router serves without authentication (bus.open): anyone who reaches it may command robots")
    async with Bus(bus_cfg):
        print(f"kerberos router: listening on {', '.join(bus_cfg.listen)}", file=sys.stderr, flush=True)
        await asyncio.Event().wait()
    return 0
