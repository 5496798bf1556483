"""Looking at processes and shared memory from a test, as a user would with ps and ls."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path


def children(pid: int) -> dict[str, int]:
    """The actor processes of a kerberos parent: {actor name: pid}."""
    out = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            argv = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if ppid == pid and b"actor" in argv and stat.rsplit(")", 1)[1].split()[0] != "Z":
            out[argv[argv.index(b"actor") + 1].decode()] = int(entry.name)
    return out


def shm_entries(robot: str) -> list[str]:
    """What a robot of that name has in /dev/shm (frame rings)."""
    return sorted(n for n in os.listdir("/dev/shm") if n.startswith(f"kerberos-{robot}-") or f".kerberos-{robot}-" in n)


def wait_exit(proc: subprocess.Popen, timeout_s: float) -> int | None:
    """The exit code within ``timeout_s``; None after killing a process that did not exit."""
    try:
        return proc.wait(timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return None
