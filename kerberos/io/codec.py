"""msgpack wire format of the message dataclasses, with a validating decoder.

A message goes on the wire as a msgpack map of its field names to values. The decoder
checks every declared field for presence, type, range (``rng``), allowed values
(``choice``) and length, and ignores unknown keys, so a newer sender can add fields.

Error handling: ``decode`` raises ``DecodeError`` naming the field for any payload a peer
got wrong. Callers at the bus edge catch it, count it and drop the payload; an actor never
sees a bad message. ``encode`` checks the same rules and raises ``EncodeError`` naming the
field: a value out of range is the sender's bug and is caught at the sender, never sent.
"""

from __future__ import annotations

import dataclasses
import math
import re
import typing
from functools import cache

import msgpack

_MAX_PAYLOAD = 64 * 1024  # no message of ours comes near; bigger is malformed


class DecodeError(ValueError):
    """A payload that is not a valid message of the expected type."""


class EncodeError(ValueError):
    """A message we were about to send breaks its own schema (our bug, at the sender)."""


def encode(msg) -> bytes:
    """Pack a message dataclass into msgpack bytes (numpy scalars are converted).

    Raises EncodeError naming the field if a value is of the wrong kind, out of its range,
    not one of its choices or too long: exactly what ``decode`` would refuse.
    """
    out = {}
    for name, kind, check in _schema(type(msg)):
        value = getattr(msg, name)
        try:
            out[name] = check(name, kind(value))
        except (DecodeError, TypeError, ValueError, OverflowError) as exc:
            raise EncodeError(f"refusing to send {type(msg).__name__}.{name}={value!r}: {exc}") from None
    return msgpack.packb(out, use_bin_type=True)


def decode(cls, payload: bytes):
    """Unpack and validate ``payload`` as a ``cls`` message; raise DecodeError if invalid."""
    if len(payload) > _MAX_PAYLOAD:
        raise DecodeError(f"{cls.__name__}: payload of {len(payload)} bytes is too large")
    try:
        raw = msgpack.unpackb(payload, raw=False, use_list=False, strict_map_key=True,
                              max_bin_len=_MAX_PAYLOAD, max_str_len=_MAX_PAYLOAD)
    except Exception as exc:  # msgpack raises several unrelated types
        raise DecodeError(f"{cls.__name__}: not msgpack ({exc.__class__.__name__})") from None
    if not isinstance(raw, dict):
        raise DecodeError(f"{cls.__name__}: expected a map, got {type(raw).__name__}")
    values = {}
    for name, kind, check in _schema(cls):
        if name not in raw:
            raise DecodeError(f"{cls.__name__}.{name}: missing")
        values[name] = check(name, raw[name])
    return cls(**values)


def _as_int(v) -> int:
    return int(v)


def _as_float(v) -> float:
    return float(v)


def _as_bool(v) -> bool:
    return bool(v)


def _as_str(v) -> str:
    return str(v)


def _as_bytes(v) -> bytes:
    return bytes(v)


@cache
def _schema(cls) -> tuple:
    """(name, converter, checker) for every field of a message class, built once per class."""
    hints = typing.get_type_hints(cls)
    rows = []
    for f in dataclasses.fields(cls):
        t = hints[f.name]
        if typing.get_origin(t) is tuple and f.metadata.get("points"):  # ``messages.points``
            rows.append((f.name, _as_points, _points_checker(cls.__name__, f.metadata)))
            continue
        if typing.get_origin(t) is tuple:  # figures by name (``messages.named``)
            rows.append((f.name, _as_named, _named_checker(cls.__name__, f.metadata)))
            continue
        conv = {int: _as_int, float: _as_float, bool: _as_bool, str: _as_str, bytes: _as_bytes}[t]
        rows.append((f.name, conv, _checker(cls.__name__, t, f.metadata)))
    return tuple(rows)


def _as_named(v) -> tuple:
    return tuple((str(k), float(x)) for k, x in (v.items() if isinstance(v, dict) else v))


def _as_points(v) -> tuple:
    return tuple((float(x), float(y)) for x, y in v)


def _pairs_checker(cls_name: str, meta, array: str, entry: str, many: str, item):
    """A checker of an array of at most ``meta["max_entries"]`` pairs, each checked by
    ``item(where, a, b, lo, hi)``; ``array``, ``entry``, ``many`` name them in the errors."""
    lo, hi = meta["range"]
    most = meta["max_entries"]

    def check(name: str, v):
        where = f"{cls_name}.{name}"
        if not isinstance(v, (tuple, list)):
            raise DecodeError(f"{where}: expected an array of {array}, got {type(v).__name__}")
        if len(v) > most:
            raise DecodeError(f"{where}: more than {most} {many}")
        out = []
        for pair in v:
            if not isinstance(pair, (tuple, list)) or len(pair) != 2:
                raise DecodeError(f"{where}: an entry is not {entry}")
            out.append(item(where, *pair, lo, hi))
        return tuple(out)

    return check


def _number(where: str, x, lo: float, hi: float) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or not lo <= x <= hi:
        raise DecodeError(f"{where}: {x!r} is not a finite number within [{lo:g}, {hi:g}]")
    return float(x)


def _point(where: str, x, y, lo: float, hi: float) -> tuple[float, float]:
    return _number(where, x, lo, hi), _number(where, y, lo, hi)


def _points_checker(cls_name: str, meta):
    return _pairs_checker(cls_name, meta, "[x, y] points", "an [x, y] point", "points", _point)


_NAME_MAX = 32
_NAME = re.compile(r"^[a-z0-9_]+$")


def _figure(where: str, k, x, lo: float, hi: float) -> tuple[str, float]:
    if not isinstance(k, str) or len(k) > _NAME_MAX or not _NAME.match(k):
        raise DecodeError(f"{where}: {k!r} is not a lower_snake_case name of at most {_NAME_MAX}")
    return k, _number(f"{where}.{k}", x, lo, hi)


def _named_checker(cls_name: str, meta):
    return _pairs_checker(cls_name, meta, "[name, value] pairs", "a [name, value] pair", "entries", _figure)


def _checker(cls_name: str, t: type, meta):
    lo, hi = meta.get("range", (None, None))
    choices = meta.get("choices")
    max_len = meta.get("max_len", 256)

    def check(name: str, v):
        where = f"{cls_name}.{name}"
        if t is bool:
            if not isinstance(v, bool):
                raise DecodeError(f"{where}: expected bool, got {type(v).__name__}")
            return v
        if t is bytes:
            if not isinstance(v, bytes):
                raise DecodeError(f"{where}: expected bytes, got {type(v).__name__}")
            if len(v) > max_len:
                raise DecodeError(f"{where}: longer than {max_len} bytes")
            return v
        if t is str:
            if not isinstance(v, str):
                raise DecodeError(f"{where}: expected str, got {type(v).__name__}")
            if choices is not None and v not in choices:
                raise DecodeError(f"{where}: {v!r} is not one of {sorted(choices)}")
            if len(v) > max_len:
                raise DecodeError(f"{where}: longer than {max_len}")
            return v
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise DecodeError(f"{where}: expected {t.__name__}, got {type(v).__name__}")
        if t is int and not isinstance(v, int):
            raise DecodeError(f"{where}: expected int, got float")
        if t is float:
            v = float(v)
            if not math.isfinite(v):
                raise DecodeError(f"{where}: not finite")
        if lo is not None and not (lo <= v <= hi):
            raise DecodeError(f"{where}: {v} outside [{lo}, {hi}]")
        return v

    return check
