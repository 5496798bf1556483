"""Credentials and local matches of one user on one machine.

A local match (``kerberos sim``) and a local coach (``kerberos coach``, ``kerberos watch``)
work together with no flags: both find, in the user's runtime directory (0700),

- ``local-users.txt``: the zenoh user dictionary of local matches (``robot:<password>``,
  ``coach:<password>``), made once with random passwords, readable by the user only;
- ``matches/<robot>.json``: one file per running local match: the endpoints a coach joins it
  on, and the simulator's pid (a file whose process is gone is stale and ignored).

The runtime directory is ``$KERBEROS_RUNTIME_DIR``, else ``$XDG_RUNTIME_DIR/kerberos``, else
``/run/user/<uid>/kerberos`` where that exists, else ``~/.local/state/kerberos``; never the
shared temp directory. A robot and a coach on different machines use files that the team
keeps outside the repository (deploy/users.txt.example shows the format).
"""

from __future__ import annotations

import json
import os
import secrets
from dataclasses import dataclass
from pathlib import Path

from kerberos.errors import UserError

USERS_FILE = "local-users.txt"
LOCAL_USERS = ("robot", "coach")


def runtime_dir() -> Path:
    """The user's runtime directory for Kerberos, created 0700."""
    explicit = os.environ.get("KERBEROS_RUNTIME_DIR")
    xdg = os.environ.get("XDG_RUNTIME_DIR")
    run_user = Path(f"/run/user/{os.getuid()}")
    if explicit:
        path = Path(explicit)
    elif xdg:
        path = Path(xdg) / "kerberos"
    elif run_user.is_dir():
        path = run_user / "kerberos"
    else:
        path = Path.home() / ".local" / "state" / "kerberos"
    path.mkdir(mode=0o700, parents=True, exist_ok=True)
    return path


@dataclass(frozen=True, slots=True)
class Users:
    """A zenoh user dictionary: the file and the passwords in it."""

    path: Path
    passwords: dict[str, str]

    def password(self, user: str) -> str:
        try:
            return self.passwords[user]
        except KeyError:
            raise UserError(f"{self.path}: no user {user!r}") from None


def read_users(path: Path) -> Users:
    """Parse ``user:password`` lines (``#`` comments); UserError naming the file when unusable."""
    try:
        lines = Path(path).expanduser().read_text().splitlines()
    except OSError as exc:
        raise UserError(f"users file {path}: {exc.strerror or exc}") from None
    passwords = {}
    for n, line in enumerate(lines, 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        user, sep, password = line.partition(":")
        if not sep or not user or not password:
            raise UserError(f"users file {path}, line {n}: expected user:password")
        passwords[user] = password
    return Users(Path(path), passwords)


def local_users() -> Users:
    """The local user's dictionary, made with fresh random passwords the first time."""
    path = runtime_dir() / USERS_FILE
    if not path.exists():
        text = "".join(f"{u}:{secrets.token_urlsafe(18)}\n" for u in LOCAL_USERS)
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w") as f:
            f.write(text)
    return read_users(path)


def _matches_dir() -> Path:
    d = runtime_dir() / "matches"
    d.mkdir(mode=0o700, exist_ok=True)
    return d


def advertise(robot: str, endpoints: list[str], pid: int | None = None) -> Path:
    """Tell local coaches where the match of ``robot`` is; ``withdraw`` removes it."""
    path = _matches_dir() / f"{robot}.json"
    path.write_text(json.dumps({"robot": robot, "endpoints": endpoints, "pid": pid or os.getpid()}))
    return path


def withdraw(robot: str) -> None:
    (_matches_dir() / f"{robot}.json").unlink(missing_ok=True)


def local_matches() -> list[dict]:
    """The running local matches ({robot, endpoints, pid}), stale files left out."""
    out = []
    for path in sorted(_matches_dir().glob("*.json")):
        try:
            doc = json.loads(path.read_text())
            os.kill(int(doc["pid"]), 0)
        except (OSError, ValueError, KeyError, ProcessLookupError):
            continue
        out.append(doc)
    return out
