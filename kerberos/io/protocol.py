"""Serial protocol of the keeper's three boards (seed 2.3.5): a sans-IO codec.

The wheel board, the stereo head's pan stepper board and the pneumatic kicker board
(all by Flavio Cappelli in the seed) speak the same framing on their own serial line.
Every frame, little-endian, is::

    A5 5A | LEN u8 | SEQ u8 | TYPE u8 | PAYLOAD (LEN bytes) | CRC u16

CRC is CRC-16/CCITT-FALSE over LEN..PAYLOAD. The host sends requests; the board answers
each with exactly one reply carrying the same SEQ: a status (reply types have bit 7 set)
or a NAK with a reason. See docs/protocol.md for the byte tables.

This module does no I/O and reads no clock; ``kerberos.io.serial_link`` (host) and
``kerberos.sim.boards`` (simulated boards) wrap it.

Error handling
--------------
* The peer misbehaved -> :class:`PeerError`. Here that is :class:`ProtocolError` (a
  frame whose payload does not match its type, a reply of an unexpected type). Line
  noise (bad CRC, oversize LEN, garbage) never raises: the parser counts it and
  resynchronises. The link adds ``BoardTimeout`` and ``BoardNak``.
* Our bug -> ``ValueError``: encoding a value that does not fit its field, a SEQ out
  of 0..255, a payload longer than :data:`MAX_PAYLOAD`. Callers must not catch it.
"""

from __future__ import annotations

import binascii
import struct
from dataclasses import dataclass, fields
from enum import IntEnum
from typing import ClassVar, TypeVar

SYNC = b"\xa5\x5a"
HEADER_LEN = 5  # SYNC(2) LEN SEQ TYPE
CRC_LEN = 2
# Largest payload of any message is 17 bytes (WHEEL_STATUS; PAN_STATUS 16); a tight bound means a
# garbage "header" can hold back a good frame behind it by at most this many bytes.
MAX_PAYLOAD = 32
MAX_FRAME = HEADER_LEN + MAX_PAYLOAD + CRC_LEN
MAX_BOARD_ID = 16


class MsgType(IntEnum):
    """Frame TYPE byte. Requests host->board are < 0x80, replies have bit 7 set."""

    PING = 0x01
    GET_STATUS = 0x02
    SET_WHEEL_SPEEDS = 0x10
    SET_PAN_TARGET = 0x11
    FIRE = 0x12
    HOME_PAN = 0x13
    PONG = 0x81
    WHEEL_STATUS = 0x90
    PAN_STATUS = 0x91
    KICKER_STATUS = 0x92
    NAK = 0xFF


class NakReason(IntEnum):
    """Why a board refused to act on a request."""

    UNKNOWN_TYPE = 1  # this board does not implement that TYPE
    BAD_LENGTH = 2  # payload length does not match the TYPE
    BAD_VALUE = 3  # a field is out of the board's range


class PeerError(Exception):
    """The board or the line misbehaved; retrying or reporting is the right response."""


class ProtocolError(PeerError):
    """A well-framed message whose content does not fit the protocol."""


def crc16_ccitt_false(data: bytes | bytearray) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final xor).

    binascii's crc_hqx is exactly this polynomial unreflected, in C; the check value
    of b"123456789" is 0x29B1.
    """
    return binascii.crc_hqx(data, 0xFFFF)


# --- frames --------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class Frame:
    """One checked frame. ``type`` is an int so unknown TYPE bytes survive parsing."""

    seq: int
    type: int
    payload: bytes


def encode_frame(seq: int, type_: int, payload: bytes = b"") -> bytes:
    """Bytes on the wire for one frame. Raises ValueError on out-of-range arguments."""
    if not 0 <= seq <= 0xFF or not 0 <= type_ <= 0xFF:
        raise ValueError(f"seq {seq} / type {type_} must be 0..255")
    if len(payload) > MAX_PAYLOAD:
        raise ValueError(f"payload of {len(payload)} bytes > MAX_PAYLOAD {MAX_PAYLOAD}")
    body = bytes((len(payload), seq, type_)) + payload
    return SYNC + body + crc16_ccitt_false(body).to_bytes(2, "little")


@dataclass(slots=True)
class ParserCounters:
    """What the parser saw. ``garbage_bytes`` counts every byte skipped while hunting
    for SYNC; ``resyncs`` counts the hunts (one per run of skipped bytes)."""

    frames_ok: int = 0
    crc_errors: int = 0
    oversize: int = 0  # headers with LEN > MAX_PAYLOAD
    false_headers: int = 0  # headers given up because a good frame began inside them
    resyncs: int = 0
    garbage_bytes: int = 0


_GOOD, _WAIT, _SKIP = range(3)


class FrameParser:
    """Incremental frame parser that resynchronises on garbage.

    It scans for SYNC, rejects a LEN above MAX_PAYLOAD, and checks the CRC. On a bad
    LEN or CRC it skips ONE byte and rescans, so a good frame hidden after (or inside)
    garbage is still found. A header still waiting for its bytes is given up as soon as
    a complete good frame appears inside them, so noise that looks like a header does
    not delay the next good frame. Memory is bounded: less than MAX_FRAME bytes are
    held between calls.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self._skipping = False  # inside a run of garbage: one resync per run
        self.counters = ParserCounters()

    def feed(self, data: bytes) -> list[Frame]:
        """Add received bytes; return the complete good frames, in order."""
        buf = self._buf
        buf += data
        frames: list[Frame] = []
        pos = 0
        while True:
            start = buf.find(SYNC, pos)
            if start < 0:  # keep a trailing first SYNC byte: its partner may come next
                keep = len(buf) - 1 if buf.endswith(SYNC[:1]) else len(buf)
                self._skip(keep - pos)
                pos = keep
                break
            self._skip(start - pos)
            pos = start
            status, end = self._check(pos)
            if status == _WAIT:
                # A good frame complete inside the bytes this header claims means the
                # header was noise; waiting for it would hold the good frame back.
                if not self._good_frame_after(pos):
                    break
                self.counters.false_headers += 1
                status = _SKIP
            if status == _SKIP:
                self._skip(1)
                pos += 1
                continue
            payload = bytes(buf[pos + HEADER_LEN:end - CRC_LEN])
            frames.append(Frame(buf[pos + 3], buf[pos + 4], payload))
            self.counters.frames_ok += 1
            self._skipping = False
            pos = end
        del buf[:pos]
        return frames

    def _check(self, pos: int, count: bool = True) -> tuple[int, int]:
        """Classify the candidate frame at ``pos`` (SYNC there): (status, end index)."""
        buf = self._buf
        if len(buf) - pos < HEADER_LEN:
            return _WAIT, 0
        length = buf[pos + 2]
        if length > MAX_PAYLOAD:
            self.counters.oversize += count
            return _SKIP, 0
        end = pos + HEADER_LEN + length + CRC_LEN
        if len(buf) < end:
            return _WAIT, end
        crc = int.from_bytes(buf[end - CRC_LEN:end], "little")
        if crc16_ccitt_false(buf[pos + 2:end - CRC_LEN]) != crc:
            self.counters.crc_errors += count
            return _SKIP, end
        return _GOOD, end

    def _good_frame_after(self, pos: int) -> bool:
        """Is there a complete good frame starting after ``pos``? (Counts nothing.)"""
        nxt = self._buf.find(SYNC, pos + 1)
        while nxt >= 0:
            if self._check(nxt, count=False)[0] == _GOOD:
                return True
            nxt = self._buf.find(SYNC, nxt + 1)
        return False

    def _skip(self, n: int) -> None:
        if n <= 0:
            return
        if not self._skipping:
            self.counters.resyncs += 1
            self._skipping = True
        self.counters.garbage_bytes += n


# --- messages ------------------------------------------------------------------------

def _pack(st: struct.Struct, *values: int) -> bytes:
    try:
        return st.pack(*values)
    except struct.error as exc:  # a caller handed us an out-of-range value: our bug
        raise ValueError(f"{values} do not fit {st.format!r}: {exc}") from None


def _unpack(cls: type, st: struct.Struct, payload: bytes) -> tuple:
    if len(payload) != st.size:
        raise ProtocolError(f"{cls.__name__}: payload of {len(payload)} bytes, expected {st.size}")
    return st.unpack(payload)


class _Message:
    """Struct-backed payload: plain fields in declaration order, then the bool fields
    named in ``_FLAGS`` packed into one trailing flags byte (first name = bit 0).
    Unknown flag bits are ignored so a newer board firmware still decodes."""

    __slots__ = ()
    TYPE: ClassVar[MsgType]
    _ST: ClassVar[struct.Struct]
    _FLAGS: ClassVar[tuple[str, ...]] = ()

    def encode(self) -> bytes:
        """Payload bytes. Raises ValueError if a field does not fit its wire type."""
        values = [getattr(self, f.name) for f in fields(self) if f.name not in self._FLAGS]
        if self._FLAGS:
            values.append(sum(1 << i for i, n in enumerate(self._FLAGS) if getattr(self, n)))
        return _pack(self._ST, *values)

    @classmethod
    def decode(cls, payload: bytes):
        """Message from payload bytes. Raises ProtocolError on a wrong length."""
        values = list(_unpack(cls, cls._ST, payload))
        flags = {}
        if cls._FLAGS:
            bits = values.pop()
            flags = {n: bool(bits >> i & 1) for i, n in enumerate(cls._FLAGS)}
        plain = [f.name for f in fields(cls) if f.name not in cls._FLAGS]  # type: ignore[arg-type]
        return cls(**dict(zip(plain, values)), **flags)


@dataclass(frozen=True, slots=True)
class Ping(_Message):
    """PING (any board): are you there, who are you? Answered with PONG."""

    TYPE: ClassVar[MsgType] = MsgType.PING
    _ST: ClassVar[struct.Struct] = struct.Struct("<")


@dataclass(frozen=True, slots=True)
class GetStatus(_Message):
    """GET_STATUS (any board): answered with the board's status; changes nothing."""

    TYPE: ClassVar[MsgType] = MsgType.GET_STATUS
    _ST: ClassVar[struct.Struct] = struct.Struct("<")


@dataclass(frozen=True, slots=True)
class Pong(_Message):
    """PONG: the board's ASCII id, 1..16 bytes, e.g. b"KRB-WHEEL"."""

    TYPE: ClassVar[MsgType] = MsgType.PONG
    board_id: bytes

    def encode(self) -> bytes:
        if not 1 <= len(self.board_id) <= MAX_BOARD_ID:
            raise ValueError(f"board id {self.board_id!r} must be 1..{MAX_BOARD_ID} bytes")
        return bytes(self.board_id)

    @classmethod
    def decode(cls, payload: bytes) -> Pong:
        if not 1 <= len(payload) <= MAX_BOARD_ID:
            raise ProtocolError(f"Pong: board id of {len(payload)} bytes")
        return cls(bytes(payload))


@dataclass(frozen=True, slots=True)
class Nak(_Message):
    """NAK: the request with this SEQ was not acted on, and why."""

    TYPE: ClassVar[MsgType] = MsgType.NAK
    _ST: ClassVar[struct.Struct] = struct.Struct("<BB")
    rejected_type: int
    reason: NakReason

    @classmethod
    def decode(cls, payload: bytes) -> Nak:
        rejected, reason = _unpack(cls, cls._ST, payload)
        try:
            return cls(rejected, NakReason(reason))
        except ValueError:
            raise ProtocolError(f"Nak: unknown reason {reason}") from None


@dataclass(frozen=True, slots=True)
class SetWheelSpeeds(_Message):
    """SET_WHEEL_SPEEDS: wheel surface speeds; also feeds the board's watchdog."""

    TYPE: ClassVar[MsgType] = MsgType.SET_WHEEL_SPEEDS
    _ST: ClassVar[struct.Struct] = struct.Struct("<hh")
    left_mmps: int
    right_mmps: int


@dataclass(frozen=True, slots=True)
class WheelStatus(_Message):
    """WHEEL_STATUS. Encoder ticks are cumulative and wrap as int32; board time wraps
    as uint32 microseconds (~71.6 min): take differences modulo 2**32."""

    TYPE: ClassVar[MsgType] = MsgType.WHEEL_STATUS
    _ST: ClassVar[struct.Struct] = struct.Struct("<IiihhB")
    _FLAGS: ClassVar[tuple[str, ...]] = ("watchdog_tripped",)
    board_time_us: int
    ticks_left: int
    ticks_right: int
    speed_left_mmps: int
    speed_right_mmps: int
    watchdog_tripped: bool

    @property
    def speeds_mps(self) -> tuple[float, float]:
        """Measured (left, right) wheel speeds in m/s."""
        return self.speed_left_mmps / 1000.0, self.speed_right_mmps / 1000.0


@dataclass(frozen=True, slots=True)
class SetPanTarget(_Message):
    """SET_PAN_TARGET: stepper target (0 = pan home) and its speed limit (> 0)."""

    TYPE: ClassVar[MsgType] = MsgType.SET_PAN_TARGET
    _ST: ClassVar[struct.Struct] = struct.Struct("<hH")
    target_steps: int
    max_speed_sps: int


@dataclass(frozen=True, slots=True)
class HomePan(_Message):
    """HOME_PAN: drive to the home switch and count steps from zero again (after a miscount).

    Answered with PAN_STATUS at once; ``homing`` stays set until the head is home.
    """

    TYPE: ClassVar[MsgType] = MsgType.HOME_PAN
    _ST: ClassVar[struct.Struct] = struct.Struct("<")


@dataclass(frozen=True, slots=True)
class PanStatus(_Message):
    """PAN_STATUS: where the stepper is and where it is going.

    ``target_seq`` is the SEQ of the request (SET_PAN_TARGET or HOME_PAN) whose target the
    board is moving to, ``target_taken_us`` the board time at which it took that target up:
    with the board time of the reply to that request, the host measures the board's
    command-to-motion latency on the board's own clock (``kerberos.world.pan.LatencyMeter``).
    """

    TYPE: ClassVar[MsgType] = MsgType.PAN_STATUS
    _ST: ClassVar[struct.Struct] = struct.Struct("<IhhhIBB")
    _FLAGS: ClassVar[tuple[str, ...]] = ("moving", "homing")
    board_time_us: int
    position_steps: int
    target_steps: int
    speed_sps: int  # signed step rate now: the host needs it to follow the head between reports
    moving: bool
    homing: bool = False
    target_taken_us: int = 0  # wraps as board_time_us does
    target_seq: int = 0


FIRE_LEFT = 0x01
FIRE_RIGHT = 0x02


@dataclass(frozen=True, slots=True)
class Fire(_Message):
    """FIRE: open the valves of the kickers in ``mask`` (FIRE_LEFT|FIRE_RIGHT)."""

    TYPE: ClassVar[MsgType] = MsgType.FIRE
    _ST: ClassVar[struct.Struct] = struct.Struct("<BH")
    mask: int
    duration_ms: int


@dataclass(frozen=True, slots=True)
class KickerStatus(_Message):
    """KICKER_STATUS. ``refused`` is set only in the reply to a FIRE the board did not
    carry out (out of air or still recharging)."""

    TYPE: ClassVar[MsgType] = MsgType.KICKER_STATUS
    _ST: ClassVar[struct.Struct] = struct.Struct("<IHHB")
    _FLAGS: ClassVar[tuple[str, ...]] = ("ready", "refused")
    board_time_us: int
    pressure_cbar: int
    kicks_fired: int
    ready: bool
    refused: bool

    @property
    def pressure_bar(self) -> float:
        return self.pressure_cbar / 100.0


MESSAGES: dict[int, type[_Message]] = {
    cls.TYPE: cls
    for cls in (Ping, GetStatus, Pong, Nak, SetWheelSpeeds, WheelStatus, SetPanTarget,
                HomePan, PanStatus, Fire, KickerStatus)
}

M = TypeVar("M", bound=_Message)


def decode(frame: Frame) -> _Message:
    """Typed message of a frame. Raises ProtocolError on an unknown TYPE or bad payload."""
    cls = MESSAGES.get(frame.type)
    if cls is None:
        raise ProtocolError(f"unknown frame type 0x{frame.type:02x}")
    return cls.decode(frame.payload)


def decode_as(frame: Frame, cls: type[M]) -> M:
    """Decode a frame that must be of message class ``cls`` (ProtocolError otherwise)."""
    if frame.type != cls.TYPE:
        raise ProtocolError(f"expected {cls.__name__}, got frame type 0x{frame.type:02x}")
    return cls.decode(frame.payload)
