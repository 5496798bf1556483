import json
import math

import pytest

from kerberos.sim.referee import on_target
from kerberos.sim.shots import ScenarioError, Shot, load_scenario, seeded_shots
from kerberos.world.field import FieldConfig

F = FieldConfig()
LINE = F.our_goal_line_x_m


def test_seeded_shots_are_the_same_for_the_same_seed_only():
    assert seeded_shots(20, 3) == seeded_shots(20, 3)
    assert seeded_shots(20, 3) != seeded_shots(20, 4)


def test_seeded_shots_follow_the_default_mix():
    shots = seeded_shots(200, 11)
    for s in shots:
        x, y, z = s.from_m
        assert 1.5 <= x - LINE <= 6.0 and abs(y) <= 2.0 and z == F.ball_radius_m
        assert s.velocity_mps[0] < 0  # towards our goal
        assert s.kind in ("ground", "lob")
        assert (s.velocity_mps[2] > 0) == (s.kind == "lob")
    ground = [s for s in shots if s.kind == "ground"]
    assert 0.6 < len(ground) / len(shots) < 0.8
    assert all(2.5 <= math.hypot(*s.velocity_mps[:2]) <= 5.5 for s in ground
               if s.from_m[0] - LINE < 4.0)  # far shots may be raised to reach the goal


def test_about_eighty_percent_of_seeded_shots_are_on_target_by_the_oracle():
    shots = seeded_shots(100, 2024)
    share = sum(on_target(s, F) for s in shots) / len(shots)
    assert 0.7 <= share <= 0.9


def test_load_scenario_accepts_the_format_and_text():
    doc = {"shots": [{"from_m": [-2.0, 0.5, 0.11], "velocity_mps": [-4, 0, 0]},
                     {"from_m": [-1.0, -1.0, 0.11], "velocity_mps": [-3.0, 0.5, 2.5]}]}
    shots = load_scenario(doc)
    assert shots[0] == Shot((-2.0, 0.5, 0.11), (-4.0, 0.0, 0.0), "scenario")
    assert load_scenario(json.dumps(doc)) == shots


GOOD = {"from_m": [-2.0, 0.5, 0.11], "velocity_mps": [-4.0, 0.0, 0.0]}


@pytest.mark.parametrize("doc,needle", [
    ({"shots": [GOOD], "extra": 1}, "'extra'"),
    ({}, "'shots'"),
    ({"shots": []}, "shots"),
    ({"shots": [GOOD, {**GOOD, "spin": [0, 0, 0]}]}, "shots[1]: unknown key 'spin'"),
    ({"shots": [{"from_m": [0, 0, 0.11]}]}, "shots[0]: missing key 'velocity_mps'"),
    ({"shots": [{**GOOD, "from_m": [0, 0]}]}, "shots[0].from_m must be a list of 3"),
    ({"shots": [GOOD, {**GOOD, "velocity_mps": [-4, "0", 0]}]}, "shots[1].velocity_mps[1]"),
    ({"shots": [{**GOOD, "velocity_mps": [True, 0, 0]}]}, "shots[0].velocity_mps[0]"),
    ({"shots": [{**GOOD, "from_m": [-6.0, 0, 0.11]}]}, "shots[0].from_m"),
    ({"shots": [{**GOOD, "from_m": [0, 2.6, 0.11]}]}, "outside the field"),
    ({"shots": [{**GOOD, "from_m": [0, 0, 0.0]}]}, "below the floor"),
    ({"shots": ["x"]}, "shots[0]"),
    ("{not json", "not valid JSON"),
])
def test_load_scenario_errors_name_the_bad_key(doc, needle):
    with pytest.raises(ScenarioError) as err:
        load_scenario(doc)
    assert needle in str(err.value)
