"""Benchmark: one camera frame from one process to another on this machine.

Options, all measured in ONE run against the same spawned reader process:

- ``ring``: :class:`~kerberos.io.frames.FrameRing` (one copy into the slot)
  plus a msgpack descriptor over zenoh; the reader maps the slot, no copy.
- ``zenoh_put``: the frame bytes as a zenoh payload, default config (zenoh
  1.x may move large payloads into its own shared memory between local peers).
- ``zenoh_put_tcp``: the same with ``transport/shared_memory/enabled`` false.
- ``zenoh_shm``: zenoh's explicit shm API (``ShmProvider.alloc`` -> ``ZShmMut``).
- the floor: a plain numpy copy of one frame in one process.

Latency is measured lockstep (one frame in flight) from "writer has the frame"
to "reader holds a readable array" using CLOCK_MONOTONIC, which all processes
share; throughput with ``WINDOW`` frames in flight, acknowledged by the reader.
Run ``python -m kerberos.bench.frames`` for both frame sizes.
"""

from __future__ import annotations

import importlib.metadata
import multiprocessing as mp
import os
import platform
import queue
import socket
import time

import msgpack
import numpy as np
import zenoh

from kerberos.bench._frames_reader import (ACK_TIMEOUT_S, KEY_ACK, KEY_DATA, BenchError,
                                           child_main, zenoh_config)
from kerberos.io.frames import SHM_DIR, FrameRing

OPTIONS = ("ring", "zenoh_put", "zenoh_put_tcp", "zenoh_shm")
N_SLOTS = 4
WINDOW = N_SLOTS - 1  # frames in flight: one fewer than slots, so the writer never laps the reader
N_DISTINCT = 4  # distinct random frames cycled through, with known row checksums
READY_TIMEOUT_S = 30.0  # first command waits for the child's interpreter and imports
HANDSHAKE_TIMEOUT_S = 10.0
PING_INTERVAL_S = 0.05
JOIN_TIMEOUT_S = 10.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _make_frames(width: int, height: int):
    """N_DISTINCT random (height, width, 3) uint8 frames, a row index and its checksum each."""
    rng = np.random.default_rng(2001)
    frames = [rng.integers(0, 256, (height, width, 3), np.uint8) for _ in range(N_DISTINCT)]
    rows = [(37 * i + 11) % height for i in range(N_DISTINCT)]
    checks = [int(f[r].sum(dtype=np.int64)) for f, r in zip(frames, rows)]
    return frames, rows, checks


def _floor(frames: list[np.ndarray], n: int) -> dict:
    """The floor: np.copyto of one frame into a preallocated array, in this process."""
    dst = np.empty_like(frames[0])
    times = np.empty(n, np.int64)
    t_start = time.perf_counter_ns()
    for i in range(n):
        t0 = time.perf_counter_ns()
        np.copyto(dst, frames[i % N_DISTINCT])
        times[i] = time.perf_counter_ns() - t0
    elapsed = (time.perf_counter_ns() - t_start) / 1e9
    return {"p50_us": float(np.percentile(times, 50)) / 1e3,
            "p99_us": float(np.percentile(times, 99)) / 1e3, "fps": n / elapsed}


# ------------------------------------------------------------------ writer (parent)
def _make_sender(option: str, pub, ring: FrameRing, nbytes: int):
    """send(frame, row, check) for one option; the shm provider is made here, up front."""
    pack = msgpack.packb
    if option == "ring":
        def send(frame, row, check):
            t_ready = time.monotonic_ns()
            seq, slot, view = ring.begin_write()
            np.copyto(view, frame)
            t_ns = time.monotonic_ns()
            ring.commit(seq, t_ns)
            pub.put(pack({"camera": "bench", "seq": seq, "slot": slot, "t_ns": t_ns,
                          "t_ready": t_ready, "row": row, "check": check}))
        return send
    meta = {"seq": 0}
    if option in ("zenoh_put", "zenoh_put_tcp"):
        def send(frame, row, check):
            meta["seq"] += 1
            t_ready = time.monotonic_ns()
            pub.put(frame.tobytes(), attachment=pack({**meta, "t_ready": t_ready,
                                                      "row": row, "check": check}))
        return send
    import zenoh.shm as zshm  # absent when zenoh is built without shared memory
    provider = zshm.ShmProvider.default_backend(nbytes * (WINDOW + 2))
    policy = zshm.GarbageCollect()  # reclaim buffers the reader has dropped

    def send(frame, row, check):
        meta["seq"] += 1
        t_ready = time.monotonic_ns()
        buf = provider.alloc(nbytes, policy)
        buf[0:nbytes] = frame.tobytes()  # ZShmMut takes bytes only: no buffer protocol
        pub.put(buf, attachment=pack({**meta, "t_ready": t_ready, "row": row, "check": check}))
    return send


def _next_ack(acks: queue.SimpleQueue, want_ping: bool) -> dict:
    while True:
        try:
            ack = msgpack.unpackb(acks.get(timeout=ACK_TIMEOUT_S))
        except queue.Empty:
            raise BenchError(f"no ack from the reader within {ACK_TIMEOUT_S} s") from None
        if ("ping" in ack) == want_ping:
            return ack


def _handshake(pub, acks: queue.SimpleQueue) -> None:
    """Ping until the reader answers: both sides' declarations have propagated."""
    deadline = time.monotonic() + HANDSHAKE_TIMEOUT_S
    i = 0
    while time.monotonic() < deadline:
        pub.put(b"", attachment=msgpack.packb({"ping": i}))
        i += 1
        try:
            if "ping" in msgpack.unpackb(acks.get(timeout=PING_INTERVAL_S)):
                return
        except queue.Empty:
            continue
    raise BenchError(f"reader did not answer pings within {HANDSHAKE_TIMEOUT_S} s")


def _stream(send, acks, data, n: int, window: int) -> float:
    """Send n frames keeping at most ``window`` unacknowledged; returns seconds taken."""
    frames, rows, checks = data
    sent = done = 0
    t0 = time.perf_counter()
    while done < n:
        while sent - done < window and sent < n:
            k = sent % N_DISTINCT
            send(frames[k], rows[k], checks[k])
            sent += 1
        _next_ack(acks, want_ping=False)
        done += 1
    return time.perf_counter() - t0


class _ReaderFailed(BenchError):
    """The reader reported an error: it has already left the option."""


def _expect(conn, what: str, timeout_s: float, child) -> object:
    deadline = time.monotonic() + timeout_s
    while not conn.poll(PING_INTERVAL_S):
        if not child.is_alive():
            raise _ReaderFailed(f"reader process died (exit code {child.exitcode})")
        if time.monotonic() > deadline:
            raise BenchError(f"reader process sent no {what!r} within {timeout_s} s")
    msg = conn.recv()
    if msg[0] == "error":
        raise _ReaderFailed(f"reader process: {msg[1]}")
    return msg[1] if len(msg) > 1 else None


def _run_option(option: str, conn, child, ring: FrameRing, data, n: int) -> dict:
    """Both phases of one option; returns the reader's record plus the throughput time."""
    port, nbytes = _free_port(), data[0][0].nbytes
    session = zenoh.open(zenoh_config("listen", port, option != "zenoh_put_tcp"))
    try:
        acks = queue.SimpleQueue()
        session.declare_subscriber(KEY_ACK, lambda s: acks.put(s.payload.to_bytes()))
        pub = session.declare_publisher(KEY_DATA,
                                        congestion_control=zenoh.CongestionControl.BLOCK,
                                        express=True)
        send = _make_sender(option, pub, ring, nbytes)
        conn.send(("open", {"option": option, "port": port, "shm": option != "zenoh_put_tcp",
                            "ring": ring.name, "n": 2 * n, "shape": data[0][0].shape}))
        try:
            _expect(conn, "ready", READY_TIMEOUT_S, child)
            _handshake(pub, acks)
            _stream(send, acks, data, n, window=1)
            elapsed = _stream(send, acks, data, n, window=WINDOW)
            record = _expect(conn, "report", ACK_TIMEOUT_S * 2, child)
        except _ReaderFailed:
            raise
        except Exception:
            # The reader ends this option with a report or an error once its own
            # timeout fires; consume it so the next option starts in step.
            if conn.poll(ACK_TIMEOUT_S * 2):
                conn.recv()
            raise
    finally:
        session.close()
    return {**record, "throughput_s": elapsed}


# ------------------------------------------------------------------ run and report
def _machine() -> dict:
    cpu = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            models = [ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")]
        cpu = models[0] if models else cpu
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "platform": platform.platform(),
            "python": platform.python_version(), "numpy": np.__version__,
            "zenoh": importlib.metadata.version("eclipse-zenoh")}


def _summarise(rec: dict, n: int, nbytes: int) -> dict:
    """Latency from the lockstep phase (the first n frames), throughput from the windowed one."""
    lat = np.asarray(rec["latency_ns"][:n], np.float64) / 1e3
    out = {"latency_p50_us": float(np.percentile(lat, 50)) if lat.size else float("nan"),
           "latency_p99_us": float(np.percentile(lat, 99)) if lat.size else float("nan"),
           "throughput_fps": n / rec["throughput_s"],
           "throughput_mbps": n * nbytes / rec["throughput_s"] / 1e6,
           "frames": rec["frames"], "missed": rec["missed"], "torn": rec["torn"],
           "bad_checksum": rec["bad"], "payload_in_shm": rec["in_shm"] / max(rec["frames"], 1)}
    if rec["commit_ns"]:
        out["commit_to_view_p50_us"] = float(np.percentile(rec["commit_ns"][:n], 50)) / 1e3
    return out


def run(n_frames: int = 300, width: int = 320, height: int = 240) -> dict:
    """Measure every option and the floor for (height, width, 3) uint8 frames.

    Returns {"machine", "frame", "n_frames", "floor", "options"}; an option
    that failed carries {"error": message} instead of figures.
    """
    ctx = mp.get_context("spawn")  # never fork: zenoh threads do not survive it
    zenoh_files = set(SHM_DIR.glob("*.zenoh"))
    conn, child_conn = ctx.Pipe()
    data = _make_frames(width, height)
    nbytes = data[0][0].nbytes
    child = ctx.Process(target=child_main, args=(child_conn,), daemon=True)
    child.start()  # before any zenoh session exists in this process
    options = {}
    try:
        floor = _floor(data[0], n_frames)
        with FrameRing.create(f"kerberos-bench-{os.getpid()}", width, height,
                              n_slots=N_SLOTS) as ring:
            for option in OPTIONS:
                try:
                    record = _run_option(option, conn, child, ring, data, n_frames)
                    options[option] = _summarise(record, n_frames, nbytes)
                except Exception as exc:  # one failed option must not hide the others
                    options[option] = {"error": f"{type(exc).__name__}: {exc}"}
        conn.send(("quit",))
        child.join(JOIN_TIMEOUT_S)
    finally:
        if child.is_alive():
            child.terminate()
            child.join(JOIN_TIMEOUT_S)
        # zenoh's shared memory (the zenoh_put and zenoh_shm options) leaves its segments in
        # /dev/shm after the sessions close (eclipse-zenoh 1.10): remove the ones this run made
        for path in set(SHM_DIR.glob("*.zenoh")) - zenoh_files:
            path.unlink(missing_ok=True)
    return {"machine": _machine(), "frame": {"width": width, "height": height, "channels": 3,
                                             "bytes": nbytes},
            "n_frames": n_frames, "floor": floor, "options": options}


def format_table(result: dict) -> str:
    """A plain-text table; every figure with its ratio to the floor (numpy copy)."""
    f, fl = result["frame"], result["floor"]
    lines = [f"frames {f['width']}x{f['height']}x{f['channels']} uint8 ({f['bytes']} B), "
             f"n={result['n_frames']}, {result['machine']['cpu']}, "
             f"{result['machine']['cores']} cores",
             f"{'option':<14}{'p50 us':>16}{'p99 us':>16}{'frames/s':>18}  notes",
             f"{'floor (copy)':<14}{fl['p50_us']:>9.1f} (x1.0){fl['p99_us']:>9.1f} (x1.0)"
             f"{fl['fps']:>11.0f} (x1.0)"]
    for name, o in result["options"].items():
        if "error" in o:
            lines.append(f"{name:<14}  failed: {o['error']}")
            continue
        p50, p99, fps = o["latency_p50_us"], o["latency_p99_us"], o["throughput_fps"]
        notes = f"shm payload {o['payload_in_shm']:.0%}" if name != "ring" else \
            f"commit->view p50 {o['commit_to_view_p50_us']:.1f} us"
        notes += f", missed {o['missed']}, torn {o['torn']}, bad {o['bad_checksum']}"
        lines.append(f"{name:<14}{p50:>9.1f} (x{p50 / fl['p50_us']:.1f})"
                     f"{p99:>9.1f} (x{p99 / fl['p99_us']:.1f})"
                     f"{fps:>11.0f} (x{fps / fl['fps']:.3f})  {notes}")
    return "\n".join(lines)


def main() -> None:
    for width, height in ((320, 240), (640, 480)):
        print(format_table(run(300, width, height)), end="\n\n")


if __name__ == "__main__":
    main()
