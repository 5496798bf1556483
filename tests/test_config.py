"""Config: embedded defaults, TOML overrides, unknown keys are errors that name the key."""

import pytest

from kerberos import config
from kerberos.stack import registry


def test_defaults_need_no_file():
    c = config.load()
    assert c.field.length_m == 9.0 and c.field.goal_width_m == 2.0 and c.launch.clock == "lockstep"


def test_toml_overrides_and_types():
    c = config.load('[field]\nlength_m = 12\n[bus]\nlisten = ["tcp/127.0.0.1:7447"]\n')
    assert c.field.length_m == 12.0 and c.bus.listen == ("tcp/127.0.0.1:7447",)


@pytest.mark.parametrize("text, words", [
    ("[field]\nlenght_m = 9\n", "unknown config key 'field.lenght_m' (did you mean 'length_m'?)"),
    ("[feild]\nlength_m = 9\n", "unknown config key 'feild'"),
    ("[field]\nlength_m = 'long'\n", "field.length_m: expected float"),
    ("[launch]\nclock = 'fast'\n", "launch.clock"),
    ("[field]\ngoal_width_m = 6\n", "goal_width_m"),
    ("[field\n", "not valid TOML"),
])
def test_bad_config_names_the_key(text, words):
    with pytest.raises(config.ConfigError) as e:
        config.load(text)
    assert words in str(e.value)


def test_an_unknown_actor_is_refused_before_anything_starts():
    c = config.load("[launch]\nactors = ['rps', 'goalie']\n")
    with pytest.raises(config.ConfigError, match="unknown actor 'goalie'"):
        registry.resolve(c.launch.actors)


@pytest.mark.parametrize("text, words", [
    ("[sim]\nshots = 0\n", "sim.shots must be at least 1"),
    ("[vision]\nframe_rate_hz = 0\n", "frame_rate_hz"),
    ("[bus]\nconnect = ['xyz/127.0.0.1:7447']\n", "'xyz/127.0.0.1:7447' is not a zenoh endpoint"),
    ("[bus]\nlisten = ['127.0.0.1:7447']\n", "is not a zenoh endpoint"),
])
def test_values_that_cannot_work_are_refused(text, words):
    with pytest.raises(config.ConfigError, match=words):
        config.load(text)


def test_a_missing_config_file_is_named(tmp_path):
    with pytest.raises(config.ConfigError, match="nothere.toml"):
        config.load_file(tmp_path / "nothere.toml")


def test_toml_written_reads_back_the_same():
    c = config.load('[bus]\nconnect = ["tcp/127.0.0.1:7"]\n[rps.track]\nn_points = 7\n')
    assert config.load(config.dumps(config.to_dict(c))) == c


def test_round_trip_through_plain_data():
    c = config.load("[sim]\nshots = 3\n")
    assert config.build(config.KerberosConfig, config.to_dict(c), "") == c
