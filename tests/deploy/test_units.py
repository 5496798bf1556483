"""deploy/: the systemd units as install.sh renders them, the udev rules, the robot config.

The units are checked with systemd's own tools (``systemd-analyze verify`` and ``security
--offline``), on files rendered by ``deploy/install.sh --units-only`` with the kerberos
executable this Python installed, so ExecStart= names a real program. These tests skip
only where systemd-analyze is not installed (``apt-get install systemd``; .ci/run does).
"""

import re
import shutil
import subprocess
import sysconfig
from pathlib import Path

import pytest

from kerberos import config as config_mod

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"
UNITS = sorted(p.name for p in DEPLOY.glob("*.service"))
ANALYZE = shutil.which("systemd-analyze")
needs_analyze = pytest.mark.skipif(ANALYZE is None, reason="systemd-analyze is not installed "
                                   "(apt-get install -y systemd): the units are not verified")
MAX_EXPOSURE = 5.0  # systemd-analyze security: below 5 is "OK"; the old unit was 9.6 UNSAFE
DEVICE_NAMES = {"camera_left", "camera_right", "camera_fisheye", "wheel", "pan", "kicker"}


def kerberos_executable() -> Path:
    """The ``kerberos`` console script of the installation running these tests."""
    for candidate in (Path(sysconfig.get_path("scripts")) / "kerberos", shutil.which("kerberos")):
        if candidate and Path(candidate).is_file():
            return Path(candidate).resolve()
    pytest.fail("no installed kerberos executable: pip install the package first")


@pytest.fixture(scope="module")
def rendered(tmp_path_factory) -> Path:
    dest = tmp_path_factory.mktemp("units")
    subprocess.run(["bash", str(DEPLOY / "install.sh"), "--units-only", str(dest),
                    "--kerberos", str(kerberos_executable())], check=True, capture_output=True, text=True)
    return dest


def directives(path: Path) -> dict[str, list[str]]:
    """``Key`` -> every value assigned to it, in order (section names ignored)."""
    out: dict[str, list[str]] = {}
    for line in path.read_text().splitlines():
        if line and not line.startswith(("#", ";", "[")):
            key, _, value = line.partition("=")
            out.setdefault(key.strip(), []).append(value.strip())
    return out


def test_every_unit_is_rendered_with_the_installed_kerberos(rendered):
    assert UNITS == ["kerberos-router.service", "kerberos.service"]
    assert sorted(p.name for p in rendered.iterdir()) == UNITS
    exe = kerberos_executable()
    for name in UNITS:
        text = (rendered / name).read_text()
        assert not re.search(r"@[A-Z_]+@", text), f"{name}: a placeholder left"
        (exec_start,) = directives(rendered / name)["ExecStart"]
        assert exec_start.split()[0] == str(exe)


@needs_analyze
@pytest.mark.parametrize("name", UNITS)
def test_systemd_verifies_the_unit(rendered, name):
    """Empty stderr: verify exits 0 even on an unknown key or a bad value, it only warns."""
    r = subprocess.run([ANALYZE, "verify", str(rendered / name)], capture_output=True, text=True)
    assert (r.returncode, r.stderr) == (0, ""), r.stderr


@needs_analyze
def test_verify_here_does_report_a_bad_unit(rendered, tmp_path):
    """The check above means something in this environment (no systemd as PID 1 needed)."""
    bad = tmp_path / "kerberos.service"
    bad.write_text((rendered / "kerberos.service").read_text().replace("KillMode=mixed", "KillMode=mixd"))
    r = subprocess.run([ANALYZE, "verify", str(bad)], capture_output=True, text=True)
    assert "kill mode" in r.stderr


@needs_analyze
@pytest.mark.parametrize("name", UNITS)
def test_security_exposure_is_low(rendered, name, record_property):
    r = subprocess.run([ANALYZE, "security", "--offline=true", "--no-pager", str(rendered / name)],
                       capture_output=True, text=True)
    m = re.search(rf"Overall exposure level for {re.escape(name)}: (\d+\.\d+)", r.stdout)
    assert m, r.stdout[-2000:] + r.stderr
    exposure = float(m.group(1))
    record_property("exposure", exposure)
    print(f"systemd-analyze security {name}: {exposure}")
    assert exposure < MAX_EXPOSURE, r.stdout


def test_the_daemon_contract_with_systemd(rendered):
    """What the daemon relies on: it notifies (main process only), is watched, stops its children."""
    d = directives(rendered / "kerberos.service")
    assert d["Type"] == ["notify"] and d["NotifyAccess"] == ["main"]
    assert d["WatchdogSec"] == ["3s"]
    assert d["KillMode"] == ["mixed"]
    assert d["ExecStart"][0].split()[1:] == ["run", "--config", "/etc/kerberos/robot.toml"]
    assert d["User"] == ["kerberos"] and d["SupplementaryGroups"] == ["video dialout"]
    assert d["DevicePolicy"] == ["closed"]
    assert d["DeviceAllow"] == ["char-video4linux rw", "char-ttyUSB rw", "char-ttyACM rw"]
    router = directives(rendered / "kerberos-router.service")
    assert router["PrivateDevices"] == ["yes"]
    assert router["ExecStart"][0].split()[1:3] == ["router", "--config"]


def test_install_refuses_a_missing_executable(tmp_path):
    r = subprocess.run(["bash", str(DEPLOY / "install.sh"), "--units-only", str(tmp_path / "u"),
                        "--kerberos", str(tmp_path / "nowhere" / "kerberos")], capture_output=True, text=True)
    assert r.returncode != 0 and "not an executable" in r.stderr
    assert not (tmp_path / "u").exists()


def test_install_dry_run_changes_nothing(tmp_path):
    r = subprocess.run(["bash", str(DEPLOY / "install.sh"), "--dry-run", "--prefix", "/opt/kerberos-dry",
                        "--unitdir", str(tmp_path / "units"), "--rulesdir", str(tmp_path / "rules")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    for step in ("--groups video,dialout", "-m venv /opt/kerberos-dry", "pip install",
                 "kerberos.service", "99-kerberos.rules", "dry run: nothing was changed"):
        assert step in r.stdout.replace("\\,", ","), step
    assert not any(tmp_path.iterdir())


# udev rules --------------------------------------------------------------------------

RULES = DEPLOY / "99-kerberos.rules"
MATCH_KEYS = {"ACTION", "DEVPATH", "KERNEL", "KERNELS", "NAME", "SYMLINK", "SUBSYSTEM", "SUBSYSTEMS",
              "DRIVER", "DRIVERS", "ATTR", "ATTRS", "ENV", "TAG", "TAGS", "TEST", "PROGRAM", "RESULT"}
ASSIGN_KEYS = {"NAME", "SYMLINK", "OWNER", "GROUP", "MODE", "ATTR", "ENV", "TAG", "RUN", "LABEL", "GOTO",
               "IMPORT", "OPTIONS", "SECLABEL", "SYSCTL"}
TOKEN = re.compile(r'\s*([A-Z_]+)(?:\{([^}]+)\})?\s*(==|!=|\+=|-=|:=|=)\s*"([^"]*)"\s*(?:,|$)')


def rules() -> list[dict[str, list[tuple[str, str | None, str]]]]:
    """Each rule line as key -> [(op, attribute, value)]; a token that does not parse fails."""
    parsed = []
    for n, line in enumerate(RULES.read_text().splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        rule: dict[str, list] = {}
        pos = 0
        while pos < len(line):
            m = TOKEN.match(line, pos)
            assert m, f"99-kerberos.rules:{n}: cannot parse {line[pos:]!r}"
            key, attr, op, value = m.groups()
            known = MATCH_KEYS if op in ("==", "!=") else ASSIGN_KEYS
            assert key in known, f"99-kerberos.rules:{n}: {key}{op} is not a udev key"
            rule.setdefault(key, []).append((op, attr, value))
            pos = m.end()
        parsed.append(rule)
    return parsed


def test_udev_rules_parse_and_name_each_device_once():
    names = []
    for rule in rules():
        (subsystem,) = [v for op, _, v in rule["SUBSYSTEM"] if op == "=="]
        (symlink,) = [v for op, _, v in rule["SYMLINK"] if op == "+="]
        group = {"video4linux": "video", "tty": "dialout"}[subsystem]
        assert rule["GROUP"] == [("=", None, group)] and rule["MODE"] == [("=", None, "0660")]
        assert {a for _, a, _ in rule["ATTRS"]} == {"idVendor", "idProduct", "serial"}
        assert symlink.startswith("kerberos/")
        names.append(symlink.removeprefix("kerberos/"))
    assert sorted(names) == sorted(DEVICE_NAMES)


def udevadm_verify_exists() -> bool:
    udevadm = shutil.which("udevadm")
    return bool(udevadm) and subprocess.run([udevadm, "verify", "--help"], capture_output=True).returncode == 0


@pytest.mark.skipif(not udevadm_verify_exists(),
                    reason="udevadm verify needs systemd 253 or newer (the parse test above still runs)")
def test_udevadm_verifies_the_rules():
    r = subprocess.run(["udevadm", "verify", "--no-style", str(RULES)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_robot_config_uses_the_udev_names():
    cfg = config_mod.load((DEPLOY / "robot.toml").read_text())
    d = cfg.devices
    paths = {d.camera_left, d.camera_right, d.camera_fisheye, d.wheel_port, d.pan_port, d.kicker_port}
    assert {p.removeprefix("v4l2:").removeprefix("/dev/kerberos/") for p in paths} == DEVICE_NAMES
    assert all(p.removeprefix("v4l2:").startswith("/dev/kerberos/") for p in paths)
