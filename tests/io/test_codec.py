"""Every message type round-trips; bad payloads are refused with the field named."""

import dataclasses
import typing

import msgpack
import numpy as np
import pytest

from kerberos.io import codec
from kerberos.world import messages as m


def sample(cls):
    """A valid instance of ``cls`` with in-range values for every field."""
    hints = typing.get_type_hints(cls)
    values = {}
    for f in dataclasses.fields(cls):
        t = hints[f.name]
        if t is bool:
            values[f.name] = True
        elif t is str:
            choices = f.metadata.get("choices")
            values[f.name] = sorted(choices)[0] if choices else "grabber_left"
        elif t is bytes:
            values[f.name] = b"\xff\xd8 a small jpeg \x00\x01"
        elif typing.get_origin(t) is tuple and f.metadata.get("points"):  # points in a plane
            values[f.name] = ((1.5, -2.0), (0.25, 3.0))
        elif typing.get_origin(t) is tuple:  # figures by name
            values[f.name] = (("fixes_used", 3.0), ("pan_offset_deg", -1.5))
        else:
            lo, hi = f.metadata["range"]
            v = lo + (min(hi, lo + 10) - lo) * 0.5
            values[f.name] = int(v) if t is int else float(v)
    return cls(**values)


@pytest.mark.parametrize("cls", m.ALL_MESSAGES, ids=lambda c: c.__name__)
def test_round_trip(cls):
    msg = sample(cls)
    assert codec.decode(cls, codec.encode(msg)) == msg


CAUSE = dict(cause_camera="left", cause_seq=2, cause_t_ns=1)


def test_numpy_scalars_are_packed_as_python_numbers():
    msg = m.PanCommand(t_ns=np.int64(5), target_rad=np.float32(0.25), **CAUSE)
    assert codec.decode(m.PanCommand, codec.encode(msg)) == m.PanCommand(t_ns=5, target_rad=0.25, **CAUSE)


def test_unknown_keys_are_ignored():
    raw = msgpack.packb({"t_ns": 3, "target_rad": 0.1, "count_offset_rad": -0.2, "future_field": [1, 2], **CAUSE})
    assert codec.decode(m.PanCommand, raw) == m.PanCommand(t_ns=3, target_rad=0.1, count_offset_rad=-0.2, **CAUSE)


@pytest.mark.parametrize("msg, words", [
    (m.PanCommand(t_ns=1, target_rad=12.0, **CAUSE), "PanCommand.target_rad"),
    (m.PanCommand(t_ns=-5, target_rad=0.0, **CAUSE), "PanCommand.t_ns"),
    (m.PanCommand(t_ns=1, target_rad=float("inf"), **CAUSE), "not finite"),
    (m.PanCommand(t_ns=1, target_rad=0.0, cause_camera="top", cause_seq=0, cause_t_ns=0), "cause_camera"),
    (m.KickCommand(t_ns=1, kicker="left", duration_ms=5000, **CAUSE), "duration_ms"),
    (m.PanCommand(t_ns="soon", target_rad=0.0, **CAUSE), "t_ns"),
])
def test_a_bad_value_is_refused_at_the_sender(msg, words):
    with pytest.raises(codec.EncodeError, match=words):
        codec.encode(msg)


@pytest.mark.parametrize("payload, words", [
    (b"\xc1garbage", "not msgpack"),
    (msgpack.packb([1, 2]), "expected a map"),
    (msgpack.packb({"t_ns": 3}), "target_rad: missing"),
    (msgpack.packb({"t_ns": "3", "target_rad": 0.1}), "t_ns: expected int"),
    (msgpack.packb({"t_ns": 3, "target_rad": float("nan")}), "not finite"),
    (msgpack.packb({"t_ns": 3, "target_rad": 99.0}), "outside"),
    (msgpack.packb({"t_ns": -1, "target_rad": 0.0}), "outside"),
    (msgpack.packb({"t_ns": True, "target_rad": 0.0}), "expected int"),
    (b"\x00" * 70000, "too large"),
])
def test_bad_payloads_name_the_problem(payload, words):
    with pytest.raises(codec.DecodeError, match=words):
        codec.decode(m.PanCommand, payload)


def test_choice_fields_are_checked():
    raw = msgpack.packb({"t_ns": 1, "kicker": "middle", "duration_ms": 50})
    with pytest.raises(codec.DecodeError, match="kicker"):
        codec.decode(m.KickCommand, raw)


def test_bytes_fields_are_checked_both_ways():
    ok = m.Thumbnail(t_ns=1, camera="left", jpeg=b"\x00" * 100)
    assert codec.decode(m.Thumbnail, codec.encode(ok)) == ok
    with pytest.raises(codec.EncodeError, match="jpeg"):
        codec.encode(m.Thumbnail(t_ns=1, camera="left", jpeg=b"\x00" * 50_000))
    with pytest.raises(codec.DecodeError, match="jpeg: expected bytes"):
        codec.decode(m.Thumbnail, msgpack.packb({"t_ns": 1, "camera": "left", "jpeg": "text"}))


def _health(**kw):
    return m.ActorHealth(**{**dataclasses.asdict(sample(m.ActorHealth)), **kw})


def test_figures_by_name_round_trip_from_pairs_or_a_dict():
    msg = _health(figures=(("fixes_outside", 2.0), ("fixes_used", 140.0)))
    assert codec.decode(m.ActorHealth, codec.encode(msg)).figures == (("fixes_outside", 2.0), ("fixes_used", 140.0))
    assert codec.decode(m.ActorHealth, codec.encode(_health(figures={"homing": 1}))).figures == (("homing", 1.0),)


@pytest.mark.parametrize("figures, words", [
    ("used=3", "expected an array"),
    ([["used"]], "not a \\[name, value\\] pair"),
    ([["Used", 1]], "lower_snake_case"),
    ([["a/b", 1]], "lower_snake_case"),
    ([["x" * 40, 1]], "lower_snake_case"),
    ([["used", "3"]], "used: '3' is not a finite number"),
    ([["used", True]], "is not a finite number"),
    ([["used", float("inf")]], "is not a finite number"),
    ([[f"n{i}", i] for i in range(40)], "more than 32 entries"),
])
def test_bad_figures_are_refused_with_the_field_named(figures, words):
    raw = msgpack.unpackb(codec.encode(_health()))
    raw["figures"] = figures
    with pytest.raises(codec.DecodeError, match="ActorHealth.figures"):
        codec.decode(m.ActorHealth, msgpack.packb(raw))
    with pytest.raises(codec.DecodeError, match=words):
        codec.decode(m.ActorHealth, msgpack.packb(raw))


def test_a_figure_with_a_bad_name_is_refused_at_the_sender():
    with pytest.raises(codec.EncodeError, match="figures"):
        codec.encode(_health(figures=(("Fixes Used", 1.0),)))


def _fisheye(**kw):
    return m.BallObservation(**{**dataclasses.asdict(sample(m.BallObservation)), "source": "fisheye", **kw})


def test_points_round_trip():
    msg = _fisheye(obstacles_xy_m=((1.0, -2.5), (3, 4)))
    assert codec.decode(m.BallObservation, codec.encode(msg)).obstacles_xy_m == ((1.0, -2.5), (3.0, 4.0))
    assert codec.decode(m.BallObservation, codec.encode(_fisheye(obstacles_xy_m=()))).obstacles_xy_m == ()


@pytest.mark.parametrize("points, words", [
    ("1,2", "expected an array"),
    ([[1.0]], "not an \\[x, y\\] point"),
    ([[1.0, 2.0, 3.0]], "not an \\[x, y\\] point"),
    ([[1.0, "2"]], "'2' is not a finite number"),
    ([[1.0, float("nan")]], "nan is not a finite number"),
    ([[1.0, 500.0]], "500.0 is not a finite number within"),
    ([[True, 1.0]], "True is not a finite number"),
    ([[i, i] for i in range(9)], "more than 8 points"),
])
def test_bad_points_are_refused_with_the_field_named(points, words):
    raw = msgpack.unpackb(codec.encode(_fisheye()))
    raw["obstacles_xy_m"] = points
    with pytest.raises(codec.DecodeError, match="BallObservation.obstacles_xy_m") as err:
        codec.decode(m.BallObservation, msgpack.packb(raw))
    assert err.match(words)


def test_points_out_of_range_are_refused_at_the_sender():
    with pytest.raises(codec.EncodeError, match="obstacles_xy_m"):
        codec.encode(_fisheye(obstacles_xy_m=((0.0, 1e6),)))
