"""What the team knows of the hall's robot and its light when a match starts (``sim.calibration``).

A team calibrates its robot once and keeps the files; it calibrates its colours on arrival at a
venue. ``for_match`` gives the user's config the vision files such a team would have, made by the
project's own calibration commands from the hall's rendered images, never from the true robot's
numbers (``Hall.stack_config`` then copies nothing of the hall into the stack's config):

- a robot built exactly to its drawing (``sim.tolerances = false``): nothing to calibrate;
- the default build (``sim.robot_seed`` = 2001): the files shipped in ``kerberos/defaults/``, made in
  a workshop hall (``sim.seed`` 2001) by ``tools/calibrate-default-build.sh``; a test holds them to
  what the commands give today;
- another build: calibrated at the start, in this hall, as ``kerberos calibrate stereo --sim`` and
  ``kerberos calibrate fisheye --sim`` do (~20 s, announced by a line); the files live in the
  command's working folder (``kerberos calibrate ... --sim --out FILE`` keeps them);
- colours: under the hall's seeded light (``sim.light``) a table calibrated at the start from the
  hall's own frames (``kerberos calibrate colors --sim``, ~3 s): the default HSV table takes up to 13 %
  of a warm hall's background for the ball (docs/vision.md); under the reference light the default.

A file the user names in ``vision.*`` is used as it is, but a ``--sim`` calibration made for another
robot than the hall's is refused with a one-line error (its ``made_from``). ``sim.calibration =
"none"`` hands the stack the user's ``vision.*`` as they are: empty, the drawing and the default HSV
table, the robot uncalibrated (to measure what calibration is worth).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

from kerberos.config import SimConfig
from kerberos.errors import UserError
from kerberos.io import datasets as ds

DEFAULT_BUILD = SimConfig().robot_seed
WORKSHOP_SEED = 2001  # the hall the shipped files were made in (sim.seed): not the default match's
DEFAULTS_DIR = Path(__file__).resolve().parents[1] / "defaults"
SHIPPED = {"stereo_calibration": DEFAULTS_DIR / f"build{DEFAULT_BUILD}-stereo.json",
           "fisheye_calibration": DEFAULTS_DIR / f"build{DEFAULT_BUILD}-fisheye.json"}
STEREO_PAIRS = 24  # the commands' defaults: what a team takes
FISHEYE_VIEWS = 160
COLOR_FRAMES = 24
_COMMAND = {"stereo_calibration": "stereo", "fisheye_calibration": "fisheye"}


def for_match(cfg, workdir: Path, say: Callable[[str], None] = lambda text: None):
    """``cfg`` with the vision files of a team that calibrated this hall's robot and light.

    ``workdir``: where calibrations made at the start are written (it must outlive the match).
    ``say``: one line per step that takes time. Error handling: a named calibration file made
    for another robot, or one that cannot be read, raises UserError naming it.
    """
    check_files(cfg)
    if cfg.sim.calibration == "none":
        return cfg
    v, new = cfg.vision, {}
    if cfg.sim.light and not v.color_table:
        say(f"calibrating the colours for this hall's light from {COLOR_FRAMES} of its frames "
            "(kerberos calibrate colors --sim)")
        new["color_table"] = str(_colors(cfg, Path(workdir)))
    missing = [k for k in SHIPPED if not getattr(v, k)] if cfg.sim.tolerances else []
    if missing and cfg.sim.robot_seed == DEFAULT_BUILD:
        new.update({k: str(SHIPPED[k]) for k in missing})
    elif missing:
        say(f"robot build {cfg.sim.robot_seed} (sim.robot_seed) has no calibration files: calibrating it from the "
            f"hall's images ({STEREO_PAIRS} chessboard pairs, {FISHEYE_VIEWS} balls; kerberos calibrate stereo/fisheye "
            "--sim --out FILE keeps them)")
        table = new.get("color_table") or v.color_table
        new.update(_geometry(cfg, Path(workdir), missing, ds.load_color_table(table) if table else None))
    return dataclasses.replace(cfg, vision=dataclasses.replace(v, **new))


def check_files(cfg) -> None:
    """Refuse a named ``--sim`` calibration made for another robot than this hall's (one line)."""
    hall = _robot(cfg.sim.robot_seed, cfg.sim.tolerances)
    for key, command in _COMMAND.items():
        path = getattr(cfg.vision, key)
        made = ds.calibration_source(path).get("sim") if path else None
        if not made:
            continue
        built = _robot(made.get("robot_seed"), made.get("tolerances", True))
        if built != hall:
            raise UserError(f"vision.{key} = {path} was made for {built}, but this hall's robot is {hall}: leave "
                            f"vision.{key} empty to have it calibrated, or make one with kerberos calibrate {command} "
                            "--sim --config FILE --out FILE")


def _robot(seed, tolerances: bool) -> str:
    return f"build {seed} (sim.robot_seed)" if tolerances else "the drawing (sim.tolerances = false)"


def _colors(cfg, workdir: Path) -> Path:
    from kerberos.calib.colors import sim_tables

    _, tables = sim_tables(cfg, COLOR_FRAMES)
    path = workdir / "color_table.npz"
    ds.save_color_table(path, tables["rgb-set"], "rgb-set")  # the command's default table
    return path


def _geometry(cfg, workdir: Path, missing: list[str], table) -> dict[str, str]:
    from kerberos.calib import fisheye, stereo

    out = {}
    if "stereo_calibration" in missing:
        out["stereo_calibration"] = str(workdir / "stereo.json")
        stereo.calibrate_sim(cfg, workdir / "pairs", Path(out["stereo_calibration"]), STEREO_PAIRS)
    if "fisheye_calibration" in missing:
        out["fisheye_calibration"] = str(workdir / "fisheye.json")
        fisheye.calibrate_sim(cfg, workdir / "balls", Path(out["fisheye_calibration"]), FISHEYE_VIEWS, table=table)
    return out
