"""Simulated wheel, pan and kicker boards speaking kerberos.io.protocol over a pty.

They run in the SIMULATOR process and own the pty MASTER; the stack opens the slave
path with an ordinary :class:`kerberos.io.serial_link.SerialLink`, exactly as it opens
a real ``/dev/ttyUSBx``. A board reads the master with ``loop.add_reader``, answers
every request at once, and drives a device model (the simulator's physics, behind the
``*Device`` protocols below). It never reads a wall clock for behaviour: board time is
the injected ``now_ns`` (the simulation clock) and a command takes effect at
``now_ns() + latency_ns`` so lockstep mode can model the stack's latency. The only
wall-clock read is ``last_rx_wall_ns``, which the simulator uses to measure latency.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import threading
import time
import tty
from collections import Counter, deque
from typing import Callable, ClassVar, ContextManager, Protocol

import numpy as np

from kerberos.io.protocol import (
    Fire, Frame, FrameParser, GetStatus, HomePan, KickerStatus, MsgType, Nak, NakReason, PanStatus,
    Ping, Pong, ProtocolError, SetPanTarget, SetWheelSpeeds, WheelStatus, encode_frame,
)

WHEEL_WATCHDOG_NS = 250_000_000  # no SET_WHEEL_SPEEDS for this long -> wheels stop
KICK_MIN_PRESSURE_BAR = 2.0  # below this a kick would not reach the ball: not ready
KICK_RECHARGE_MS = 500  # after a kick's valve time, before the board reports ready
MAX_FIRE_MS = 1000  # longest valve opening the board accepts (KickCommand's range)
READ_CHUNK = 1024

# pty master fd -> slave fd we keep open: with no slave fd open the master reads EIO
# and polls as readable forever, which would spin add_reader until the stack connects.
_held_slaves: dict[int, int] = {}


def open_pty_pair() -> tuple[int, str]:
    """A raw pty: (non-blocking master fd, slave path). Close with close_pty_pair()."""
    master, slave = os.openpty()
    tty.setraw(slave)  # no echo, no line editing: the line carries binary frames
    os.set_blocking(master, False)
    _held_slaves[master] = slave
    return master, os.ttyname(slave)


def close_pty_pair(master_fd: int) -> None:
    """Close a master fd and the slave fd open_pty_pair() kept open for it."""
    slave = _held_slaves.pop(master_fd, None)
    os.close(master_fd)
    if slave is not None:
        os.close(slave)


class WheelDevice(Protocol):
    def set_wheel_speeds(self, left_mps: float, right_mps: float, apply_at_ns: int) -> None: ...
    def encoder_ticks(self) -> tuple[int, int]: ...
    def wheel_speeds_mps(self) -> tuple[float, float]: ...


class PanDevice(Protocol):
    def set_target_steps(self, steps: int, max_speed_sps: int, apply_at_ns: int) -> None: ...
    def home_pan(self, max_speed_sps: int, apply_at_ns: int) -> None: ...  # to the switch, count from 0
    def position_steps(self) -> int: ...
    def target_steps(self) -> int: ...
    def speed_sps(self) -> float: ...


class KickerDevice(Protocol):
    def fire(self, mask: int, duration_ms: int, apply_at_ns: int) -> bool: ...  # False: refused
    def pressure_bar(self) -> float: ...
    def kicks_fired(self) -> int: ...


class _BadValue(Exception):
    """A request field out of the board's range: answered NAK BAD_VALUE."""


def _sat(value: float, lo: int, hi: int) -> int:
    return max(lo, min(hi, round(value)))


def _i16(value: float) -> int:
    return _sat(value, -0x8000, 0x7FFF)


def _wrap_i32(value: int) -> int:
    return (value + 0x8000_0000) % 0x1_0000_0000 - 0x8000_0000


class SimBoard:
    """Protocol machinery shared by the boards: framing, dispatch, NAKs, counters.

    A request identical to the previous one (same SEQ, TYPE and payload) is a host
    retry: the board re-sends its cached reply without acting again.
    """

    BOARD_ID: ClassVar[bytes] = b"KRB-SIM"

    def __init__(self, master_fd: int, device: object, now_ns: Callable[[], int],
                 latency_ns: int = 0, lock: ContextManager | None = None) -> None:
        self.fd = master_fd
        self.lock = lock or contextlib.nullcontext()  # held while a request touches the device
        self.device = device
        self.now_ns = now_ns
        self.latency_ns = latency_ns
        self.parser = FrameParser()
        self.rx_counts: Counter[int] = Counter()  # handled request frames per TYPE
        self.last_rx_wall_ns: int | None = None  # time.monotonic_ns() of the last frame
        self.duplicates = 0
        self.rx_seq = 0  # SEQ of the request being handled
        self.tx_dropped_bytes = 0  # replies the slave side had no room for (no flow control)
        self.read_error: OSError | None = None
        self._handlers: dict[int, Callable[[bytes], object]] = {
            MsgType.PING: self._on_ping, MsgType.GET_STATUS: self._on_get_status}
        self._last_request: tuple[int, int, bytes] | None = None
        self._last_reply = b""
        self._rx_event = asyncio.Event()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._closed = False

    def start(self) -> None:
        """Begin serving the line (call from inside the running event loop)."""
        self._loop = asyncio.get_running_loop()
        self._loop.add_reader(self.fd, self._on_readable)

    def close(self) -> None:
        """Stop serving and close the pty (both fds if it came from open_pty_pair).
        Idempotent: a second call must not close an fd number reused meanwhile."""
        self._stop_reading()
        if not self._closed:
            self._closed = True
            close_pty_pair(self.fd)

    async def __aenter__(self) -> SimBoard:
        self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        self.close()

    def tick(self, now_ns: int) -> None:
        """Advance board-internal timers to simulation time ``now_ns`` (each physics step)."""

    async def wait_rx(self, type_: int, after_count: int, timeout_s: float) -> bool:
        """Wait until more than ``after_count`` frames of ``type_`` have been handled
        (read ``rx_counts[type_]`` first). False on timeout."""
        try:
            async with asyncio.timeout(timeout_s):
                while self.rx_counts[type_] <= after_count:
                    await self._rx_event.wait()
        except TimeoutError:
            return False
        return True

    def board_time_us(self, now_ns: int) -> int:
        return (now_ns // 1000) & 0xFFFF_FFFF

    def _stop_reading(self) -> None:
        if self._loop is not None:
            self._loop.remove_reader(self.fd)
            self._loop = None

    def _on_readable(self) -> None:
        try:
            data = os.read(self.fd, READ_CHUNK)
        except BlockingIOError:
            return
        except OSError as exc:  # line gone (EIO): stop instead of spinning on it
            self.read_error = exc
            self._stop_reading()
            return
        wall_ns = time.monotonic_ns()
        with self.lock:
            for frame in self.parser.feed(data):
                self._receive(frame, wall_ns)

    def _receive(self, frame: Frame, wall_ns: int) -> None:
        self.last_rx_wall_ns = wall_ns
        key = (frame.seq, frame.type, frame.payload)
        if key == self._last_request:
            self.duplicates += 1
        else:
            self.tick(self.now_ns())  # board timers are current before any command
            self.rx_seq = frame.seq
            self._last_request, self._last_reply = key, self._reply_to(frame)
        self._write(self._last_reply)
        self.rx_counts[frame.type] += 1
        self._rx_event.set()  # wake every wait_rx; they re-check their counts
        self._rx_event = asyncio.Event()

    def _reply_to(self, frame: Frame) -> bytes:
        handler = self._handlers.get(frame.type)
        if handler is None:
            nak = Nak(frame.type, NakReason.UNKNOWN_TYPE)
            return encode_frame(frame.seq, nak.TYPE, nak.encode())
        try:
            reply = handler(frame.payload)
        except ProtocolError:
            reply = Nak(frame.type, NakReason.BAD_LENGTH)
        except _BadValue:
            reply = Nak(frame.type, NakReason.BAD_VALUE)
        return encode_frame(frame.seq, reply.TYPE, reply.encode())  # type: ignore[attr-defined]

    def _write(self, data: bytes) -> None:
        try:
            written = os.write(self.fd, data)
        except BlockingIOError:
            written = 0
        self.tx_dropped_bytes += len(data) - written

    def _on_ping(self, payload: bytes) -> Pong:
        Ping.decode(payload)
        return Pong(self.BOARD_ID)

    def _on_get_status(self, payload: bytes) -> object:
        GetStatus.decode(payload)
        return self._status(self.now_ns())

    def _status(self, now_ns: int) -> object:
        raise NotImplementedError


class WheelBoard(SimBoard):
    """The two drive motors with odometry, and the 250 ms command watchdog."""

    BOARD_ID = b"KRB-WHEEL"
    device: WheelDevice

    def __init__(self, master_fd: int, device: WheelDevice, now_ns: Callable[[], int],
                 latency_ns: int = 0, watchdog_ns: int = WHEEL_WATCHDOG_NS, lock: ContextManager | None = None) -> None:
        super().__init__(master_fd, device, now_ns, latency_ns, lock)
        self._handlers[MsgType.SET_WHEEL_SPEEDS] = self._on_set
        self.set_wall_ns: list[int] = []  # when each wheel command arrived (the control loop's output)
        self.watchdog_ns = watchdog_ns
        self.watchdog_tripped = False
        self.watchdog_trips = 0
        self._last_set_ns: int | None = None  # armed by the first SET

    def tick(self, now_ns: int) -> None:
        """Stop the wheels if the host has been silent for more than watchdog_ns."""
        if (self._last_set_ns is not None and not self.watchdog_tripped
                and now_ns - self._last_set_ns > self.watchdog_ns):
            self.watchdog_tripped = True
            self.watchdog_trips += 1
            self.device.set_wheel_speeds(0.0, 0.0, now_ns)

    def _on_set(self, payload: bytes) -> WheelStatus:
        cmd = SetWheelSpeeds.decode(payload)
        self.set_wall_ns.append(time.monotonic_ns())
        now = self.now_ns()
        self._last_set_ns = now
        self.watchdog_tripped = False
        self.device.set_wheel_speeds(cmd.left_mmps / 1000.0, cmd.right_mmps / 1000.0,
                                     now + self.latency_ns)
        return self._status(now)

    def _status(self, now_ns: int) -> WheelStatus:
        left_ticks, right_ticks = self.device.encoder_ticks()
        left_mps, right_mps = self.device.wheel_speeds_mps()
        return WheelStatus(self.board_time_us(now_ns), _wrap_i32(left_ticks),
                           _wrap_i32(right_ticks), _i16(left_mps * 1000.0),
                           _i16(right_mps * 1000.0), self.watchdog_tripped)


class PanBoard(SimBoard):
    """The stereo head's pan stepper; steps count from pan home.

    Like the seed's (7.1) it sometimes loses count: with probability ``miscount_rate`` per
    SET_PAN_TARGET its step counter jumps by 20 to 60 steps, so it reports, and moves to,
    angles off by that much until a HOME_PAN run (to the home switch, at top speed) zeroes it.

    Its firmware takes a target up ``latency_ns`` after the request arrived (the modelled
    actuation latency of lockstep; none in realtime) and says so in every PAN_STATUS: the
    request's SEQ and the board time it took the target up.
    """

    BOARD_ID = b"KRB-PAN"
    device: PanDevice
    MISCOUNT_STEPS = (20, 60)

    def __init__(self, master_fd: int, device: PanDevice, now_ns: Callable[[], int],
                 latency_ns: int = 0, miscount_rate: float = 0.0, seed: int = 0,
                 lock: ContextManager | None = None) -> None:
        super().__init__(master_fd, device, now_ns, latency_ns, lock)
        self._handlers[MsgType.SET_PAN_TARGET] = self._on_set
        self._handlers[MsgType.HOME_PAN] = self._on_home
        self.miscount_rate = miscount_rate
        self._rng = np.random.default_rng(seed)
        self.offset_steps = 0  # the board's count minus the head's true steps
        self.homing = False
        self.miscounts = 0
        self._top_sps = 0
        # targets the firmware takes up after the latency, in order: (board time ns, SEQ); the one taken last
        self._pending: deque[tuple[int, int]] = deque()
        self._taken: tuple[int, int] = (0, 0)

    def _on_set(self, payload: bytes) -> PanStatus:
        cmd = SetPanTarget.decode(payload)
        if cmd.max_speed_sps == 0:
            raise _BadValue
        now = self.now_ns()
        self._top_sps = max(self._top_sps, cmd.max_speed_sps)
        if self.miscount_rate and self._rng.random() < self.miscount_rate:
            self.offset_steps += int(self._rng.choice((-1, 1)) * self._rng.integers(*self.MISCOUNT_STEPS))
            self.miscounts += 1
        if not self.homing:  # a homing run is not interrupted
            self.device.set_target_steps(cmd.target_steps - self.offset_steps, cmd.max_speed_sps,
                                         now + self.latency_ns)
            self._pending.append((now + self.latency_ns, self.rx_seq))
        return self._status(now)

    def _on_home(self, payload: bytes) -> PanStatus:
        HomePan.decode(payload)
        now = self.now_ns()
        self.homing = True
        self.device.home_pan(self._top_sps or 0x7FFF, now + self.latency_ns)
        self._pending.append((now + self.latency_ns, self.rx_seq))
        return self._status(now)

    def _status(self, now_ns: int) -> PanStatus:
        position, target = self.device.position_steps(), self.device.target_steps()
        if self.homing and position == 0 == target and self.device.speed_sps() == 0:
            self.homing, self.offset_steps = False, 0  # on the home switch: count from zero
        while self._pending and self._pending[0][0] <= now_ns:  # the firmware has taken these up
            self._taken = self._pending.popleft()
        off = self.offset_steps
        return PanStatus(self.board_time_us(now_ns), _i16(position + off), _i16(target + off),
                         _i16(self.device.speed_sps()), position != target, self.homing,
                         self.board_time_us(self._taken[0]), self._taken[1])


class KickerBoard(SimBoard):
    """The two pneumatic kickers' valves and the air tank's pressure sensor."""

    BOARD_ID = b"KRB-KICK"
    device: KickerDevice

    def __init__(self, master_fd: int, device: KickerDevice, now_ns: Callable[[], int],
                 latency_ns: int = 0, min_pressure_bar: float = KICK_MIN_PRESSURE_BAR,
                 recharge_ms: int = KICK_RECHARGE_MS, lock: ContextManager | None = None) -> None:
        super().__init__(master_fd, device, now_ns, latency_ns, lock)
        self._handlers[MsgType.FIRE] = self._on_fire
        self.min_pressure_bar = min_pressure_bar
        self.recharge_ns = recharge_ms * 1_000_000
        self._busy_until_ns = 0  # valve open or cylinder recharging until then

    def _on_fire(self, payload: bytes) -> KickerStatus:
        cmd = Fire.decode(payload)
        if not 1 <= cmd.mask <= 3 or not 1 <= cmd.duration_ms <= MAX_FIRE_MS:
            raise _BadValue
        now = self.now_ns()
        apply_at = now + self.latency_ns
        fired = self.device.fire(cmd.mask, cmd.duration_ms, apply_at)
        if fired:
            self._busy_until_ns = apply_at + cmd.duration_ms * 1_000_000 + self.recharge_ns
        return self._status(now, refused=not fired)

    def _status(self, now_ns: int, refused: bool = False) -> KickerStatus:
        pressure = self.device.pressure_bar()
        ready = pressure >= self.min_pressure_bar and now_ns >= self._busy_until_ns
        return KickerStatus(self.board_time_us(now_ns), _sat(pressure * 100.0, 0, 0xFFFF),
                            _sat(self.device.kicks_fired(), 0, 0xFFFF), ready, refused)


class BoardThread:
    """Serves boards on a thread of their own, as real boards are processors of their own.

    In realtime the hall renders frames on its event loop; a board served there would answer
    only between two renderings, milliseconds late. On this thread's loop it answers at once;
    the boards' ``lock`` (the hall's world lock) keeps it from stepping the world while the
    hall does. ``wait_rx`` is for lockstep only (boards on the hall's loop).
    """

    def __init__(self, boards: list[SimBoard]) -> None:
        self.boards = boards
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, name="sim-boards", daemon=True)

    def start(self) -> None:
        self._thread.start()
        for b in self.boards:
            self._loop.call_soon_threadsafe(b.start)

    def stop(self) -> None:
        """Stop serving (the boards are closed by their owner afterwards)."""
        if self._thread.is_alive():
            for b in self.boards:
                self._loop.call_soon_threadsafe(b._stop_reading)
            self._loop.call_soon_threadsafe(self._loop.stop)
            self._thread.join()
        self._loop.close()
