"""``kerberos calibrate colors``: colour tables from labelled images, and the seed's light test.

Two tables are built from the same calibration pixels (``samples.py`` says which):

- RGB-set (seed 4.2.1, the keeper's filter): ``ColorTable.from_samples``; with YOLO boxes the
  background outside the boxes votes against the ball, weighted by ``--background-weight``;
- HSV thresholds (the seed's other method): ``fit_hsv`` on the same samples.

Both are scored on the held-back images: per class, the share of its labelled pixels the
table gives that class (for the background: the share it gives no labelled class of the
calibration, i.e. not the ball). The held-back pixels are then scaled by 0.7 and 1.3 (a 30 %
light change, clipped at 255) and scored again, which shows the seed's finding in numbers.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from kerberos.calib import samples as sm
from kerberos.calib.plots import bar_chart
from kerberos.io import datasets as ds
from kerberos.world.field import Color
from kerberos.world.vision.colors import ColorTable, fit_hsv

LIGHT_SCALES = (0.7, 1.0, 1.3)
BACKGROUND = "background"


def _loaders(args, test: bool) -> list[tuple[str, sm.Loader]]:
    """Per-image sample loaders of the calibration (``test=False``) or held-back images."""
    def yolo(path, into, rng):
        img, li = ds.read_labelled(path)
        sm.yolo_samples(img, li.boxes, rng, into)

    def boxes(li, into, rng):
        sm.box_samples(ds.read_image(li.path), li.boxes, into)

    def masks(pair, into, rng):
        sm.mask_samples(ds.read_image(pair[0]), ds.read_image(pair[1], gray=True), into)

    if args.yolo:
        items = [(str(p), partial(yolo, p)) for p in ds.yolo_images(args.yolo)]
    elif args.boxes:
        items = [(str(li.path), partial(boxes, li)) for li in ds.read_rectangles(args.boxes)]
    else:
        items = [(str(p[0]), partial(masks, p)) for p in ds.mask_pairs(*args.masks)]
    if not items:
        raise ds.DataError(f"{args.yolo or args.boxes or args.masks[1]}: no labelled images")
    if args.test:
        if not test:
            return items
        held = [(str(p), partial(yolo, p)) for p in ds.yolo_images(args.test)]
        if not held:
            raise ds.DataError(f"{args.test}: no images with YOLO labels")
        return held
    train, held = sm.split(items)
    if not held:
        raise ds.DataError(f"{len(items)} labelled image(s): need at least {sm.HOLD_BACK_EVERY} to hold one back")
    return held if test else train


def class_name(c: Color) -> str:
    """The ball colour is called the ball (the real ball may be yellow); others by colour."""
    return "ball" if c == sm.BALL_COLOR else c.name.lower()


def build_tables(train: sm.Samples, background_weight: float) -> dict[str, ColorTable]:
    px, bg = train.pixels(), train.background_pixels()
    if not px:
        raise ds.DataError("the labels give no coloured pixels to calibrate from")
    return {"rgb-set": ColorTable.from_samples(px, radius=1, background=bg if len(bg) else None,
                                               background_weight=background_weight),
            "hsv": ColorTable.from_hsv(fit_hsv(px))}


def accuracy(table: ColorTable, test: sm.Samples, classes: list[Color], scale: float = 1.0) -> dict[str, float]:
    """Per class share of held-back pixels classified right, under a light scale."""
    def lit(px):
        return np.clip(px.astype(np.float32) * scale, 0, 255).astype(np.uint8)[None]

    out = {}
    for c, px in test.pixels().items():
        out[class_name(c)] = float(np.mean(table.classify(lit(px)) == c))
    bg = test.background_pixels()
    if len(bg):
        out[BACKGROUND] = float(np.mean(~np.isin(table.classify(lit(bg)), classes)))
    return out


def evaluate(tables: dict[str, ColorTable], train: sm.Samples, test: sm.Samples) -> dict:
    classes = list(train.pixels())
    return {name: {f"x{s:g}": accuracy(t, test, classes, s) for s in LIGHT_SCALES} for name, t in tables.items()}


def format_table(result: dict) -> str:
    acc = result["accuracy"]
    classes = list(next(iter(acc.values()))["x1"])
    lines = [f"per-class accuracy on {result['held_back_images']} held-back images "
             f"({result['calibration_images']} calibrate); light scaled x0.7 / x1 / x1.3",
             f"{'table':<10}{'class':<12}" + "".join(f"{'x' + format(s, 'g'):>9}" for s in LIGHT_SCALES)]
    for name, by_light in acc.items():
        for c in classes:
            lines.append(f"{name:<10}{c:<12}" + "".join(f"{by_light[f'x{s:g}'][c]:>9.3f}" for s in LIGHT_SCALES))
    return "\n".join(lines)


def run_colors(args, progress, write_json) -> int:
    if not args.background_weight > 0:
        raise ds.DataError(f"--background-weight {args.background_weight}: must be positive")
    train_images, test_images = _loaders(args, test=False), _loaders(args, test=True)
    train = sm.collect(train_images, 0, progress)
    test = sm.collect(test_images, 1, progress)
    tables = build_tables(train, args.background_weight)
    result = {"method_written": args.method, "background_weight": args.background_weight,
              "calibration_images": len(train_images), "held_back_images": len(test_images),
              "calibration_pixels": {class_name(c): len(p) for c, p in train.pixels().items()},
              "accuracy": evaluate(tables, train, test)}
    ds.save_color_table(args.out, tables[args.method], args.method)
    print(format_table(result))
    write_json(args.json, result)
    if args.png:
        ds.write_png(args.png, chart(result))
    return 0


def chart(result: dict) -> np.ndarray:
    """Accuracy per table and class against the light scale, as a BGR bar chart."""
    acc = result["accuracy"]
    classes = list(next(iter(acc.values()))["x1"])
    groups = [f"x{s:g}" for s in LIGHT_SCALES]
    series = {f"{name} {c}": [acc[name][g][c] for g in groups] for name in acc for c in classes}
    return bar_chart("colour tables under a 30% light change (held-back pixels right)", groups, series)


def _sim_samples(frames, rng: np.random.Generator) -> sm.Samples:
    """Ball pixels (the mask shrunk by a pixel: no mixed edge) and background pixels (outside it, grown)."""
    import cv2

    s = sm.Samples()
    for img, mask in frames:
        m = mask.astype(np.uint8)
        ball = cv2.erode(m, np.ones((3, 3), np.uint8)) > 0
        s.add(sm.BALL_COLOR, img[ball if ball.any() else mask])
        outside = np.flatnonzero(cv2.dilate(m, np.ones((5, 5), np.uint8)).ravel() == 0)
        pick = rng.choice(outside, min(len(outside), sm.BACKGROUND_PER_IMAGE), replace=False)
        s.background.append(img.reshape(-1, 3)[pick])
    return s


def sim_tables(cfg, frames: int, background_weight: float = 30.0, progress=None,
               rng: np.random.Generator | None = None) -> tuple[sm.Samples, dict[str, ColorTable]]:
    """The labelled pixels of ``frames`` frames of the hall under its light, and both tables built from them."""
    from kerberos.sim.calib_views import labelled_frames

    rng = np.random.default_rng(cfg.sim.seed) if rng is None else rng
    train = _sim_samples(labelled_frames(cfg, frames, 1.0, 0, progress), rng)
    return train, build_tables(train, background_weight)


def run_colors_sim(args, cfg, progress, write_json) -> int:
    """``calibrate colors --sim``: calibrate on the hall's own frames under its light; score the tables on
    other frames under that light and under the hall's lamps at x0.7 and x1.3 (a 30 % light change)."""
    from kerberos.sim.calib_views import labelled_frames

    rng = np.random.default_rng(cfg.sim.seed)
    train, tables = sim_tables(cfg, args.frames, args.background_weight, progress, rng)
    classes = list(train.pixels())
    acc = {name: {} for name in tables}
    for scale in LIGHT_SCALES:
        test = _sim_samples(labelled_frames(cfg, max(4, args.frames // 2), scale, 1, progress), rng)
        for name, t in tables.items():
            acc[name][f"x{scale:g}"] = accuracy(t, test, classes)
    result = {"method_written": args.method, "background_weight": args.background_weight, "source": "sim",
              "seed": cfg.sim.seed, "light": cfg.sim.light, "calibration_images": args.frames,
              "held_back_images": max(4, args.frames // 2),
              "calibration_pixels": {class_name(c): len(p) for c, p in train.pixels().items()}, "accuracy": acc}
    ds.save_color_table(args.out, tables[args.method], args.method)
    print(format_table(result) + "\n  (the held-back frames are rendered under the hall's lamps at x0.7, x1, x1.3)")
    write_json(args.json, result)
    if args.png:
        ds.write_png(args.png, chart(result))
    return 0
