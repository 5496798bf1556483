"""SerialLink and the board clients over a real pty, against the simulated boards."""

import asyncio
import os
from types import SimpleNamespace

import pytest
import pytest_asyncio

from kerberos.io import protocol as p
from kerberos.io.serial_link import (
    MAX_RETRIES, BoardNak, BoardTimeout, KickerBoardClient, PanBoardClient, SerialLink,
    WheelBoardClient, WrongBoard,
)
from kerberos.sim import boards as b

MS = 1_000_000


class Clock:
    t_ns = 5_000 * MS

    def now_ns(self) -> int:
        return self.t_ns


class Wheels:
    """Test wheel model: remembers commands, reports set encoder ticks and speeds."""

    def __init__(self) -> None:
        self.commands: list[tuple[float, float, int]] = []
        self.ticks = (0, 0)
        self.speeds = (0.0, 0.0)

    def set_wheel_speeds(self, left_mps, right_mps, apply_at_ns):
        self.commands.append((left_mps, right_mps, apply_at_ns))
        self.speeds = (left_mps, right_mps)

    def encoder_ticks(self):
        return self.ticks

    def wheel_speeds_mps(self):
        return self.speeds


class Kickers:
    def __init__(self) -> None:
        self.fired: list[tuple[int, int, int]] = []

    def fire(self, mask, duration_ms, apply_at_ns):
        self.fired.append((mask, duration_ms, apply_at_ns))
        return True

    def pressure_bar(self):
        return 7.25

    def kicks_fired(self):
        return len(self.fired)


@pytest_asyncio.fixture
async def wheel_line():
    """A WheelBoardClient and a WheelBoard on one pty; everything closed after."""
    clock, wheels = Clock(), Wheels()
    master, path = b.open_pty_pair()
    board = b.WheelBoard(master, wheels, clock.now_ns, latency_ns=2 * MS)
    board.start()
    link = await SerialLink.open(path, first_seq=0)
    yield SimpleNamespace(client=WheelBoardClient(link), board=board, wheels=wheels,
                          clock=clock, path=path)
    await link.close()
    board.close()


@pytest.mark.asyncio
async def test_set_speeds_and_status_carry_device_state(wheel_line):
    client, wheels, clock = wheel_line.client, wheel_line.wheels, wheel_line.clock
    wheels.ticks = (123_456, -789)
    status = await client.set_speeds(0.5, -0.25)
    assert wheels.commands == [(0.5, -0.25, clock.t_ns + 2 * MS)]
    assert (status.ticks_left, status.ticks_right) == (123_456, -789)
    assert status.speeds_mps == (0.5, -0.25) and status.board_time_us == clock.t_ns // 1000
    wheels.ticks = (2**31 + 5, 0)  # cumulative ticks wrap as int32 on the wire
    assert (await client.status()).ticks_left == -2**31 + 5
    assert client.link.counters.requests == 2 and client.link.counters.retries == 0


@pytest.mark.asyncio
async def test_ping_and_verify_identify_the_board(wheel_line):
    client = wheel_line.client
    assert await client.ping() == "KRB-WHEEL"
    await client.verify()
    with pytest.raises(WrongBoard):
        await PanBoardClient(client.link).verify()


@pytest.mark.asyncio
async def test_unknown_type_raises_board_nak(wheel_line):
    client = wheel_line.client
    with pytest.raises(BoardNak) as err:
        await client.link.request(0x7E)
    assert err.value.nak == p.Nak(0x7E, p.NakReason.UNKNOWN_TYPE)
    with pytest.raises(BoardNak):  # a pan request sent to the wheel board
        await PanBoardClient(client.link).set_target(10, 100)
    assert client.link.counters.naks == 2


@pytest.mark.asyncio
async def test_garbage_both_ways_between_requests_is_survived_and_counted(wheel_line):
    client, board = wheel_line.client, wheel_line.board
    to_host = b"\x13\xa5\x5a\x20\x00\x00noise"  # fake header claiming 32 bytes
    to_board = b"\xa5\x5a\xff\x00\x00\xa5"
    side = os.open(wheel_line.path, os.O_WRONLY | os.O_NOCTTY)  # a second writer on the line
    try:
        for i in range(5):
            os.write(board.fd, to_host)
            os.write(side, to_board)
            assert (await client.set_speeds(0.1 * i, 0.0)).speed_left_mmps == 100 * i
    finally:
        os.close(side)
    assert client.link.parser.counters.garbage_bytes == 5 * len(to_host)
    assert board.parser.counters.garbage_bytes == 5 * len(to_board)
    assert client.link.counters.retries == 0


@pytest.mark.asyncio
async def test_stale_reply_is_dropped_seq_wraps_and_fds_are_released():
    fds_before = len(os.listdir("/proc/self/fd"))
    master, path = b.open_pty_pair()
    board = b.WheelBoard(master, Wheels(), Clock().now_ns)
    board.start()
    async with await SerialLink.open(path, first_seq=254) as link:
        client = WheelBoardClient(link)
        os.write(master, p.encode_frame(254 ^ 0x80, p.MsgType.PONG, b"LATE"))
        for _ in range(4):  # SEQ 254, 255, 0, 1
            assert await client.ping() == "KRB-WHEEL"
        assert link.counters.stale_frames == 1 and link.counters.replies == 4
    board.close()
    assert len(os.listdir("/proc/self/fd")) == fds_before


@pytest.mark.asyncio
async def test_silent_board_times_out_after_retries():
    master, path = b.open_pty_pair()
    try:
        async with await SerialLink.open(path, first_seq=7) as link:
            with pytest.raises(BoardTimeout):
                await WheelBoardClient(link, timeout_s=0.01).set_speeds(1.0, 1.0)
            assert link.counters.retries == MAX_RETRIES and link.counters.timeouts == 1
            sent = p.FrameParser().feed(os.read(master, 4096))
        assert len(sent) == 1 + MAX_RETRIES and all(f.seq == 7 for f in sent)
    finally:
        b.close_pty_pair(master)


@pytest.mark.asyncio
async def test_lost_reply_is_retried_and_the_kick_fires_once():
    master, path = b.open_pty_pair()
    kickers = Kickers()
    board = b.KickerBoard(master, kickers, Clock().now_ns)
    real_write, dropped = board._write, []
    board._write = lambda data: dropped.append(data) if not dropped else real_write(data)
    board.start()
    async with await SerialLink.open(path) as link:
        status = await KickerBoardClient(link, timeout_s=0.02).fire(KickerBoardClient.LEFT, 80)
        assert link.counters.retries == 1
    board.close()
    assert len(kickers.fired) == 1 and board.duplicates == 1
    assert (status.kicks_fired, status.pressure_cbar, status.refused) == (1, 725, False)


@pytest.mark.asyncio
async def test_concurrent_requests_are_serialised(wheel_line):
    client, board = wheel_line.client, wheel_line.board
    statuses = await asyncio.gather(*(client.set_speeds(i / 100, 0.0) for i in range(20)))
    assert [s.speed_left_mmps for s in statuses] == [10 * i for i in range(20)]
    assert board.rx_counts[p.MsgType.SET_WHEEL_SPEEDS] == 20 and board.duplicates == 0


@pytest.mark.asyncio
async def test_watchdog_stops_wheels_when_host_goes_quiet(wheel_line):
    client, board, wheels, clock = (wheel_line.client, wheel_line.board, wheel_line.wheels,
                                    wheel_line.clock)
    await client.set_speeds(1.0, 1.0)
    set_at = clock.t_ns
    for _ in range(30):  # 300 ms of 10 ms physics steps, no SET
        clock.t_ns += 10 * MS
        board.tick(clock.t_ns)
    assert wheels.commands[-1] == (0.0, 0.0, set_at + 260 * MS)  # first step past 250 ms
    assert (await client.status()).watchdog_tripped
    assert not (await client.set_speeds(0.2, 0.2)).watchdog_tripped
