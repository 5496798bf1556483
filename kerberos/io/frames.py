"""Camera frames in shared memory: one seqlocked ring of slots per camera.

A :class:`FrameRing` is a file in ``/dev/shm`` mapped with ``mmap`` by one
writer (the camera driver, the *owner*) and any number of readers.  Frames
never travel over the bus: the writer publishes a small descriptor
``(camera, seq, slot, t_ns)`` and a reader maps the slot without a copy.

Layout (little-endian, every block 64-byte aligned)::

    header  64 B: magic 8s | version u32 | n_slots u32 | width u32 | height u32
                  | channels u32 | dtype code u32 | owner pid i64
                  | owner start ticks u64 | write count u64 | spare 8 B
    slot i  64 B stamp: seq_begin u64 | seq_end u64 | t_ns i64 | meta f64 | spare
            pixels: height*width*channels*itemsize, padded to 64 B

Seqlock per slot: frame ``seq`` (1, 2, ...) goes to slot ``(seq-1) % n_slots``;
the writer sets ``seq_begin = seq`` before touching pixels and
``seq_end = seq`` after.  A reader accepts a slot only when
``seq_begin == seq_end == seq`` and, after processing the zero-copy view,
re-checks ``seq_begin == seq`` (:meth:`FrameView.valid`) to detect a torn read.
The ordering relies on x86-64 total store order (see docs/frames.md).

We do not use ``multiprocessing.shared_memory``: on Python 3.11 its resource
tracker unlinks a segment when any process that attached to it exits.
"""

from __future__ import annotations

import logging
import mmap
import os
import re
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from kerberos.errors import UserError

log = logging.getLogger(__name__)

SHM_DIR = Path("/dev/shm")
MAGIC = b"KRBRING\x00"
VERSION = 1
ALIGN = 64
HEADER_FMT = "<8sIIIIIIqQQ8x"
HEADER_SIZE = struct.calcsize(HEADER_FMT)  # 64
STAMP_SIZE = 64
# Offsets (bytes) of the header fields a live ring updates or a scan reads.
_PID_OFFSET, _START_OFFSET, _COUNT_OFFSET = 32, 40, 48
DTYPE_CODES = {np.dtype(np.uint8): 1, np.dtype(np.uint16): 2,
               np.dtype(np.int16): 3, np.dtype(np.float32): 4}
_CODE_DTYPES = {code: dt for dt, code in DTYPE_CODES.items()}
_NAME_RE = re.compile(r"^[a-z0-9][a-z0-9_-]{0,200}$")
_PART_RE = re.compile(r"^[a-z0-9][a-z0-9_]*$")
_LATEST_TRIES = 3  # a reader racing a fast writer gives up after this many misses

assert HEADER_SIZE == ALIGN


class FrameRingError(Exception):
    """Base class of frame ring errors."""


class FrameRingBusy(FrameRingError, UserError):
    """A segment of that name is owned by a live process (another match or stack of that robot)."""


class FrameRingMissing(FrameRingError, FileNotFoundError):
    """No segment of that name exists (the camera is not running)."""


class FrameRingInvalid(FrameRingError):
    """The segment exists but its header or size is not a ring we can read."""


def ring_name(robot: str, camera: str) -> str:
    """Segment name ``kerberos-<robot>-<camera>``; both parts lower_snake alnum."""
    for part in (robot, camera):
        if not _PART_RE.match(part):
            raise ValueError(f"bad ring name part {part!r}: use lower_snake_case alnum")
    return f"kerberos-{robot}-{camera}"


def _check_name(name: str) -> Path:
    if not _NAME_RE.match(name):
        raise ValueError(f"bad ring name {name!r}: lower-case alnum, '_' and '-' only")
    return SHM_DIR / name


def _align(n: int) -> int:
    return (n + ALIGN - 1) // ALIGN * ALIGN


def _start_ticks(pid: int) -> int:
    """Process start time in clock ticks since boot (0 if unknown); guards pid reuse."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return 0
    return int(stat.rsplit(")", 1)[1].split()[19])  # field 22 of proc(5)


def _pid_alive(pid: int, start_ticks: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # exists, owned by another user
    return start_ticks == 0 or _start_ticks(pid) in (0, start_ticks)


def _owner_of(path: Path) -> tuple[int, int] | None:
    """(pid, start ticks) from a segment header, None if it is not one of ours."""
    try:
        with open(path, "rb") as f:
            head = f.read(HEADER_SIZE)
    except OSError:
        return None
    if len(head) < HEADER_SIZE or head[:8] != MAGIC:
        return None
    return struct.unpack_from("<qQ", head, _PID_OFFSET)


@dataclass(frozen=True, slots=True)
class FrameView:
    """A zero-copy, read-only view of one complete frame in a ring.

    ``pixels`` has shape (height, width, channels) and the ring's dtype; it
    aliases shared memory, so call :meth:`valid` after using it and drop the
    result if it returns False.
    """

    seq: int
    slot: int
    t_ns: int
    meta: float
    pixels: np.ndarray
    _ring: FrameRing = field(repr=False)

    def valid(self) -> bool:
        """True while the writer has not started overwriting this slot."""
        ok = int(self._ring._stamps[self.slot, 0]) == self.seq
        if not ok:
            self._ring.torn_reads += 1
        return ok


class FrameRing:
    """One camera's ring of ``n_slots`` frames in ``/dev/shm``; use create/attach."""

    def __init__(self, name: str, mm: mmap.mmap, owner: bool, inode: int = 0) -> None:
        hdr = struct.unpack_from(HEADER_FMT, mm, 0)
        self._inode = inode
        _, _, self.n_slots, self.width, self.height, self.channels, code, _, _, _ = hdr
        self.name, self.owner, self._mm = name, owner, mm
        self.dtype = _CODE_DTYPES[code]
        self.shape = (self.height, self.width, self.channels)
        nbytes = self.height * self.width * self.channels * self.dtype.itemsize
        self.slot_stride = STAMP_SIZE + _align(nbytes)
        self.torn_reads = 0
        self.missed_reads = 0
        self._pending: int | None = None
        self._closed = False
        # Views made once: header write count, per-slot stamps and pixels.
        self._count = np.ndarray((1,), np.uint64, mm, _COUNT_OFFSET)
        stamp_args = dict(buffer=mm, offset=HEADER_SIZE, strides=(self.slot_stride, 8))
        self._stamps = np.ndarray((self.n_slots, 2), np.uint64, **stamp_args)
        self._t_ns = np.ndarray((self.n_slots,), np.int64, mm, HEADER_SIZE + 16,
                                (self.slot_stride,))
        self._meta = np.ndarray((self.n_slots,), np.float64, mm, HEADER_SIZE + 24,
                                (self.slot_stride,))
        self._pixels = [
            np.ndarray(self.shape, self.dtype, mm,
                       HEADER_SIZE + i * self.slot_stride + STAMP_SIZE)
            for i in range(self.n_slots)
        ]

    # ----------------------------------------------------------- lifecycle
    @classmethod
    def create(cls, name: str, width: int, height: int, channels: int = 3,
               n_slots: int = 4, dtype=np.uint8) -> FrameRing:
        """Create and own a ring; replace a stale segment left by a dead owner.

        Error handling: FrameRingBusy if the owner of an existing segment of
        that name is alive; ValueError for a bad name, size or dtype.
        """
        path = _check_name(name)
        dt = np.dtype(dtype)
        if dt not in DTYPE_CODES:
            raise ValueError(f"unsupported dtype {dt}; use one of {list(DTYPE_CODES)}")
        if min(width, height, channels) < 1 or n_slots < 2:
            raise ValueError("width, height, channels >= 1 and n_slots >= 2 required")
        stride = STAMP_SIZE + _align(width * height * channels * dt.itemsize)
        size = HEADER_SIZE + n_slots * stride
        header = struct.pack(HEADER_FMT, MAGIC, VERSION, n_slots, width, height,
                             channels, DTYPE_CODES[dt], os.getpid(),
                             _start_ticks(os.getpid()), 0)
        # Initialise under a private name, then link: readers never see a
        # half-written header and two creators cannot both win.
        tmp = SHM_DIR / f".{name}.{os.getpid()}.tmp"
        tmp.unlink(missing_ok=True)  # only a dead process of our pid can have left it
        fd = os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_RDWR, 0o644)
        try:
            os.ftruncate(fd, size)  # zero-filled: every stamp starts at seq 0
            os.pwrite(fd, header, 0)
            cls._publish(tmp, path)
            mm = mmap.mmap(fd, size)
            inode = os.fstat(fd).st_ino
        finally:
            os.close(fd)
            tmp.unlink(missing_ok=True)
        return cls(name, mm, owner=True, inode=inode)

    @staticmethod
    def _publish(tmp: Path, path: Path) -> None:
        try:
            os.link(tmp, path)
            return
        except FileExistsError:
            pass
        owner = _owner_of(path)
        if owner is not None and _pid_alive(*owner):
            raise FrameRingBusy(f"frame ring {path.name} is owned by live pid {owner[0]}: another match or "
                                f"stack runs under this robot name (stop it, or choose another bus.robot)")
        why = "invalid header" if owner is None else f"dead owner pid {owner[0]}"
        log.warning("replacing stale frame ring %s (%s)", path.name, why)
        path.unlink(missing_ok=True)
        os.link(tmp, path)

    @classmethod
    def attach(cls, name: str) -> FrameRing:
        """Map an existing ring read-only as a reader.

        Error handling: FrameRingMissing if no such segment; FrameRingInvalid
        if magic, version, dtype or file size do not match.
        """
        path = _check_name(name)
        try:
            fd = os.open(path, os.O_RDONLY)
        except FileNotFoundError:
            raise FrameRingMissing(f"no frame ring {name!r} in {SHM_DIR} "
                                   "(is its camera running?)") from None
        try:
            size = os.fstat(fd).st_size
            if size < HEADER_SIZE:
                raise FrameRingInvalid(f"frame ring {name!r} is too small ({size} B)")
            hdr = struct.unpack(HEADER_FMT, os.pread(fd, HEADER_SIZE, 0))
            magic, version, n_slots, width, height, channels, code = hdr[:7]
            if magic != MAGIC or version != VERSION or code not in _CODE_DTYPES:
                raise FrameRingInvalid(f"frame ring {name!r}: bad magic/version/dtype")
            nbytes = width * height * channels * _CODE_DTYPES[code].itemsize
            if n_slots < 2 or size != HEADER_SIZE + n_slots * (STAMP_SIZE + _align(nbytes)):
                raise FrameRingInvalid(f"frame ring {name!r}: size {size} B does not "
                                       "match its header")
            mm = mmap.mmap(fd, size, access=mmap.ACCESS_READ)
            inode = os.fstat(fd).st_ino
        finally:
            os.close(fd)
        return cls(name, mm, owner=False, inode=inode)

    def close(self) -> None:
        """Unmap; the owner also unlinks the segment.  Readers never unlink."""
        if self._closed:
            return
        self._closed = True
        if self.owner:
            self.unlink()
        self._count = self._stamps = self._t_ns = self._meta = None
        self._pixels = []
        try:
            self._mm.close()
        except BufferError:
            # Views still held by the caller keep the mapping; it goes with them.
            log.debug("frame ring %s: views still alive, unmapping later", self.name)

    def replaced(self) -> bool:
        """True when the name now stands for another segment (its owner made it anew) or none."""
        try:
            return os.stat(SHM_DIR / self.name).st_ino != self._inode
        except FileNotFoundError:
            return True

    def unlink(self) -> None:
        """Remove the segment name (owner only); mapped readers keep their memory."""
        if not self.owner:
            raise FrameRingError("only the owner of a frame ring may unlink it")
        (SHM_DIR / self.name).unlink(missing_ok=True)

    def __enter__(self) -> FrameRing:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -------------------------------------------------------------- writer
    @property
    def write_count(self) -> int:
        """Number of committed frames, which is also the newest complete seq."""
        return int(self._count[0])

    def slot_of(self, seq: int) -> int:
        """The slot that frame ``seq`` (>= 1) is written to."""
        return (seq - 1) % self.n_slots

    def begin_write(self) -> tuple[int, int, np.ndarray]:
        """Start frame ``seq = write_count + 1``: returns (seq, slot, writable view).

        The view has shape (height, width, channels); fill it, then call
        :meth:`commit`.  From this call on readers see the slot as in progress.
        """
        if not self.owner:
            raise FrameRingError("readers cannot write")
        if self._pending is not None:
            raise FrameRingError(f"frame {self._pending} begun but not committed")
        seq = self.write_count + 1
        slot = self.slot_of(seq)
        self._stamps[slot, 0] = seq  # seq_begin first: readers now reject the slot
        self._pending = seq
        return seq, slot, self._pixels[slot]

    def commit(self, seq: int, t_ns: int, meta: float = 0.0) -> None:
        """Finish frame ``seq`` captured at ``t_ns``; ``meta`` e.g. the pan angle (rad)."""
        if seq != self._pending:
            raise FrameRingError(f"commit of frame {seq}, but {self._pending} is pending")
        slot = self.slot_of(seq)
        self._t_ns[slot] = t_ns
        self._meta[slot] = meta
        self._stamps[slot, 1] = seq  # seq_end last: the frame is now complete
        self._count[0] = seq
        self._pending = None

    def write(self, frame: np.ndarray, t_ns: int, meta: float = 0.0) -> tuple[int, int]:
        """Copy ``frame`` (height, width, channels) into the next slot; returns (seq, slot)."""
        if frame.shape != self.shape:
            raise ValueError(f"frame shape {frame.shape} != ring shape {self.shape}")
        seq, slot, view = self.begin_write()
        np.copyto(view, frame, casting="same_kind")
        self.commit(seq, t_ns, meta)
        return seq, slot

    # -------------------------------------------------------------- reader
    def read(self, seq: int, slot: int) -> FrameView | None:
        """Zero-copy view of frame ``seq`` if ``slot`` holds it complete, else None.

        None with ``missed_reads`` counted when the frame was overwritten
        already; None uncounted when it is not committed yet.
        """
        if slot != self.slot_of(seq):
            raise ValueError(f"frame {seq} lives in slot {self.slot_of(seq)}, not {slot}")
        view = self._try_read(seq, slot)
        if view is None and int(self._stamps[slot].max()) > seq:
            self.missed_reads += 1
        return view

    def _try_read(self, seq: int, slot: int) -> FrameView | None:
        # seq_end, then the stamps, then seq_begin: the mirror of the writer's order.
        if int(self._stamps[slot, 1]) != seq:
            return None
        t_ns, meta = int(self._t_ns[slot]), float(self._meta[slot])
        if int(self._stamps[slot, 0]) != seq:
            return None
        pixels = self._pixels[slot]
        if self.owner:
            pixels = pixels.view()
            pixels.flags.writeable = False
        return FrameView(seq, slot, t_ns, meta, pixels, self)

    def latest(self) -> FrameView | None:
        """The newest complete frame, or None if none was written yet."""
        for _ in range(_LATEST_TRIES):
            seq = self.write_count
            if seq == 0:
                return None
            view = self._try_read(seq, self.slot_of(seq))
            if view is not None:
                return view
        return None


def cleanup_stale(prefix: str = "kerberos-", directory: Path = SHM_DIR) -> list[str]:
    """Unlink ring segments named ``prefix*`` whose owner process is dead.

    Files without our magic are left alone (they may not be rings).
    Returns the names removed.
    """
    removed = []
    for tmp in directory.glob(f".{prefix}*.tmp"):  # a creator died mid-create
        pid = tmp.name.rsplit(".", 2)[-2]
        if pid.isdigit() and not _pid_alive(int(pid), 0):
            tmp.unlink(missing_ok=True)
    for path in sorted(directory.glob(f"{prefix}*")):
        owner = _owner_of(path)
        if owner is None or _pid_alive(*owner):
            continue
        log.warning("removing stale frame ring %s (dead owner pid %d)", path.name, owner[0])
        path.unlink(missing_ok=True)
        removed.append(path.name)
    return removed
