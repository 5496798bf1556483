"""Asyncio host side of the board protocol (kerberos.io.protocol) on one serial line.

A :class:`SerialLink` owns one device (a real ``/dev/ttyUSBx`` or a simulator's pty
slave) and carries one request at a time: it sends a frame with the next SEQ and waits
for the reply with that SEQ. Frames with another SEQ (late replies to requests that
already timed out, duplicates after a retry) are counted and dropped. The thin
per-board clients on top turn SI units into wire units and replies into typed status.

Error handling
--------------
* :class:`BoardTimeout` - no reply after ``1 + retries`` attempts (peer misbehaved).
* :class:`BoardNak` - the board answered NAK; ``reason`` says why (peer refused; for
  BAD_VALUE or BAD_LENGTH it usually means our request was wrong).
* :class:`~kerberos.io.protocol.ProtocolError` - a reply of the wrong type or length.
* ``ValueError`` - a value that cannot be encoded (our bug; not caught here).
* :class:`~kerberos.io.devices.DeviceLost` - the line went away (the port vanished, the
  adapter was unplugged) or the board stopped answering ``LOST_AFTER_TIMEOUTS`` requests
  in a row. The runner closes the port and reopens it.
* :class:`~kerberos.io.devices.DeviceMissing` - ``open_board`` could not open the port or
  the board did not answer PING: the runner waits for it.
Line noise never raises: the parser counters show it (``link.parser.counters``).
"""

from __future__ import annotations

import asyncio
import random
import time
from dataclasses import dataclass

import serial
import serial_asyncio

from kerberos.io.devices import DeviceLost, DeviceMissing

from kerberos.io.protocol import (
    FIRE_LEFT, FIRE_RIGHT, Fire, Frame, FrameParser, GetStatus, HomePan, KickerStatus, MsgType,
    Nak, PanStatus, PeerError, Ping, Pong, SetPanTarget, SetWheelSpeeds, WheelStatus, decode_as,
    encode_frame,
)

BAUDRATE = 115200
# A 24-byte reply takes 2.1 ms at 115200 baud; the boards answer within 1 ms. 50 ms per
# attempt leaves room for a busy host without hiding a dead board for long.
REQUEST_TIMEOUT_S = 0.05
MAX_RETRIES = 2  # attempts = 1 + MAX_RETRIES, all with the same SEQ
READ_CHUNK = 256  # bytes per read: several replies, far below the OS buffer
LOST_AFTER_TIMEOUTS = 5  # requests in a row without a reply: the board is gone (~0.75 s)


class BoardTimeout(PeerError):
    """The board did not answer a request in time, retries included."""


class BoardNak(PeerError):
    """The board answered a request with NAK."""

    def __init__(self, nak: Nak) -> None:
        super().__init__(f"NAK for type 0x{nak.rejected_type:02x}: {nak.reason.name}")
        self.nak = nak


class WrongBoard(PeerError):
    """The device answered PING with another board's id (cables swapped?)."""


@dataclass(slots=True)
class LinkCounters:
    requests: int = 0
    replies: int = 0
    retries: int = 0
    timeouts: int = 0  # requests that raised BoardTimeout
    naks: int = 0
    stale_frames: int = 0  # frames that answered no outstanding request
    timeouts_in_a_row: int = 0


class SerialLink:
    """One serial line to one board; requests are serialised by an asyncio.Lock."""

    def __init__(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter,
                 first_seq: int | None = None, path: str = "serial") -> None:
        self.path = path
        self.last_write_ns = 0  # time.monotonic_ns() when the last request went out
        self.last_seq: int | None = None  # the SEQ of the last request (a board may name it in its replies)
        self._reader = reader
        self._writer = writer
        self._lock = asyncio.Lock()
        # A random first SEQ keeps a restarted host from matching the board's cached
        # reply to the previous host's last request (see docs/protocol.md).
        self._seq = random.randrange(256) if first_seq is None else first_seq & 0xFF
        self.parser = FrameParser()
        self.counters = LinkCounters()

    @classmethod
    async def open(cls, path: str, baudrate: int = BAUDRATE,
                   first_seq: int | None = None) -> SerialLink:
        """Open ``path`` (8N1, no flow control) and drop whatever was waiting on it.

        Raises DeviceMissing if the port is not there or cannot be opened.
        """
        try:
            reader, writer = await serial_asyncio.open_serial_connection(url=path, baudrate=baudrate)
        except (OSError, serial.SerialException) as exc:
            raise DeviceMissing(path, _why(exc)) from None
        writer.transport.serial.reset_input_buffer()  # type: ignore[attr-defined]
        return cls(reader, writer, first_seq, path)

    async def request(self, type_: int, payload: bytes = b"",
                      timeout_s: float = REQUEST_TIMEOUT_S, retries: int = MAX_RETRIES) -> Frame:
        """Send one request and return the board's reply frame (same SEQ).

        A retry resends the identical frame; the board re-sends its reply instead of
        acting twice, so a retried FIRE kicks once. Raises BoardTimeout, BoardNak,
        DeviceLost.
        """
        try:
            return await self._request(type_, payload, timeout_s, retries)
        except (OSError, serial.SerialException, ConnectionError) as exc:
            raise DeviceLost(self.path, _why(exc)) from None

    async def _request(self, type_: int, payload: bytes, timeout_s: float, retries: int) -> Frame:
        async with self._lock:
            seq = self._seq
            self._seq = (seq + 1) & 0xFF
            self.last_seq = seq
            data = encode_frame(seq, type_, payload)
            self.counters.requests += 1
            for attempt in range(retries + 1):
                if attempt:
                    self.counters.retries += 1
                self._writer.write(data)
                self.last_write_ns = time.monotonic_ns()
                await self._writer.drain()
                reply = await self._wait_reply(seq, timeout_s)
                if reply is not None:
                    break
            else:
                self.counters.timeouts += 1
                self.counters.timeouts_in_a_row += 1
                if self.counters.timeouts_in_a_row >= LOST_AFTER_TIMEOUTS:
                    raise DeviceLost(self.path, f"board stopped answering ({LOST_AFTER_TIMEOUTS} requests)")
                raise BoardTimeout(f"no reply to type 0x{type_:02x} seq {seq} after "
                                   f"{retries + 1} x {timeout_s * 1e3:.0f} ms")
        self.counters.timeouts_in_a_row = 0
        self.counters.replies += 1
        if reply.type == MsgType.NAK:
            self.counters.naks += 1
            raise BoardNak(Nak.decode(reply.payload))
        return reply

    async def _wait_reply(self, seq: int, timeout_s: float) -> Frame | None:
        """The frame with ``seq``, or None after ``timeout_s``. Others are stale."""
        try:
            async with asyncio.timeout(timeout_s):
                while True:
                    chunk = await self._reader.read(READ_CHUNK)
                    if not chunk:
                        raise ConnectionError("serial device closed")
                    frames = self.parser.feed(chunk)
                    for frame in frames:
                        if frame.seq == seq:
                            # one request outstanding: whatever came after is stale too
                            self.counters.stale_frames += len(frames) - 1
                            return frame
                    self.counters.stale_frames += len(frames)
        except TimeoutError:
            return None

    async def close(self) -> None:
        """Close the device. Unsent bytes are discarded: closing must not block on a
        line nobody reads, nor fail on a line that has gone."""
        transport = self._writer.transport
        if transport.is_closing():
            return
        try:
            transport.serial.reset_output_buffer()  # type: ignore[attr-defined]
        except (OSError, serial.SerialException):
            pass  # the port vanished: nothing left to discard
        self._writer.close()
        try:
            await self._writer.wait_closed()
        except (OSError, serial.SerialException):
            pass

    async def __aenter__(self) -> SerialLink:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()


def _why(exc: BaseException) -> str:
    return getattr(exc, "strerror", None) or str(exc).split(":")[-1].strip() or type(exc).__name__


async def open_board(client_cls: type["BoardClient"], path: str, baudrate: int = BAUDRATE) -> "BoardClient":
    """Open ``path`` and check that the board there is a ``client_cls`` board.

    Raises DeviceMissing when the port is not there, nothing answers PING (a board
    without power) or another board answers (cables swapped): each may be mended while
    the stack waits.
    """
    link = await SerialLink.open(path, baudrate)
    client = client_cls(link)
    try:
        await client.verify()
    except BoardTimeout:
        await link.close()
        raise DeviceMissing(path, "no board answers PING") from None
    except WrongBoard as exc:
        await link.close()
        raise DeviceMissing(path, str(exc)) from None
    except BaseException:
        await link.close()
        raise
    return client


class BoardClient:
    """What every board answers: PING and GET_STATUS."""

    BOARD_ID: bytes = b""
    STATUS: type = object

    def __init__(self, link: SerialLink, timeout_s: float = REQUEST_TIMEOUT_S) -> None:
        self.link = link
        self.timeout_s = timeout_s

    async def ping(self) -> str:
        """The board's id, e.g. "KRB-WHEEL"."""
        frame = await self.link.request(Ping.TYPE, b"", self.timeout_s)
        return decode_as(frame, Pong).board_id.decode("ascii", "replace")

    async def verify(self) -> None:
        """Raise WrongBoard unless the device is the board this client is for."""
        board_id = await self.ping()
        if board_id.encode() != self.BOARD_ID:
            raise WrongBoard(f"expected {self.BOARD_ID.decode()}, device says {board_id}")

    async def close(self) -> None:
        await self.link.close()

    async def status(self):
        """The board's status message, changing nothing."""
        frame = await self.link.request(GetStatus.TYPE, b"", self.timeout_s)
        return decode_as(frame, self.STATUS)


class WheelBoardClient(BoardClient):
    BOARD_ID = b"KRB-WHEEL"
    STATUS = WheelStatus

    async def set_speeds(self, left_mps: float, right_mps: float) -> WheelStatus:
        """Command wheel speeds (m/s, sent as mm/s); also feeds the 250 ms watchdog."""
        msg = SetWheelSpeeds(round(left_mps * 1000.0), round(right_mps * 1000.0))
        frame = await self.link.request(msg.TYPE, msg.encode(), self.timeout_s)
        return decode_as(frame, WheelStatus)


class PanBoardClient(BoardClient):
    BOARD_ID = b"KRB-PAN"
    STATUS = PanStatus

    async def set_target(self, steps: int, max_speed: int) -> PanStatus:
        """Move the stepper to ``steps`` (0 = home) at most ``max_speed`` steps/s."""
        msg = SetPanTarget(steps, max_speed)
        frame = await self.link.request(msg.TYPE, msg.encode(), self.timeout_s)
        return decode_as(frame, PanStatus)

    async def home(self) -> PanStatus:
        """Start a homing run; ``homing`` is set in the status until the head is home."""
        frame = await self.link.request(HomePan.TYPE, b"", self.timeout_s)
        return decode_as(frame, PanStatus)


class KickerBoardClient(BoardClient):
    BOARD_ID = b"KRB-KICK"
    STATUS = KickerStatus
    LEFT = FIRE_LEFT
    RIGHT = FIRE_RIGHT

    async def fire(self, mask: int, duration_ms: int) -> KickerStatus:
        """Open the valves in ``mask`` for ``duration_ms``; check ``.refused``."""
        msg = Fire(mask, duration_ms)
        frame = await self.link.request(msg.TYPE, msg.encode(), self.timeout_s)
        return decode_as(frame, KickerStatus)
