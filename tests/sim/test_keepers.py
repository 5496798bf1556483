"""Which keeper plays: the stack with the seed's or the project's decisions, or the oracle."""

import pytest

from kerberos import cli, config
from kerberos.bench.saves import bench_config
from kerberos.errors import UserError
from kerberos.sim.keepers import KEEPERS, stack_overrides


def test_the_stack_keepers_differ_only_in_their_decisions():
    seed = config.load(None, stack_overrides("seed"))
    project = config.load(None, stack_overrides("project"))
    assert seed.planner.behaviour == "seed" and project.planner.behaviour == "project"
    for section in ("rps", "drive", "vision", "robot", "field", "devices"):
        assert getattr(seed, section) == getattr(project, section), section
    assert set(KEEPERS) == {"seed", "project", "oracle"}
    with pytest.raises(UserError, match="oracle"):
        stack_overrides("oracle")


def test_a_bench_config_has_the_suites_seed_no_flank_robots_and_a_robot_of_its_own():
    cfg = bench_config(9, "seed", "bench_saves_seed_x")
    assert (cfg.sim.seed, cfg.sim.opponents, cfg.bus.robot, cfg.planner.behaviour) == (9, 0, "bench_saves_seed_x", "seed")


def test_kerberos_sim_refuses_an_unknown_keeper(capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main(["sim", "--keeper", "goalie", "--quiet"])
    assert stop.value.code == 2 and "--keeper" in capsys.readouterr().err
