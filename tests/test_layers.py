"""The layers hold: kerberos.world is pure (no event loop, bus, serial, io), actors use no zenoh."""

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1] / "kerberos"
FORBIDDEN_IN_WORLD = ("asyncio", "zenoh", "serial", "serial_asyncio", "socket", "subprocess", "kerberos.io",
                      "kerberos.actors", "kerberos.sim", "time", "threading")


def imports(path: pathlib.Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


@pytest.mark.parametrize("path", sorted((ROOT / "world").rglob("*.py")), ids=lambda p: p.name)
def test_world_is_pure(path):
    bad = [n for n in imports(path) if any(n == f or n.startswith(f + ".") for f in FORBIDDEN_IN_WORLD)]
    assert not bad, f"{path.relative_to(ROOT)} imports {bad}"


@pytest.mark.parametrize("path", sorted((ROOT / "actors").rglob("*.py")), ids=lambda p: p.name)
def test_actors_do_not_touch_zenoh_or_serial_directly(path):
    bad = [n for n in imports(path) if n.split(".")[0] in ("zenoh", "serial", "serial_asyncio")]
    assert not bad, f"{path.relative_to(ROOT)} imports {bad}"
