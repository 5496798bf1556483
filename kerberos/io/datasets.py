"""Reading and writing calibration data: image folders, label files, calibration files.

Everything here touches files; the arithmetic is in ``kerberos.world.vision``. A problem
the user can cause (a missing folder, an unreadable image, a malformed label or
calibration file) raises ``DataError`` with one line that names the file; the CLI prints
it and exits with code 2.

Formats
-------
- stereo pairs: ``leftNN.<ext>`` and ``rightNN.<ext>`` in one folder (any image extension);
- YOLO boxes: ``NAME.txt`` beside ``NAME.jpg``, one object a line ``class cx cy w h``,
  centre and size as fractions of the image width and height;
- rectangles: a JSON file ``{"IMAGE": [{"color": "orange", "box": [x0, y0, x1, y1]}, ...]}``,
  image paths relative to the JSON file, boxes in pixels (x1, y1 exclusive);
- masks: ``NAME.png`` in a mask folder labels ``NAME.<ext>`` of the image folder, each
  pixel a ``Color`` value (0 = unlabelled);
- stereo calibration: JSON (``StereoCalibration.to_dict``);
- colour table: ``.npz`` with ``lut`` (32768,) uint8 and ``method``;
- ball classifier: ``.npz`` of ``BallClassifier.to_arrays``.
"""

from __future__ import annotations

import json
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from kerberos.errors import UserError
from kerberos.world.field import Color
from kerberos.world.vision.calibration import StereoCalibration
from kerberos.world.vision.candidates import BallClassifier
from kerberos.world.vision.fisheye_calib import FisheyeCalibration
from kerberos.world.vision.colors import ColorTable

IMAGE_EXTENSIONS = (".jpg", ".jpeg", ".png", ".bmp")
_PAIR = re.compile(r"^(left|right)(\d+)$", re.IGNORECASE)


class DataError(UserError, ValueError):
    """A file or folder that cannot be used; the message names it."""


@dataclass(frozen=True, slots=True)
class LabelBox:
    """A labelled rectangle in pixels: ``label`` a YOLO class or a Color; x1, y1 exclusive."""

    label: int
    x0: float
    y0: float
    x1: float
    y1: float


@dataclass(frozen=True, slots=True)
class LabelledImage:
    path: Path
    boxes: tuple[LabelBox, ...]


def _folder(path: Path) -> Path:
    path = Path(path)
    if not path.is_dir():
        raise DataError(f"{path}: no such folder")
    return path


def read_image(path: Path, gray: bool = False) -> np.ndarray:
    """An image file as (H, W, 3) BGR uint8, or (H, W) uint8 with ``gray``."""
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE if gray else cv2.IMREAD_COLOR)
    if img is None:
        raise DataError(f"{path}: not a readable image")
    return img


def write_png(path: Path, img: np.ndarray) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), img):
        raise DataError(f"{path}: cannot write the PNG")


def stereo_pairs(folder: Path) -> tuple[list[tuple[str, Path, Path]], list[str]]:
    """(pairs (number, left, right) sorted by number, names of images without a partner)."""
    found: dict[str, dict[str, Path]] = {}
    for p in sorted(_folder(folder).iterdir()):
        m = _PAIR.match(p.stem)
        if m and p.suffix.lower() in IMAGE_EXTENSIONS:
            found.setdefault(m.group(2), {})[m.group(1).lower()] = p
    pairs = [(n, d["left"], d["right"]) for n, d in sorted(found.items(), key=lambda kv: int(kv[0]))
             if len(d) == 2]
    unpaired = sorted(p.name for d in found.values() if len(d) == 1 for p in d.values())
    return pairs, unpaired


def read_yolo(txt: Path, width_px: int, height_px: int) -> tuple[LabelBox, ...]:
    """YOLO boxes of one image in pixels."""
    boxes = []
    for n, line in enumerate(Path(txt).read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            c, cx, cy, w, h = line.split()
            c, cx, cy, w, h = int(c), float(cx) * width_px, float(cy) * height_px, float(w) * width_px, float(h) * height_px
        except ValueError:
            raise DataError(f"{txt}:{n}: expected 'class cx cy w h', got {line.strip()!r}") from None
        boxes.append(LabelBox(c, cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2))
    return tuple(boxes)


def yolo_images(folder: Path) -> list[Path]:
    """Images with a YOLO label file beside them, searched recursively, sorted by path."""
    return sorted(p for p in _folder(folder).rglob("*") if p.suffix.lower() in IMAGE_EXTENSIONS
                  and p.with_suffix(".txt").is_file())


def read_labelled(path: Path) -> tuple[np.ndarray, LabelledImage]:
    """One YOLO-labelled image: (BGR (H, W, 3), its boxes in pixels)."""
    img = read_image(path)
    h, w = img.shape[:2]
    return img, LabelledImage(Path(path), read_yolo(Path(path).with_suffix(".txt"), w, h))


def read_rectangles(json_path: Path) -> list[LabelledImage]:
    """Rectangles per image from a JSON file (see the module docstring); labels are Color values."""
    json_path = Path(json_path)
    try:
        data = json.loads(json_path.read_text())
    except (OSError, ValueError) as exc:
        raise DataError(f"{json_path}: {exc}") from None
    if not isinstance(data, dict):
        raise DataError(f"{json_path}: expected an object {{image: [boxes]}}")
    out = []
    for image, boxes in data.items():
        parsed = []
        for i, b in enumerate(boxes if isinstance(boxes, list) else [None]):
            try:
                color = Color[str(b["color"]).upper()]
                x0, y0, x1, y1 = (float(v) for v in b["box"])
            except (KeyError, TypeError, ValueError):
                raise DataError(f"{json_path}: {image} box {i}: expected "
                                f'{{"color": NAME, "box": [x0, y0, x1, y1]}}, got {b!r}') from None
            parsed.append(LabelBox(int(color), x0, y0, x1, y1))
        out.append(LabelledImage(json_path.parent / image, tuple(parsed)))
    return out


def mask_pairs(image_dir: Path, mask_dir: Path) -> list[tuple[Path, Path]]:
    """(image, mask) pairs: every ``NAME.png`` of ``mask_dir`` with an image ``NAME.*`` in ``image_dir``."""
    images = {p.stem: p for p in _folder(image_dir).iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS}
    out = []
    for m in sorted(_folder(mask_dir).glob("*.png")):
        if m.stem not in images:
            raise DataError(f"{m}: no image {m.stem}.* in {image_dir}")
        out.append((images[m.stem], m))
    return out


def save_stereo_calibration(path: Path, calibration: StereoCalibration, extra: dict | None = None) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({**calibration.to_dict(), **(extra or {})}, indent=1) + "\n")


def load_stereo_calibration(path: Path) -> StereoCalibration:
    path = Path(path)
    if not path.is_file():
        raise DataError(f"stereo calibration {path}: no such file")
    try:
        return StereoCalibration.from_dict(json.loads(path.read_text()))
    except (OSError, ValueError, TypeError) as exc:
        raise DataError(f"stereo calibration {path}: {exc}") from None


def save_fisheye_calibration(path: Path, calibration: FisheyeCalibration, extra: dict | None = None) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({**calibration.to_dict(), **(extra or {})}, indent=1) + "\n")


def calibration_source(path: Path) -> dict:
    """What a calibration file (JSON) says it was made from (``made_from``); {} if it says nothing.

    The ``--sim`` calibrations write ``{"sim": {"robot_seed": .., "tolerances": .., "seed": ..}}``:
    which simulated robot, in which hall. Error handling: a missing or unreadable file is a DataError.
    """
    path = Path(path)
    try:
        made = json.loads(path.read_text()).get("made_from", {})
    except (OSError, ValueError, AttributeError) as exc:
        raise DataError(f"calibration {path}: {getattr(exc, 'strerror', None) or exc}") from None
    return made if isinstance(made, dict) else {}


def load_fisheye_calibration(path: Path) -> FisheyeCalibration:
    path = Path(path)
    if not path.is_file():
        raise DataError(f"fisheye calibration {path}: no such file")
    try:
        return FisheyeCalibration.from_dict(json.loads(path.read_text()))
    except (OSError, ValueError, TypeError) as exc:
        raise DataError(f"fisheye calibration {path}: {exc}") from None


def _npz(path: Path, what: str) -> dict[str, np.ndarray]:
    if not Path(path).is_file():
        raise DataError(f"{what} {path}: no such file")
    try:
        f = np.load(Path(path), allow_pickle=False)
        if isinstance(f, np.lib.npyio.NpzFile):
            with f:
                return {k: f[k] for k in f.files}
    except zipfile.BadZipFile:
        raise DataError(f"{what} {path}: a damaged .npz archive") from None
    except ValueError as exc:
        # numpy takes a file that is neither .npy nor .npz for a pickle, which it refuses
        why = "not an .npz archive" if "pickle" in str(exc) else str(exc)
        raise DataError(f"{what} {path}: {why}") from None
    except OSError as exc:
        raise DataError(f"{what} {path}: {exc.strerror or exc}") from None
    raise DataError(f"{what} {path}: a single array (.npy), not an .npz archive")


def _save_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("wb") as f:  # a file object: np.savez would append .npz to another suffix
        np.savez_compressed(f, **arrays)


def save_color_table(path: Path, table: ColorTable, method: str) -> None:
    _save_npz(path, {"lut": table.lut, "method": np.array(method)})


def load_color_table(path: Path) -> ColorTable:
    data = _npz(path, "colour table")
    if "lut" not in data:
        raise DataError(f"colour table {path}: no 'lut' array (not a file of kerberos calibrate colors)")
    try:
        return ColorTable(data["lut"])
    except ValueError as exc:
        raise DataError(f"colour table {path}: {exc}") from None


def save_ball_classifier(path: Path, classifier: BallClassifier) -> None:
    _save_npz(path, classifier.to_arrays())


def load_ball_classifier(path: Path) -> BallClassifier:
    data = _npz(path, "ball classifier")
    try:
        return BallClassifier.from_arrays(data)
    except KeyError as exc:
        raise DataError(f"ball classifier {path}: no {exc} array (not a file of kerberos calibrate ball)") from None
    except (ValueError, IndexError) as exc:
        raise DataError(f"ball classifier {path}: {exc}") from None
