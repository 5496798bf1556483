"""The reader side of the frames benchmark, run in a spawned child process.

Kept apart from :mod:`kerberos.bench.frames` (the writer and the report) so
that each file reads on its own; the two talk over a multiprocessing pipe for
control and over zenoh for frames and acknowledgements.
"""

from __future__ import annotations

import queue
import time

import msgpack
import numpy as np
import zenoh

from kerberos.io.frames import FrameRing

KEY_DATA = "kerberos/bench/camera/frame"
KEY_ACK = "kerberos/bench/camera/ack"
ACK_TIMEOUT_S = 5.0  # a frame or an ack later than this means a lost message: give up


class BenchError(RuntimeError):
    """The benchmark could not complete an option (timeout, lost frame, child error)."""


def zenoh_config(role: str, port: int, shm: bool) -> zenoh.Config:
    """Peer on loopback, no multicast scouting; role 'listen' or 'connect'."""
    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5(f"{role}/endpoints", f'["tcp/127.0.0.1:{port}"]')
    c.insert_json5("transport/shared_memory/enabled", "true" if shm else "false")
    return c


def child_main(conn) -> None:
    """Spawned reader: serves one option per 'open' command until 'quit'."""
    ring = None
    try:
        while (msg := conn.recv())[0] != "quit":
            cmd = msg[1]
            try:
                if cmd["option"] == "ring" and ring is None:
                    ring = FrameRing.attach(cmd["ring"])
                conn.send(("report", _serve(conn, cmd, ring)))
            except Exception as exc:  # reported to the parent, which records it per option
                conn.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        if ring is not None:
            ring.close()


def _serve(conn, cmd: dict, ring: FrameRing | None) -> dict:
    inbox = queue.SimpleQueue()  # zenoh thread -> this thread
    rec = {"frames": 0, "missed": 0, "torn": 0, "bad": 0, "in_shm": 0,
           "latency_ns": [], "commit_ns": []}
    ack_kw = {"congestion_control": zenoh.CongestionControl.BLOCK, "express": True}
    session = zenoh.open(zenoh_config("connect", cmd["port"], cmd["shm"]))
    try:
        session.declare_subscriber(KEY_DATA, lambda s: inbox.put((s.payload, s.attachment)))
        ack = session.declare_publisher(KEY_ACK, **ack_kw)
        conn.send(("ready",))
        while rec["frames"] < cmd["n"]:
            try:
                payload, att = inbox.get(timeout=ACK_TIMEOUT_S)
            except queue.Empty:
                raise BenchError(f"no frame within {ACK_TIMEOUT_S} s") from None
            meta = msgpack.unpackb((att if att is not None else payload).to_bytes())
            if "ping" in meta:
                ack.put(msgpack.packb({"ping": meta["ping"]}))
                continue
            _receive(cmd, payload, meta, ring, rec)
            ack.put(msgpack.packb({"seq": meta["seq"]}))
    finally:
        session.close()
    return rec


def _receive(cmd: dict, payload, meta: dict, ring: FrameRing | None, rec: dict) -> None:
    """Get a readable (h, w, 3) array, touch it (one row sum), check it, record latency."""
    rec["frames"] += 1
    view = None
    if cmd["option"] == "ring":
        view = ring.read(meta["seq"], meta["slot"])
        t_have = time.monotonic_ns()
        if view is None:
            rec["missed"] += 1
            return
        pixels = view.pixels
        rec["commit_ns"].append(t_have - meta["t_ns"])
    else:
        rec["in_shm"] += payload.as_shm() is not None
        pixels = np.frombuffer(payload.to_bytes(), np.uint8).reshape(cmd["shape"])
        t_have = time.monotonic_ns()
    rec["latency_ns"].append(t_have - meta["t_ready"])
    if int(pixels[meta["row"]].sum(dtype=np.int64)) != meta["check"]:
        rec["bad"] += 1
    if view is not None and not view.valid():
        rec["torn"] += 1
