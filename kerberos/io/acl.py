"""Who may do what on a robot's bus: zenoh access control, derived from the key table.

Two roles, by authenticated user name (zenoh's usrpwd; no credentials, no session at all):

- ``robot``: the robot's own processes (and the simulated hall's): everything on
  ``kerberos/**`` except putting on the simulator's device keys (clock, exposures), which in a
  simulated match only the simulator itself, the router, may put on;
- ``coach``: put on the coach's command and team-ball keys; subscribe to a robot's sensor
  topics (its view for the coach, health, decisions, world state ...) and its actors'
  liveliness, but never to a command topic (a blocking publisher must never wait on the
  wireless) nor to the simulator's keys.

Anything else is denied. A subscriber declared outside what a role may read is denied as a
declaration, so it receives nothing.
"""

from __future__ import annotations

from kerberos.io import keys

ROLES = ("robot", "coach")
_ALL_MESSAGES = ["put", "delete", "declare_subscriber", "query", "reply", "declare_queryable",
                 "liveliness_token", "liveliness_query", "declare_liveliness_subscriber"]


def pattern(topic: str) -> str:
    """The key expression of every robot's ``topic`` (all parts wild)."""
    t = keys.TOPICS[topic]
    return t.key.format(robot="*", camera="*", actor="*")


def _rule(rid: str, messages: list[str], flows: list[str], key_exprs: list[str], permission: str = "allow") -> dict:
    return {"id": rid, "messages": messages, "flows": flows, "permission": permission, "key_exprs": key_exprs}


def rules() -> dict:
    """zenoh's ``access_control`` section for a router that robots and coaches join."""
    device = [pattern(n) for n, t in keys.TOPICS.items() if t.kind == "device"]
    readable = [pattern(n) for n, t in keys.TOPICS.items() if t.kind == "sensor" and t.key.startswith("kerberos/")]
    writable = [pattern("coach_cmd"), pattern("team_ball")]
    alive = [pattern("alive")]
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": [
            _rule("robot_all", _ALL_MESSAGES, ["ingress", "egress"], ["kerberos/**"]),
            _rule("robot_no_sim_puts", ["put", "delete"], ["ingress"], device, "deny"),
            _rule("coach_puts", ["put"], ["ingress"], writable),
            # the robot's subscription to them must reach the coach, or its publishers, seeing
            # no subscriber, would never send
            _rule("coach_puts_wanted", ["declare_subscriber"], ["egress"], writable),
            _rule("coach_reads", ["declare_subscriber"], ["ingress"], readable),
            _rule("coach_receives", ["put"], ["egress"], readable),
            _rule("coach_liveliness", ["declare_liveliness_subscriber", "liveliness_query"], ["ingress"], alive),
            _rule("coach_liveliness_out", ["liveliness_token", "reply"], ["egress"], alive),
        ],
        "subjects": [{"id": role, "usernames": [role]} for role in ROLES],
        "policies": [
            {"id": "robot", "rules": ["robot_all", "robot_no_sim_puts"], "subjects": ["robot"]},
            {"id": "coach", "rules": ["coach_puts", "coach_puts_wanted", "coach_reads", "coach_receives",
                                      "coach_liveliness", "coach_liveliness_out"], "subjects": ["coach"]},
        ],
    }
