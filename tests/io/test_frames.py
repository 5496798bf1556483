"""FrameRing: seqlocked camera frames in /dev/shm, within and across processes."""

import logging
import multiprocessing as mp
import os

import numpy as np
import pytest

from kerberos.io import frames as fr
from kerberos.io.frames import (FrameRing, FrameRingBusy, FrameRingInvalid, FrameRingMissing,
                                cleanup_stale, ring_name)

W, H = 8, 6
PREFIX = f"kerberos-test{os.getpid()}-"
SPAWN = mp.get_context("spawn")  # never fork a process that may hold zenoh threads


def frame(value: int) -> np.ndarray:
    """A (H, W, 3) uint8 frame, distinct per value."""
    return ((np.arange(H * W * 3, dtype=np.int64) + value) % 251).astype(np.uint8).reshape(H, W, 3)


@pytest.fixture
def name(request):
    n = PREFIX + request.node.name.replace("[", "_").replace("]", "").lower()[:40]
    yield n
    (fr.SHM_DIR / n).unlink(missing_ok=True)


@pytest.fixture
def rings(name):
    with FrameRing.create(name, W, H, n_slots=2) as writer, FrameRing.attach(name) as reader:
        yield writer, reader


def test_round_trip_in_one_process(rings):
    writer, reader = rings
    seq, slot = writer.write(frame(1), t_ns=123, meta=-1.25)
    view = reader.read(seq, slot)
    assert (seq, slot, view.t_ns, view.meta) == (1, 0, 123, -1.25)
    np.testing.assert_array_equal(view.pixels, frame(1))
    assert view.valid() and reader.write_count == 1
    seq2, slot2, buf = writer.begin_write()
    buf[:] = frame(2)
    assert reader.read(seq2, slot2) is None  # begun, not committed: not visible
    writer.commit(seq2, t_ns=456)
    np.testing.assert_array_equal(reader.latest().pixels, frame(2))
    assert reader.missed_reads == 0


def test_views_are_read_only_and_zero_copy(rings):
    writer, reader = rings
    seq, slot = writer.write(frame(1), t_ns=1)
    view = reader.read(seq, slot)
    assert view.pixels.base is reader._mm  # a view into the mapping, not a copy
    assert not view.pixels.flags.writeable
    assert not writer.read(seq, slot).pixels.flags.writeable
    writer.write(frame(2), t_ns=2)  # slot 1
    seq3, slot3, buf = writer.begin_write()  # wraps onto slot 0, under the held view
    assert slot3 == slot
    buf[:] = 7
    assert (view.pixels == 7).all()  # the held view shows the writer's new pixels


def test_torn_read_detected_after_wrap_around(rings):
    writer, reader = rings
    seq, slot = writer.write(frame(1), t_ns=1)
    view = reader.read(seq, slot)
    writer.write(frame(2), t_ns=2)
    assert view.valid()  # slot 0 not touched yet
    writer.write(frame(3), t_ns=3)  # seq 3 overwrites slot 0
    assert not view.valid()
    assert reader.torn_reads == 1


def test_read_of_overwritten_seq_is_none_and_counted(rings):
    writer, reader = rings
    for i in range(3):
        writer.write(frame(i), t_ns=i)
    assert reader.read(1, 0) is None
    assert reader.missed_reads == 1
    assert reader.read(3, 0).seq == 3
    assert reader.read(4, 1) is None and reader.missed_reads == 1  # not written yet: not a miss
    with pytest.raises(ValueError):
        reader.read(3, 1)


def test_writer_protocol_errors(rings):
    writer, reader = rings
    with pytest.raises(fr.FrameRingError):
        reader.begin_write()
    with pytest.raises(fr.FrameRingError):
        reader.unlink()
    seq, _, _ = writer.begin_write()
    with pytest.raises(fr.FrameRingError):
        writer.begin_write()
    with pytest.raises(fr.FrameRingError):
        writer.commit(seq + 1, t_ns=0)
    with pytest.raises(ValueError):
        writer.write(np.zeros((H, W, 1), np.uint8), t_ns=0)


def test_latest_on_empty_ring_is_none(rings):
    assert rings[1].latest() is None


def _reader_child(name, conn):
    """Spawned reader: for each (seq, slot) received, reply with the view's checksum."""
    with FrameRing.attach(name) as ring:
        while (msg := conn.recv()) is not None:
            view = ring.read(*msg)
            total = None if view is None else int(view.pixels.sum(dtype=np.int64))
            conn.send((total, view is not None and view.valid()))


def test_reader_in_another_process_and_segment_survives_it(name):
    with FrameRing.create(name, W, H, n_slots=3) as writer:
        conn, child_conn = SPAWN.Pipe()
        child = SPAWN.Process(target=_reader_child, args=(name, child_conn))
        child.start()
        try:
            for i in range(5):
                conn.send(writer.write(frame(i), t_ns=i))
                assert conn.recv() == (int(frame(i).sum(dtype=np.int64)), True)
            conn.send(None)
            child.join(30)
        finally:
            if child.is_alive():
                child.terminate()
        assert child.exitcode == 0
        assert (fr.SHM_DIR / name).exists()  # the 3.11 resource-tracker pitfall, avoided
        seq, slot = writer.write(frame(9), t_ns=9)
        with FrameRing.attach(name) as again:
            np.testing.assert_array_equal(again.read(seq, slot).pixels, frame(9))
    assert not (fr.SHM_DIR / name).exists()  # the owner unlinks at close


def _crash_owner(names):
    """Create rings and die without closing them, like a crashed camera driver."""
    for n in names:
        FrameRing.create(n, W, H)
    os._exit(0)


@pytest.fixture(scope="module")
def crashed():
    names = [PREFIX + "crashed", PREFIX + "stale-crashed"]  # for create, for cleanup_stale
    child = SPAWN.Process(target=_crash_owner, args=(names,))
    child.start()
    child.join(30)
    assert child.exitcode == 0 and all((fr.SHM_DIR / n).exists() for n in names)
    yield names
    for n in names:
        (fr.SHM_DIR / n).unlink(missing_ok=True)


def test_create_replaces_stale_segment_of_dead_owner(crashed, caplog):
    with caplog.at_level(logging.WARNING, logger=fr.__name__):
        with FrameRing.create(crashed[0], W, H) as ring:
            assert ring.write_count == 0 and ring.owner
    assert "stale" in caplog.text and crashed[0] in caplog.text


def test_create_replaces_segment_with_invalid_header(name):
    (fr.SHM_DIR / name).write_bytes(b"not a ring" * 10)
    with FrameRing.create(name, W, H) as ring, FrameRing.attach(name) as reader:
        assert reader.shape == (H, W, 3) and ring.owner


def test_create_refuses_a_live_owner(name):
    with FrameRing.create(name, W, H):
        with pytest.raises(FrameRingBusy, match=str(os.getpid())):
            FrameRing.create(name, W, H)
        with FrameRing.attach(name) as reader:  # the live ring is untouched
            assert reader.shape == (H, W, 3)


def test_cleanup_stale_removes_only_dead_owners(crashed):
    live, junk = PREFIX + "stale-live", fr.SHM_DIR / (PREFIX + "stale-junk")
    junk.write_bytes(b"x" * 100)
    try:
        with FrameRing.create(live, W, H):
            assert cleanup_stale(prefix=PREFIX + "stale-") == [crashed[1]]
            assert not (fr.SHM_DIR / crashed[1]).exists()
            assert (fr.SHM_DIR / live).exists() and junk.exists()
    finally:
        junk.unlink(missing_ok=True)


def test_attach_missing_ring_is_a_clear_error():
    with pytest.raises(FrameRingMissing, match="no frame ring") as info:
        FrameRing.attach(PREFIX + "nobody")
    assert isinstance(info.value, FileNotFoundError)


def test_attach_rejects_size_mismatch(name):
    with FrameRing.create(name, W, H):
        os.truncate(fr.SHM_DIR / name, 4096)
        with pytest.raises(FrameRingInvalid):
            FrameRing.attach(name)


@pytest.mark.parametrize("bad", ["", "../etc/passwd", "a/b", "Kerberos-k1-cam", "x y", ".hidden"])
def test_bad_names_rejected(bad):
    with pytest.raises(ValueError):
        FrameRing.attach(bad)
    with pytest.raises(ValueError):
        FrameRing.create(bad, W, H)


def test_ring_name():
    assert ring_name("k1", "stereo_left") == "kerberos-k1-stereo_left"
    with pytest.raises(ValueError):
        ring_name("k1", "Stereo-Left")
