"""Two hosts on one machine, for fault injection: network namespaces joined by a veth pair.

The robot lives in one namespace, the coach in the other; nftables in each drops packets in
its input hook (``numgen random mod 100 < N drop``): random loss, a blackout, one direction.
Everything is created here and removed again; addresses are inside the namespaces only.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import uuid

SUBNET = "10.77.{n}.{host}"


def _run(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(argv, capture_output=True, text=True, check=True)


def unavailable() -> str | None:
    """Why namespaces cannot be made here (None: they can)."""
    if os.geteuid() != 0:
        return "not root: network namespaces need CAP_SYS_ADMIN"
    for tool in ("ip", "nft"):
        if shutil.which(tool) is None:
            return f"{tool} is not installed (apt-get install iproute2 nftables)"
    probe = f"kprobe{uuid.uuid4().hex[:6]}"
    try:
        _run("ip", "netns", "add", probe)
        _run("ip", "netns", "exec", probe, "nft", "add", "table", "inet", "probe")
    except (subprocess.CalledProcessError, OSError) as exc:
        return f"cannot make a namespace with nftables: {getattr(exc, 'stderr', '') or exc}".strip()
    finally:
        subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    return None


class TwoHosts:
    """``robot`` and ``coach`` namespaces; ``robot_ip``/``coach_ip`` on the link between them."""

    def __init__(self) -> None:
        tag = uuid.uuid4().hex[:6]
        n = int(tag[:2], 16) % 200 + 20
        self.robot, self.coach = f"kr{tag}", f"kc{tag}"
        self.robot_ip, self.coach_ip = SUBNET.format(n=n, host=1), SUBNET.format(n=n, host=2)
        self._veth = (f"vr{tag}", f"vc{tag}")

    def __enter__(self) -> "TwoHosts":
        vr, vc = self._veth
        _run("ip", "netns", "add", self.robot)
        _run("ip", "netns", "add", self.coach)
        _run("ip", "link", "add", vr, "type", "veth", "peer", "name", vc)
        for ns, dev, ip in ((self.robot, vr, self.robot_ip), (self.coach, vc, self.coach_ip)):
            _run("ip", "link", "set", dev, "netns", ns)
            _run("ip", "-n", ns, "addr", "add", f"{ip}/24", "dev", dev)
            _run("ip", "-n", ns, "link", "set", dev, "up")
            _run("ip", "-n", ns, "link", "set", "lo", "up")
            _run("ip", "netns", "exec", ns, "nft", "add", "table", "inet", "faults")
            _run("ip", "netns", "exec", ns, "nft", "add", "chain", "inet", "faults", "input",
                 "{ type filter hook input priority 0; }")
        return self

    def __exit__(self, *exc) -> None:
        for ns in (self.robot, self.coach):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)

    def argv(self, ns: str, argv: list[str]) -> list[str]:
        return ["ip", "netns", "exec", ns, *argv]

    def loss(self, percent: int, into: tuple[str, ...] | None = None) -> None:
        """Drop ``percent`` % of the packets arriving in each namespace of ``into`` (default both)."""
        for ns in into or (self.robot, self.coach):
            self._flush(ns)
            rule = ["drop"] if percent >= 100 else ["numgen", "random", "mod", "100", "<", str(percent), "drop"]
            dev = self._veth[0] if ns == self.robot else self._veth[1]
            _run("ip", "netns", "exec", ns, "nft", "add", "rule", "inet", "faults", "input", "iifname", dev, *rule)

    def blackout(self) -> None:
        self.loss(100)

    def clear(self) -> None:
        for ns in (self.robot, self.coach):
            self._flush(ns)

    def _flush(self, ns: str) -> None:
        _run("ip", "netns", "exec", ns, "nft", "flush", "chain", "inet", "faults", "input")
