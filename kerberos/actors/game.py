"""The game keeper actor: the coach's commands, applied once and in order; the game state.

It publishes the game state at once after a change, and once a second besides, so a planner
or a coach that starts later learns it. Its ``boot`` is a random id of this life of the
robot: commands must name it, so a replayed command from an earlier life does nothing. A
command it cannot take (another boot, a sequence number too far ahead) is refused at its
edge: counted in its health, logged at a bounded rate.
"""

from __future__ import annotations

import secrets

from kerberos.actors.base import Actor, Out, Refused
from kerberos.world.game import GameKeeper
from kerberos.world.messages import ID


class GameActor(Actor):
    name = "game"
    consumes = (("coach_cmd", {}),)
    produces = ("game_state",)
    tick_period_s = 1.0
    tick_in_lockstep = True

    def __init__(self, cfg) -> None:
        super().__init__(cfg)
        self.core = GameKeeper(boot=1 + secrets.randbelow(ID - 1))

    async def start(self, ctx) -> None:
        pass

    async def on_message(self, topic, msg, now_ns):
        refused = self.core.ledger.refused
        changed = self.core.on_command(msg)
        if self.core.ledger.refused > refused:
            raise Refused(f"coach command {msg.session}/{msg.seq} for boot {msg.boot}: not this robot's life, "
                          "or too far ahead")
        return [Out("game_state", self.core.state(now_ns))] if changed else []

    async def on_tick(self, now_ns):
        return [Out("game_state", self.core.state(now_ns))]
