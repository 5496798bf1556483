"""The sans-IO board codec: CRC, framing, every message, and the resynchronising parser."""

import random
import re
from pathlib import Path

import pytest

from kerberos.io import protocol as p


def crc_bitwise(data: bytes) -> int:
    """Independent bit-at-a-time CRC-16/CCITT-FALSE, to check the library one."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def test_crc_check_value():
    assert p.crc16_ccitt_false(b"123456789") == 0x29B1
    data = bytes(random.Random(1).randrange(256) for _ in range(300))
    assert p.crc16_ccitt_false(data) == crc_bitwise(data)


def test_frame_layout_is_little_endian():
    wire = p.encode_frame(7, p.MsgType.SET_WHEEL_SPEEDS, p.SetWheelSpeeds(-2, 300).encode())
    body = bytes([4, 7, 0x10, 0xFE, 0xFF, 0x2C, 0x01])
    assert wire == b"\xa5\x5a" + body + crc_bitwise(body).to_bytes(2, "little")


EXAMPLES = [
    p.Ping(), p.GetStatus(), p.Pong(b"KRB-WHEEL"), p.Pong(b"X" * 16),
    p.Nak(0x7E, p.NakReason.UNKNOWN_TYPE), p.Nak(0x12, p.NakReason.BAD_VALUE),
    p.SetWheelSpeeds(-32768, 32767), p.SetWheelSpeeds(1500, -1499),
    p.WheelStatus(0xFFFF_FFFF, -2**31, 2**31 - 1, -1800, 1799, True),
    p.WheelStatus(12, 3, -4, 0, 5, False),
    p.SetPanTarget(-222, 800), p.PanStatus(99, -100, 222, -350, True), p.PanStatus(0, 5, 5, 0, False, False, 2**32 - 1, 255),
    p.HomePan(), p.PanStatus(7, 40, 0, -800, True, True),
    p.Fire(p.FIRE_LEFT | p.FIRE_RIGHT, 1000), p.KickerStatus(1, 650, 3, True, False),
    p.KickerStatus(2, 0, 65535, False, True),
]
PAYLOAD_LEN = {  # the byte tables of docs/protocol.md
    p.Ping: 0, p.GetStatus: 0, p.Nak: 2, p.SetWheelSpeeds: 4, p.WheelStatus: 17,
    p.SetPanTarget: 4, p.HomePan: 0, p.PanStatus: 16, p.Fire: 3, p.KickerStatus: 9,
}


def test_examples_cover_every_message():
    assert {type(m) for m in EXAMPLES} == set(p.MESSAGES.values())


@pytest.mark.parametrize("msg", EXAMPLES, ids=repr)
def test_round_trip_every_message(msg):
    parser = p.FrameParser()
    [frame] = parser.feed(p.encode_frame(200, msg.TYPE, msg.encode()))
    assert frame.seq == 200 and frame.type == msg.TYPE
    assert p.decode(frame) == msg
    assert p.decode_as(frame, type(msg)) == msg
    if type(msg) in PAYLOAD_LEN:
        assert len(frame.payload) == PAYLOAD_LEN[type(msg)]


def test_unknown_flag_bits_are_ignored():
    payload = bytearray(p.WheelStatus(1, 2, 3, 4, 5, False).encode())
    payload[-1] = 0xFE
    assert p.WheelStatus.decode(bytes(payload)).watchdog_tripped is False


@pytest.mark.parametrize("bad", [
    lambda: p.SetWheelSpeeds(40000, 0).encode(),
    lambda: p.SetPanTarget(0, -1).encode(),
    lambda: p.Pong(b"").encode(),
    lambda: p.encode_frame(256, 1),
    lambda: p.encode_frame(0, 1, bytes(p.MAX_PAYLOAD + 1)),
])
def test_unencodable_values_are_our_bug(bad):
    with pytest.raises(ValueError):
        bad()


@pytest.mark.parametrize("frame,cls", [
    (p.Frame(0, p.MsgType.WHEEL_STATUS, bytes(16)), p.WheelStatus),
    (p.Frame(0, p.MsgType.PING, b"\x00"), p.Ping),
    (p.Frame(0, 0x7E, b""), None),
    (p.Frame(0, p.MsgType.NAK, b"\x10\x09"), p.Nak),
    (p.Frame(0, p.MsgType.PAN_STATUS, bytes(9)), p.WheelStatus),
])
def test_malformed_peer_messages_are_protocol_errors(frame, cls):
    with pytest.raises(p.ProtocolError):
        p.decode(frame) if cls is None else p.decode_as(frame, cls)


def frames_of(n: int, seed: int = 0) -> list[p.Frame]:
    rng = random.Random(seed)
    return [p.Frame(i & 0xFF, rng.randrange(256), rng.randbytes(rng.randrange(p.MAX_PAYLOAD + 1)))
            for i in range(n)]


def wire(frame: p.Frame) -> bytes:
    return p.encode_frame(frame.seq, frame.type, frame.payload)


def test_split_frames_one_byte_at_a_time():
    sent = frames_of(20)
    parser = p.FrameParser()
    got = [f for byte in b"".join(map(wire, sent)) for f in parser.feed(bytes([byte]))]
    assert got == sent
    assert parser.counters.frames_ok == 20 and parser.counters.garbage_bytes == 0


def test_resyncs_after_random_garbage_in_random_chunks():
    rng = random.Random(42)
    sent = frames_of(200, seed=1)
    stream, garbage = bytearray(), 0
    for frame in sent:
        noise = rng.randbytes(rng.randrange(12))
        if rng.random() < 0.3:  # noise that looks like a header, with any LEN
            noise += p.SYNC + bytes([rng.randrange(256)]) + rng.randbytes(rng.randrange(4))
        stream += noise + wire(frame)
        garbage += len(noise)
    parser, got, pos = p.FrameParser(), [], 0
    while pos < len(stream):
        step = rng.randrange(1, 64)
        got += parser.feed(bytes(stream[pos:pos + step]))
        pos += step
    assert got == sent
    assert parser.counters.garbage_bytes == garbage
    assert parser.counters.resyncs > 0 and parser.counters.oversize > 0


def test_corrupted_frame_dropped_following_frame_kept():
    a, b, c = frames_of(3)
    bad = bytearray(wire(b))
    bad[6] ^= 0x01  # first payload byte
    parser = p.FrameParser()
    assert parser.feed(wire(a) + bytes(bad) + wire(c)) == [a, c]
    assert parser.counters.crc_errors == 1
    assert parser.counters.garbage_bytes == len(bad)


def test_fake_header_does_not_hold_back_a_good_frame():
    good = p.Frame(9, p.MsgType.PAN_STATUS, p.PanStatus(1, 2, 3, 40, True).encode())
    parser = p.FrameParser()
    # LEN 30 claims more bytes than follow: waiting for them would stall the good frame
    assert parser.feed(p.SYNC + b"\x1e\x00" + wire(good)) == [good]
    assert parser.counters.false_headers == 1


def test_sync_split_across_feeds_and_memory_stays_bounded():
    good = frames_of(1)[0]
    parser = p.FrameParser()
    assert parser.feed(random.Random(3).randbytes(5000).replace(p.SYNC, b"") + wire(good)[:1]) == []
    assert len(parser._buf) < p.MAX_FRAME
    assert parser.feed(wire(good)[1:]) == [good]


def test_docs_examples_are_valid_frames():
    doc = (Path(__file__).parents[2] / "docs" / "protocol.md").read_text()
    examples = re.findall(r"`(A5 5A(?: [0-9A-F]{2})+)`", doc)
    assert len(examples) == 10
    for text in examples:
        parser = p.FrameParser()
        [frame] = parser.feed(bytes.fromhex(text))
        assert parser.counters.garbage_bytes == 0
        p.decode(frame)
