"""A userspace fault proxy: a TCP and UDP relay that drops and delays, for where namespaces cannot be made.

The coach connects to the proxy; the proxy relays to the robot. UDP datagrams are dropped at
random (per direction) or all of them in a blackout. TCP cannot lose bytes in userspace (the
kernels on both ends would notice nothing), so a "lost" TCP segment is what a sender sees
of a loss: the stream stalls for a retransmission timeout (``RTO_S``, doubled on a second
loss in a row), holding everything behind it; a blackout holds the stream until it ends.
"""

from __future__ import annotations

import asyncio
import random
import threading

RTO_S = 0.2  # Linux's minimum retransmission timeout
READ = 65536
DIRECTIONS = ("to_robot", "to_coach")


class FaultProxy:
    def __init__(self, listen_port: int, target_port: int, host: str = "127.0.0.1", seed: int = 5) -> None:
        self.host, self.listen_port, self.target_port = host, listen_port, target_port
        self.loss = {d: 0.0 for d in DIRECTIONS}
        self.dark = threading.Event()  # set: blackout
        self.rng = random.Random(seed)
        self.dropped = {d: 0 for d in DIRECTIONS}
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, daemon=True, name="fault-proxy")
        self._ready = threading.Event()

    # --- control (from the test's thread) -----------------------------------------------

    def set_loss(self, percent: float, directions=DIRECTIONS) -> None:
        for d in directions:
            self.loss[d] = percent / 100.0

    def blackout(self) -> None:
        self.dark.set()

    def clear(self) -> None:
        self.dark.clear()
        self.set_loss(0)

    def __enter__(self) -> "FaultProxy":
        self._thread.start()
        asyncio.run_coroutine_threadsafe(self._start(), self._loop).result(10)
        return self

    def __exit__(self, *exc) -> None:
        asyncio.run_coroutine_threadsafe(self._stop(), self._loop).result(10)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(10)

    def _lost(self, direction: str) -> bool:
        lost = self.dark.is_set() or self.rng.random() < self.loss[direction]
        self.dropped[direction] += lost
        return lost

    # --- the relays (on the proxy's loop) ---------------------------------------------------

    async def _start(self) -> None:
        self._tcp = await asyncio.start_server(self._tcp_client, self.host, self.listen_port)
        self._udp, _ = await self._loop.create_datagram_endpoint(
            lambda: _UdpFront(self), local_addr=(self.host, self.listen_port))
        self._tasks: set[asyncio.Task] = set()

    async def _stop(self) -> None:
        self._tcp.close()
        self._udp.close()
        for t in list(self._tasks):
            t.cancel()

    async def _tcp_client(self, reader, writer) -> None:
        try:
            up_r, up_w = await asyncio.open_connection(self.host, self.target_port)
        except OSError:
            writer.close()
            return
        for src, dst, d in ((reader, up_w, "to_robot"), (up_r, writer, "to_coach")):
            t = asyncio.ensure_future(self._pump(src, dst, d))
            self._tasks.add(t)
            t.add_done_callback(self._tasks.discard)

    async def _pump(self, src, dst, direction: str) -> None:
        try:
            while data := await src.read(READ):
                rto = RTO_S
                while self._lost(direction):  # the segment is "retransmitted" after a timeout
                    await asyncio.sleep(rto if not self.dark.is_set() else 0.05)
                    rto = min(rto * 2, 3.0) if not self.dark.is_set() else RTO_S
                dst.write(data)
                await dst.drain()
        except (ConnectionError, OSError):
            pass
        finally:
            dst.close()


class _UdpFront(asyncio.DatagramProtocol):
    """Datagrams from coaches; one back-socket to the robot per coach address."""

    def __init__(self, proxy: FaultProxy) -> None:
        self.proxy = proxy
        self.backs: dict[tuple, asyncio.DatagramTransport] = {}

    def connection_made(self, transport) -> None:
        self.transport = transport

    def datagram_received(self, data: bytes, addr) -> None:
        if addr not in self.backs:
            self.backs[addr] = None
            asyncio.ensure_future(self._open_back(addr, data))
            return
        back = self.backs[addr]
        if back is None:
            return  # its socket to the robot is being made: as if lost
        if not self.proxy._lost("to_robot"):
            back.sendto(data)

    async def _open_back(self, addr, first: bytes) -> None:
        loop = asyncio.get_running_loop()
        back, _ = await loop.create_datagram_endpoint(lambda: _UdpBack(self, addr),
                                                      remote_addr=(self.proxy.host, self.proxy.target_port))
        self.backs[addr] = back
        if not self.proxy._lost("to_robot"):
            back.sendto(first)


class _UdpBack(asyncio.DatagramProtocol):
    def __init__(self, front: _UdpFront, addr) -> None:
        self.front, self.addr = front, addr

    def datagram_received(self, data: bytes, _addr) -> None:
        if not self.front.proxy._lost("to_coach"):
            self.front.transport.sendto(data, self.addr)
