"""The prediction benchmark's figures: tables at the horizons, curves, headline, text, JSON.

Input is what ``kerberos.bench.predict`` measured: per track configuration, per shot, the
error of every frame's prediction (infinite when the model gave none).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from kerberos.bench import predict_tracks as pt
from kerberos.world.ball_track import TrackConfig

HORIZONS_S = (1.0, 0.5, 0.25)
TARGET_CROSSING_M = 0.10  # ground shots, 0.5 s before impact
TARGET_LANDING_M = 0.20  # lobs, 0.5 s before landing
CURVE_BIN_S = 0.04
CURVE_MAX_S = 1.5
MIN_SEEN = TrackConfig().min_points  # a shot counts at a horizon once this many frames are in
LANDING_MODELS = ("parabolic", "parabolic3d", "kalman", "parabolic3d_mismatched")
WINDOWLESS = ("kalman",)  # runs once; its window is only the not-moving check's
SEEN_BINS = ((3, 5), (6, 9), (10, 14), (15, 999))  # frames seen 0.5 s before impact
_MISSED = 1e9  # stands in for "no prediction" inside percentiles


def _pct(values: list[float]) -> dict:
    """n, p50, p95 and the fraction without a prediction (its error is infinite, p = None)."""
    if not values:
        return {"n": 0, "p50": None, "p95": None, "miss": None}
    a = np.asarray(values, dtype=float)
    miss = ~np.isfinite(a)
    p50, p95 = (float(np.percentile(np.where(miss, _MISSED, a), q, method="inverted_cdf")) for q in (50, 95))
    return {"n": int(a.size), "p50": round(p50, 4) if p50 < _MISSED else None,
            "p95": round(p95, 4) if p95 < _MISSED else None, "miss": round(float(np.mean(miss)), 4)}


def _at_horizon(recs: list[dict], kind: str, key: str, h: float) -> list[float]:
    """Errors ``key`` of the newest frame at least ``h`` before each shot's crossing."""
    vals = []
    for rec in recs:
        if rec["kind"] == kind and rec["cross"] is not None:
            i = pt.horizon_index(rec["t"], rec["cross"][0], h)
            if i is not None and i + 1 >= MIN_SEEN:
                vals.append(rec[key][i])
    return vals


def _landing_at_horizon(recs: list[dict], h: float, kind: str = "lob", which: str = "any") -> list[float]:
    """Landing errors of the newest frame at least ``h`` before each landing, within its flight.

    ``which``: 'any', 'first' (the shot's first landing) or 'after_bounce' (a later one).
    """
    vals = []
    for rec in (r for r in recs if r["kind"] == kind):
        best: dict[float, tuple[float, float]] = {}
        for t_land, ttl, err in rec["land"]:
            if ttl >= h and (t_land not in best or ttl < best[t_land][0]):
                best[t_land] = (ttl, err)
        vals.extend(err for t_land, (_, err) in best.items()
                    if which == "any" or (which == "first") == (t_land == rec["first_landing"]))
    return vals


def _curve(recs: list[dict], kind: str, key: str) -> dict:
    """p50 / p95 of the error ``key`` against time to the crossing."""
    return _binned([(rec["cross"][0] - t, e) for rec in recs if rec["kind"] == kind and rec["cross"]
                    for t, e in list(zip(rec["t"], rec[key]))[MIN_SEEN - 1:]])


def _landing_curve(recs: list[dict], kind: str = "lob") -> dict:
    """p50 / p95 of the landing error against time to the landing."""
    pairs = [(ttl, err) for rec in recs if rec["kind"] == kind for _, ttl, err in rec["land"]]
    return _binned(pairs)


def _binned(pairs: list[tuple[float, float]]) -> dict:
    bins: list[list[float]] = [[] for _ in range(int(CURVE_MAX_S / CURVE_BIN_S))]
    for t, e in pairs:
        b = int(t / CURVE_BIN_S)
        if 0 <= b < len(bins):
            bins[b].append(e)
    return {"t_s": [round((i + 0.5) * CURVE_BIN_S, 3) for i in range(len(bins))],
            "p50": [_pct(b)["p50"] for b in bins], "p95": [_pct(b)["p95"] for b in bins]}


TABLES = (("ground_crossing_y", "ground", "ey"), ("lob_crossing_y", "lob", "ey"), ("lob_crossing_z", "lob", "ez"))


def summary(cost: dict, errors: dict, paths: list, config: dict) -> dict:
    """The JSON document: config, costs, headline figures, tables at the horizons, curves."""
    tables: dict[str, list] = {name: [] for name, _, _ in TABLES}
    tables["lob_landing"] = []
    tables["landing_0_5s_first_or_after_bounce"] = []
    curves: dict[str, dict] = {name: {} for name in tables}
    for (model, window), recs in errors.items():
        label = f"{model}/{window}" if model not in WINDOWLESS else model
        for name, kind, key in TABLES:
            for h in HORIZONS_S:
                tables[name].append({"model": model, "window": window, "horizon_s": h,
                                     **_pct(_at_horizon(recs, kind, key, h))})
            curves[name][label] = _curve(recs, kind, key)
        if model in LANDING_MODELS:
            tables["landing_0_5s_first_or_after_bounce"] += [
                {"model": model, "window": window, "shots": kind, "landing": which,
                 **_pct(_landing_at_horizon(recs, 0.5, kind, which))}
                for kind in ("lob", "clearance") for which in ("first", "after_bounce")]
            for h in HORIZONS_S:
                tables["lob_landing"].append({"model": model, "window": window, "horizon_s": h,
                                              **_pct(_landing_at_horizon(recs, h))})
            curves["lob_landing"][label] = _landing_curve(recs)
            curves.setdefault("clearance_landing", {})[label] = _landing_curve(recs, "clearance")
    tables["ground_crossing_y_0_5s_by_frames_seen"] = [
        {"model": model, "window": window, "frames_seen": f"{lo}-{hi}", **_pct(_by_seen(recs, lo, hi))}
        for (model, window), recs in errors.items() for lo, hi in SEEN_BINS]
    counts = {k: sum(p.kind == k for p in paths) for k in ("ground", "lob", "clearance")}
    return {"config": {**config, "counts": counts}, "models": cost,
            "crossing_error_m_at_0_5s": _headline(tables["ground_crossing_y"], "ground", TARGET_CROSSING_M),
            "landing_error_m_at_0_5s": _headline(tables["lob_landing"], "lob", TARGET_LANDING_M),
            "tables": tables, "curves": curves}


def _by_seen(recs: list[dict], lo: int, hi: int, h: float = 0.5) -> list[float]:
    """Ground crossing errors at ``h`` of the shots seen in ``lo``..``hi`` frames by then."""
    vals = []
    for rec in recs:
        if rec["kind"] == "ground" and rec["cross"] is not None:
            i = pt.horizon_index(rec["t"], rec["cross"][0], h)
            if i is not None and lo <= i + 1 <= hi:
                vals.append(rec["ey"][i])
    return vals


def _headline(rows: list[dict], kind: str, target_m: float) -> dict:
    """The default model's p50 at 0.5 s (``TrackConfig()``), the best row, and the target."""
    at = [r for r in rows if r["horizon_s"] == 0.5 and r["p50"] is not None]
    default = TrackConfig()
    mine = next((r for r in at if r["model"] == default.model and r["window"] == default.n_points), None)
    if mine is None:  # the default model has no landing: the best stands in
        mine = min(at, key=lambda r: r["p50"], default=None)
    best = min(at, key=lambda r: (r["p50"], r["p95"] if r["p95"] is not None else math.inf), default=None)

    def row(r):
        return None if r is None else {k: r[k] for k in ("model", "window", "n", "p50", "p95", "miss")}
    value = mine["p50"] if mine else None
    return {kind: value, "statistic": "p50", "model": row(mine), "best": row(best), "target_m": target_m,
            "met": value is not None and value <= target_m,
            "met_by_best_p95": best is not None and best["p95"] is not None and best["p95"] <= target_m}


def format_table(result: dict) -> str:
    """The figures as the text ``kerberos bench predict`` prints."""
    c, noise = result["config"], result["config"]["noise"]
    lines = [f"track prediction: {c['counts']['ground']} ground shots, {c['counts']['lob']} lobs, "
             f"{c['counts']['clearance']} clearances (seed {c['seed']}), "
             f"{c['frame_hz']:.0f} Hz, base line x = {c['x_line_m']:.2f} m",
             f"noise: sigma {100 * noise['core_rel_sigma']:.2f}% of distance per axis, {100 * noise['tail_fraction']:.0f}%"
             f" of frames {100 * noise['tail_rel_sigma']:.1f}%; drawn 3D error p50 {100 * noise['p50_rel']:.2f}%"
             f" / p95 {100 * noise['p95_rel']:.2f}% of distance", ""]
    lines += _cost_lines(result["models"])
    for name, title in (("ground_crossing_y", "ground shots: crossing y error at the base line (m)"),
                        ("lob_crossing_y", "lobs: crossing y error at the base line (m)"),
                        ("lob_crossing_z", "lobs: crossing height error at the base line (m)"),
                        ("lob_landing", "lobs: landing point error (m), time before the next landing")):
        lines += ["", title] + _horizon_lines(result["tables"][name])
    lines += ["", "ground shots, 0.5 s before impact, by frames seen by then: crossing y error p50 / p95 (n)"]
    lines += _split_lines(result["tables"]["ground_crossing_y_0_5s_by_frames_seen"],
                          [f"{lo}-{hi} frames" for lo, hi in SEEN_BINS])
    lines += ["", "0.5 s before landing: landing point error p50 / p95 (n), the shot's first landing or one after"
              " a bounce; lobs at our goal, and clearances (lobs out into the field, bouncing on)"]
    lines += _split_lines(result["tables"]["landing_0_5s_first_or_after_bounce"],
                          ["lob first", "lob after bounce", "clear. first", "clear. after bounce"])
    return "\n".join(lines + [""] + _target_lines(result))


def _cost_lines(models: dict) -> list[str]:
    lines = ["cost per update (window 10), ratio to numpy.polyfit refitting the same window in this run",
             f"{'model':<24}{'stream':<8}{'us/update':>10}{'polyfit us':>12}{'ratio':>8}{'us/frame':>10}"]
    for name, figures in models.items():
        for stream, m in (("ground", figures), ("air", figures.get("air"))):
            if m is not None:
                lines.append(f"{name:<24}{stream:<8}{m['us_per_update']:>10.2f}{m['polyfit_us']:>12.2f}"
                             f"{m['ratio_to_polyfit']:>8.3f}{m['track_us_per_frame']:>10.2f}")
    return lines


def _keys(rows: list[dict]) -> list[tuple[str, int]]:
    return list(dict.fromkeys((r["model"], r["window"]) for r in rows))


def _label(model: str, window: int) -> str:
    return f"{model:<24}{'-' if model in WINDOWLESS else window:>7}"


def _horizon_lines(rows: list[dict]) -> list[str]:
    lines = [f"{'model':<24}{'window':>7}" + "".join(f"{f'{h:.2f} s p50/p95':>20}" for h in HORIZONS_S)
             + f"{'n@0.5':>7}{'miss@0.5':>9}"]
    for key in _keys(rows):
        rr = {r["horizon_s"]: r for r in rows if (r["model"], r["window"]) == key}
        cells = "".join(f"{_m(rr[h]['p50']) + ' / ' + _m(rr[h]['p95']):>20}" for h in HORIZONS_S)
        lines.append(f"{_label(*key)}{cells}{rr[0.5]['n']:>7}{_m(rr[0.5]['miss']):>9}")
    return lines


def _split_lines(rows: list[dict], columns: list[str]) -> list[str]:
    """One line per model and window, one cell per row of it, in the rows' order."""
    lines = [f"{'model':<24}{'window':>7}" + "".join(f"{c:>22}" for c in columns)]
    for key in _keys(rows):
        cells = "".join(f"{_m(r['p50']) + ' / ' + _m(r['p95']) + ' (' + str(r['n']) + ')':>22}"
                        for r in rows if (r["model"], r["window"]) == key)
        lines.append(_label(*key) + cells)
    return lines


def _target_lines(result: dict) -> list[str]:
    lines = []
    for name, label in (("crossing_error_m_at_0_5s", "ground crossing"), ("landing_error_m_at_0_5s", "lob landing")):
        h = result[name]
        mine, best = h["model"] or {}, h["best"] or {}
        lines.append(f"target {label} <= {h['target_m']:.2f} m at 0.5 s: default {mine.get('model')}/"
                     f"{mine.get('window')} p50 {_m(mine.get('p50'))} ({'met' if h['met'] else 'NOT met'}), "
                     f"p95 {_m(mine.get('p95'))}; best {best.get('model')}/{best.get('window')} p50 "
                     f"{_m(best.get('p50'))} p95 {_m(best.get('p95'))} "
                     f"(p95 {'met' if h['met_by_best_p95'] else 'NOT met'})")
    return lines


def write_json(result: dict, path: Path) -> None:
    Path(path).write_text(json.dumps(result, indent=1))


def _m(x) -> str:
    return "-" if x is None else f"{x:.3f}"
