"""The layers hold, every arrow in kerberos/ pointing one way.

world (pure) <- io (every edge) <- actors (thin shells) <- stack (the composition root)
<- sim (the simulated hall, above the stack it plays against) <- cli. io imports neither
actors, stack, config nor sim; actors import neither stack nor sim; nothing below stack
imports it.
"""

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


def _under(names: set[str], packages: tuple[str, ...]) -> list[str]:
    return sorted(n for n in names if any(n == p or n.startswith(p + ".") for p in packages))


@pytest.mark.parametrize("path", sorted((ROOT / "io").rglob("*.py")), ids=lambda p: p.name)
def test_io_imports_neither_actors_stack_config_nor_sim(path):
    bad = _under(imports(path), ("kerberos.actors", "kerberos.stack", "kerberos.config", "kerberos.sim",
                                 "kerberos.cli", "kerberos.bench"))
    assert not bad, f"{path.relative_to(ROOT)} imports {bad}"


@pytest.mark.parametrize("path", sorted((ROOT / "actors").rglob("*.py")), ids=lambda p: p.name)
def test_actors_import_neither_stack_nor_sim(path):
    bad = _under(imports(path), ("kerberos.stack", "kerberos.sim", "kerberos.cli", "kerberos.bench"))
    assert not bad, f"{path.relative_to(ROOT)} imports {bad}"


@pytest.mark.parametrize("path", sorted((ROOT / "stack").rglob("*.py")), ids=lambda p: p.name)
def test_the_composition_root_does_not_import_the_simulator(path):
    bad = _under(imports(path), ("kerberos.sim", "kerberos.cli", "kerberos.bench"))
    assert not bad, f"{path.relative_to(ROOT)} imports {bad}"


def test_config_sits_below_the_composition_root():
    bad = _under(imports(ROOT / "config.py"), ("kerberos.actors", "kerberos.stack", "kerberos.sim", "kerberos.cli"))
    assert not bad, f"config.py imports {bad}"


@pytest.mark.parametrize("path", sorted(p for d in ("world", "io", "actors", "stack") for p in (ROOT / d).rglob("*.py")),
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_the_stack_reads_nothing_of_the_simulators_config(path):
    """``cfg.sim`` is the hall's (its seeds, its latency, the true robot's build): no stack code reads it."""
    reads = [node.lineno for node in ast.walk(ast.parse(path.read_text()))
             if isinstance(node, ast.Attribute) and node.attr == "sim"]
    assert not reads, f"{path.relative_to(ROOT)} reads .sim on lines {reads}"


@pytest.mark.parametrize("path", sorted(ROOT.rglob("*.py")), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_bounded_wait_can_swallow_a_stop(path):
    # on Python 3.11 asyncio.wait_for drops a cancel that meets the awaited result in one loop
    # iteration (a Ctrl-C unheard); asyncio.timeout passes it on
    calls = [n.lineno for n in ast.walk(ast.parse(path.read_text()))
             if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute) and n.func.attr == "wait_for"
             and isinstance(n.func.value, ast.Name) and n.func.value.id == "asyncio"]
    assert not calls, f"{path.relative_to(ROOT)}: asyncio.wait_for at lines {calls}"


_REPO = ROOT.parent


@pytest.mark.parametrize("path", sorted(p for d in ("kerberos", "tests", "tools") for p in (_REPO / d).rglob("*.py")
                                        if "zenoh.Config()" in p.read_text() and p.name != "test_layers.py"),
                         ids=lambda p: str(p.relative_to(_REPO)))
def test_every_zenoh_session_says_whether_it_uses_zenoh_shared_memory(path):
    """zenoh's shared memory (on by default in eclipse-zenoh 1.x) leaves a segment in /dev/shm
    after the process ends: a session made anywhere here sets it (off, or on and cleaned up)."""
    says = "transport/shared_memory/enabled" in path.read_text()
    assert says, f"{path.relative_to(_REPO)} opens a zenoh session without setting transport/shared_memory/enabled"
