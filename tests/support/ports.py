"""Loopback ports for tests."""

from __future__ import annotations

import random
import socket

# below the kernel's ephemeral range (Linux: 32768-60999 by default), so that no outgoing
# connection of a concurrent test (zenoh clients connect all the time) is given the port
# between our picking it and the command listening on it (seen once in CI: "address already in use")
_LOW, _HIGH = 20000, 32767


def _ephemeral_low() -> int:
    try:
        with open("/proc/sys/net/ipv4/ip_local_port_range") as f:
            return int(f.read().split()[0])
    except (OSError, ValueError, IndexError):
        return 32768


def free_port() -> int:
    """A loopback port free now for both TCP and UDP (a zenoh endpoint may get a UDP side on it),
    outside the range the kernel hands out to outgoing connections."""
    high = min(_HIGH, _ephemeral_low() - 1)
    if high <= _LOW:  # an ephemeral range starting this low: no room below it, take ours as it is
        high = _HIGH
    while True:
        port = random.randint(_LOW, high)
        with socket.socket() as t, socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as u:
            try:
                t.bind(("127.0.0.1", port))
                u.bind(("127.0.0.1", port))
            except OSError:
                continue
            return port
