"""Simulated boards over a real pty, driven by raw frames and simple reference devices."""

import asyncio
import os
import time

import pytest
import pytest_asyncio

from kerberos.io import protocol as p
from kerberos.sim import boards as b
from kerberos.world.robot import RobotConfig

MS = 1_000_000


class Clock:
    def __init__(self) -> None:
        self.t_ns = 1_000 * MS

    def now_ns(self) -> int:
        return self.t_ns


class RefWheels:
    """Commanded speeds take effect at apply_at_ns; encoders integrate them."""

    def __init__(self) -> None:
        self.commands: list[tuple[float, float, int]] = []
        self.speeds = (0.0, 0.0)
        self.dist_m = [0.0, 0.0]
        self.m_per_tick = RobotConfig().metres_per_tick()

    def set_wheel_speeds(self, left_mps, right_mps, apply_at_ns):
        self.commands.append((left_mps, right_mps, apply_at_ns))

    def step(self, now_ns: int, dt_s: float) -> None:
        due = [c for c in self.commands if c[2] <= now_ns]
        if due:
            self.speeds = due[-1][:2]
        self.dist_m = [d + v * dt_s for d, v in zip(self.dist_m, self.speeds)]

    def encoder_ticks(self):
        return tuple(round(d / self.m_per_tick) for d in self.dist_m)

    def wheel_speeds_mps(self):
        return self.speeds


class RefPan:
    def __init__(self) -> None:
        self.position, self.target, self.max_sps = 0, 0, 1

    def set_target_steps(self, steps, max_speed_sps, apply_at_ns):
        self.target, self.max_sps = steps, max_speed_sps

    def speed_sps(self):
        return 0 if self.position == self.target else self.max_sps * (1 if self.target > self.position else -1)

    def step(self, dt_s: float) -> None:
        move = max(1, round(self.max_sps * dt_s))
        self.position += max(-move, min(move, self.target - self.position))

    def position_steps(self):
        return self.position

    def target_steps(self):
        return self.target


class RefKickers:
    """Each kick costs 0.5 bar; refuses below 2 bar or within 400 ms of the last kick."""

    def __init__(self, clock: Clock, pressure_bar: float = 6.0) -> None:
        self.clock, self.pressure, self.kicks, self.fired_at = clock, pressure_bar, 0, []

    def fire(self, mask, duration_ms, apply_at_ns):
        if self.pressure < 2.0 or (self.fired_at and apply_at_ns - self.fired_at[-1] < 400 * MS):
            return False
        self.fired_at.append(apply_at_ns)
        self.kicks += bin(mask).count("1")
        self.pressure -= 0.5
        return True

    def pressure_bar(self):
        return self.pressure

    def kicks_fired(self):
        return self.kicks


class RawHost:
    """The stack's end of the pty, with no SerialLink: raw frames in, frames out."""

    def __init__(self, path: str) -> None:
        self.fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        self.parser = p.FrameParser()

    async def send(self, data: bytes, replies: int = 1, timeout_s: float = 1.0) -> list[p.Frame]:
        os.write(self.fd, data)
        got: list[p.Frame] = []
        async with asyncio.timeout(timeout_s):
            while len(got) < replies:
                await asyncio.sleep(0.001)
                try:
                    got += self.parser.feed(os.read(self.fd, 4096))
                except BlockingIOError:
                    pass
        return got

    async def ask(self, seq: int, msg) -> object:
        [reply] = await self.send(p.encode_frame(seq, msg.TYPE, msg.encode()))
        assert reply.seq == seq
        return p.decode(reply)


@pytest_asyncio.fixture
async def rig():
    """(board factory, clock): boards on fresh ptys, all closed afterwards."""
    clock, made = Clock(), []

    def make(cls, device, **kw):
        master, path = b.open_pty_pair()
        board = cls(master, device, clock.now_ns, **kw)
        board.start()
        host = RawHost(path)
        made.append((board, host))
        return board, host

    yield make, clock
    for board, host in made:
        os.close(host.fd)
        board.close()


def open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


@pytest.mark.asyncio
async def test_close_releases_both_pty_fds():
    before = open_fds()
    master, path = b.open_pty_pair()
    board = b.PanBoard(master, RefPan(), Clock().now_ns)
    board.start()
    assert open_fds() == before + 2 and os.path.exists(path)
    board.close()
    board.close()
    assert open_fds() == before


@pytest.mark.asyncio
@pytest.mark.parametrize("cls,device,board_id", [
    (b.WheelBoard, RefWheels, b"KRB-WHEEL"), (b.PanBoard, RefPan, b"KRB-PAN")])
async def test_ping_answers_board_id(rig, cls, device, board_id):
    make, _ = rig
    _, host = make(cls, device())
    assert await host.ask(3, p.Ping()) == p.Pong(board_id)


@pytest.mark.asyncio
async def test_wheel_commands_take_effect_after_latency_and_ticks_count(rig):
    make, clock = rig
    wheels = RefWheels()
    board, host = make(b.WheelBoard, wheels, latency_ns=30 * MS)
    status = await host.ask(1, p.SetWheelSpeeds(500, -250))
    assert wheels.commands == [(0.5, -0.25, clock.t_ns + 30 * MS)]
    assert status.board_time_us == clock.t_ns // 1000
    for _ in range(200):  # 200 ms of 1 ms physics steps, wheels run from 30 ms on
        clock.t_ns += MS
        wheels.step(clock.t_ns, 0.001)
        board.tick(clock.t_ns)
    status = await host.ask(2, p.GetStatus())
    assert status.speeds_mps == (0.5, -0.25) and not status.watchdog_tripped
    expected = round(0.5 * 0.171 / wheels.m_per_tick)  # steps 30..200 inclusive move
    assert abs(status.ticks_left - expected) <= 1 and abs(status.ticks_right + expected / 2) <= 1


@pytest.mark.asyncio
async def test_watchdog_stops_wheels_in_board_time(rig):
    make, clock = rig
    wheels = RefWheels()
    board, host = make(b.WheelBoard, wheels)
    board.tick(clock.t_ns + 10_000 * MS)  # never commanded: not armed
    assert wheels.commands == [] and board.watchdog_trips == 0
    await host.ask(1, p.SetWheelSpeeds(1000, 1000))
    set_at = clock.t_ns
    board.tick(set_at + 250 * MS)
    assert len(wheels.commands) == 1
    clock.t_ns = set_at + 251 * MS
    board.tick(clock.t_ns)
    board.tick(clock.t_ns + MS)  # trips once, not every step
    assert wheels.commands[1:] == [(0.0, 0.0, clock.t_ns)] and board.watchdog_trips == 1
    assert (await host.ask(2, p.GetStatus())).watchdog_tripped
    assert not (await host.ask(3, p.SetWheelSpeeds(200, 200))).watchdog_tripped


@pytest.mark.asyncio
async def test_pan_moves_to_target_and_rejects_zero_speed(rig):
    make, _ = rig
    pan = RefPan()
    _, host = make(b.PanBoard, pan)
    status = await host.ask(1, p.SetPanTarget(-40, 400))
    assert (status.target_steps, status.position_steps, status.moving) == (-40, 0, True)
    for _ in range(200):
        pan.step(0.001)
    assert await host.ask(2, p.GetStatus()) == p.PanStatus(status.board_time_us, -40, -40, 0, False, False,
                                                           status.board_time_us, 1)
    assert await host.ask(3, p.SetPanTarget(10, 0)) == p.Nak(p.MsgType.SET_PAN_TARGET,
                                                               p.NakReason.BAD_VALUE)


@pytest.mark.asyncio
async def test_pan_status_says_which_request_the_target_came_with_and_when_it_was_taken_up(rig):
    make, clock = rig
    _, host = make(b.PanBoard, RefPan(), latency_ns=40 * MS)
    first = await host.ask(7, p.SetPanTarget(-40, 400))
    assert first.target_seq != 7  # arrived, not taken up yet: the firmware waits the latency
    clock.t_ns += 25 * MS
    second = await host.ask(8, p.SetPanTarget(-60, 400))
    assert second.target_seq != 7
    clock.t_ns += 20 * MS  # 45 ms after the first: it has been taken up, the second not yet
    s = await host.ask(9, p.GetStatus())
    assert (s.target_seq, s.target_taken_us) == (7, first.board_time_us + 40_000)
    clock.t_ns += 20 * MS
    s = await host.ask(10, p.GetStatus())
    assert (s.target_seq, s.target_taken_us) == (8, second.board_time_us + 40_000)


@pytest.mark.asyncio
async def test_kicker_fires_recharges_and_refuses(rig):
    make, clock = rig
    kickers = RefKickers(clock)
    _, host = make(b.KickerBoard, kickers, recharge_ms=300)
    first = await host.ask(1, p.Fire(p.FIRE_LEFT | p.FIRE_RIGHT, 100))
    assert (first.kicks_fired, first.pressure_cbar) == (2, 550)
    assert not first.ready and not first.refused
    clock.t_ns += 200 * MS
    assert (await host.ask(2, p.Fire(p.FIRE_LEFT, 100))).refused  # device still recharging
    clock.t_ns += 200 * MS
    assert (await host.ask(3, p.GetStatus())).ready  # 100 ms valve + 300 ms recharge passed
    kickers.pressure = 1.5
    empty = await host.ask(4, p.Fire(p.FIRE_RIGHT, 100))
    assert empty.refused and not empty.ready and empty.kicks_fired == 2
    assert await host.ask(5, p.Fire(4, 100)) == p.Nak(p.MsgType.FIRE, p.NakReason.BAD_VALUE)
    assert await host.ask(6, p.Fire(1, 0)) == p.Nak(p.MsgType.FIRE, p.NakReason.BAD_VALUE)


@pytest.mark.asyncio
async def test_retried_request_is_answered_again_not_repeated(rig):
    make, clock = rig
    kickers = RefKickers(clock)
    board, host = make(b.KickerBoard, kickers)
    frame = p.encode_frame(9, p.MsgType.FIRE, p.Fire(1, 50).encode())
    first, again = await host.send(frame + frame, replies=2)
    assert first == again and len(kickers.fired_at) == 1 and board.duplicates == 1
    assert not p.decode(again).refused


@pytest.mark.asyncio
async def test_naks_unknown_type_and_bad_length(rig):
    make, _ = rig
    board, host = make(b.WheelBoard, RefWheels())
    [unknown, reply_type, short] = await host.send(
        p.encode_frame(1, 0x7E) + p.encode_frame(2, p.MsgType.WHEEL_STATUS)
        + p.encode_frame(3, p.MsgType.SET_WHEEL_SPEEDS, b"\x01"), replies=3)
    assert p.decode(unknown) == p.Nak(0x7E, p.NakReason.UNKNOWN_TYPE)
    assert p.decode(reply_type) == p.Nak(p.MsgType.WHEEL_STATUS, p.NakReason.UNKNOWN_TYPE)
    assert p.decode(short) == p.Nak(p.MsgType.SET_WHEEL_SPEEDS, p.NakReason.BAD_LENGTH)
    assert board.rx_counts[0x7E] == 1 and board.rx_counts[p.MsgType.SET_WHEEL_SPEEDS] == 1


@pytest.mark.asyncio
async def test_garbage_on_the_line_is_counted_and_survived(rig):
    make, _ = rig
    board, host = make(b.PanBoard, RefPan())
    garbage = b"\x00\xff\xa5\x5a\x40junk\xa5\xa5\x5a\x10\x01\x02"
    [reply] = await host.send(garbage + p.encode_frame(4, p.MsgType.PING))
    assert reply.seq == 4 and p.decode(reply) == p.Pong(b"KRB-PAN")
    assert board.parser.counters.garbage_bytes == len(garbage)
    assert board.parser.counters.oversize == 1 and board.parser.counters.false_headers == 1


@pytest.mark.asyncio
async def test_wait_rx_and_wall_clock_receipt_time(rig):
    make, _ = rig
    board, host = make(b.WheelBoard, RefWheels())
    count = board.rx_counts[p.MsgType.SET_WHEEL_SPEEDS]
    assert not await board.wait_rx(p.MsgType.SET_WHEEL_SPEEDS, count, timeout_s=0.02)
    waiter = asyncio.create_task(board.wait_rx(p.MsgType.SET_WHEEL_SPEEDS, count, timeout_s=1.0))
    before = time.monotonic_ns()
    await host.send(p.encode_frame(1, p.MsgType.GET_STATUS))
    assert not waiter.done()  # another type does not wake it for good
    await host.send(p.encode_frame(2, p.MsgType.SET_WHEEL_SPEEDS, p.SetWheelSpeeds(1, 1).encode()))
    assert await waiter
    assert before <= board.last_rx_wall_ns <= time.monotonic_ns()
