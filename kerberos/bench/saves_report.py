"""The saves bench's figures: save rates per class and keeper, against the oracle; table and JSON.

Every shot counts: a shot is on target when the keeper-less replay scores; save rate =
saves / on-target shots (the referee's saves / (saves + goals)); a shot the oracle cannot
save is **unsaveable**; "of saveable" is the share of the oracle's saves a keeper saved too.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

TARGET_OF_ORACLE = 0.95  # the project's saves / the oracle's, overall
MAX_SIGN_CHANGES_PER_S = 1
MAX_SUITE_WALL_S = 600.0  # the whole suite, three keepers, on a 2-core machine


def _rate(num: int, den: int) -> float | None:
    return round(num / den, 4) if den else None


def _block(rows: list[dict], saveable: set[int]) -> dict:
    on = [r for r in rows if r["on_target"]]
    saves = {r["index"] for r in on if r["outcome"] == "saved"}
    goals = sum(r["outcome"] == "goal" for r in rows)
    return {"shots": len(rows), "on_target": len(on), "saves": len(saves), "goals": goals,
            "save_rate": _rate(len(saves), len(on)), "saveable": len(saveable & {r["index"] for r in on}),
            "saves_of_saveable": len(saves & saveable), "of_saveable": _rate(len(saves & saveable),
                                                                            len(saveable & {r["index"] for r in on})),
            "saves_unsaveable": len(saves - saveable)}


def _stack_extras(rows: list[dict]) -> dict:
    """Kicks and oscillation figures of a stack keeper (the oracle has neither staging nor a stack)."""
    if not rows or "sign_changes_per_s" not in rows[0]:
        return {"kicks_fired": sum(r.get("kicks_fired", 0) for r in rows)}
    worst = {k: max(r["sign_changes_per_s"][k] for r in rows) for k in rows[0]["sign_changes_per_s"]}
    over = {k: [r["index"] for r in rows if r["sign_changes_per_s"][k] > MAX_SIGN_CHANGES_PER_S] for k in worst}
    # the same from the ball's placing on, the stack still on the last shot's ball at first
    whole = [r.get("sign_changes_per_s_whole_staging") or {} for r in rows]
    worst_whole = {k: max(w.get(k, 0) for w in whole) for k in (whole[0] if whole else {})}
    over_whole = {k: [r["index"] for r, w in zip(rows, whole) if w.get(k, 0) > MAX_SIGN_CHANGES_PER_S]
                  for k in worst_whole}
    seen = sorted(r["placed_seen_s"] for r in rows if r.get("placed_seen_s") is not None)
    return {"kicks_fired": sum(r["kicks_fired"] for r in rows), "kicks_hit": sum(r["kicks_hit"] for r in rows),
            "kicks_on_stuck_ball": sum(r["kicks_on_stuck_ball"] for r in rows),
            "stuck_balls": sum(r["stuck_s"] > 0 for r in rows),
            "sign_changes_per_s_max": worst, "stagings_over_limit": over,
            "sign_changes_per_s_max_whole_staging": worst_whole, "stagings_over_limit_whole_staging": over_whole,
            "placed_ball_seen_s": {"p50": float(np.percentile(seen, 50, method="inverted_cdf")) if seen else None,
                                   "max": seen[-1] if seen else None,
                                   "never": [r["index"] for r in rows if r.get("placed_seen_s") is None]},
            "staged_s_mean": round(sum(r["staged_s"] for r in rows) / len(rows), 3),
            "pose_error_m_max": max((r.get("pose_error_m", 0.0) for r in rows), default=0.0),
            "pose_error_m_last": rows[-1].get("pose_error_m"),
            "pose_error_deg_max": max((r.get("pose_error_deg", 0.0) for r in rows), default=0.0),
            "reaction": {k: _reaction(rows, k) for k in ("moving_s", "sent_s")}}


def _reaction(rows: list[dict], key: str) -> dict:
    """p50 / p90 over the on-target shots of a reaction time (``kerberos.sim.suite_play.Reaction``);
    ``none``: shots where it never came."""
    on = [r for r in rows if r["on_target"]]
    vals = sorted(r[key] for r in on if r.get(key) is not None)
    if not vals:
        return {"n": 0, "p50": None, "p90": None, "none": len(on)}
    return {"n": len(vals), "p50": float(np.percentile(vals, 50, method="inverted_cdf")),
            "p90": float(np.percentile(vals, 90, method="inverted_cdf")), "none": len(on) - len(vals)}


OSCILLATION_KEYS = ("target", "heading")  # issue 8: "the keeper's target and heading change sign at most once per second"


def summary(result: dict) -> dict:
    """JSON-ready: ``keepers.<k>.save_rate``, ``keepers.<k>.classes.<c>.save_rate`` and the rest."""
    keepers = result["keepers"]
    classes = [c for c in _class_order() if c in result["classes"]]
    oracle = keepers.get("oracle")
    saveable = {r["index"] for r in oracle["shots"] if r["on_target"] and r["outcome"] == "saved"} if oracle else set()
    out: dict = {"seed": result["seed"], "shots": result["shots"], "suite_size": result["suite_size"],
                 "wall_s": result["wall_s"], "cores": result["cores"], "floor_us": result.get("floor_us"),
                 "vision": result.get("vision", {}),
                 "keepers": {}}
    for name, data in keepers.items():
        rows = data["shots"]
        block = _block(rows, saveable)
        block["classes"] = {c: _block([r for r in rows if r["cls"] == c], saveable) for c in classes}
        block.update(_stack_extras(rows), wall_s=data["wall_s"], cpu_s=data["cpu_s"])
        if "stereo" in data:
            block["stereo_relative_p95"] = data["stereo"]["relative"]["p95"]
            block["lockstep_timeouts"] = data["lockstep_timeouts"]
            block["line_fits"] = data.get("line_fits", {})
        out["keepers"][name] = block
    out["unsaveable"] = {c: sum(1 for r in (oracle or {"shots": []})["shots"]
                                if r["cls"] == c and r["on_target"] and r["outcome"] != "saved") for c in classes}
    by_keeper = {name: {r["index"]: r for r in data["shots"]} for name, data in keepers.items()}
    out["per_shot"] = [{"index": s["index"], "cls": s["cls"], "on_target": s["on_target"],
                        **{name: f"{rows[s['index']]['outcome']}/{rows[s['index']]['end']}"
                           for name, rows in by_keeper.items()}} for s in result["per_shot_suite"]]
    out["oracle_reaction"] = _reactions(oracle, classes)
    out["oracle_deflection_blind"] = _blind(oracle, keepers, classes)
    out["done_when"] = _done_when(out, classes)
    return out


def _reactions(oracle: dict | None, classes: list[str]) -> dict:
    """Saves of the oracle held still for a while after each shot, overall and per class."""
    if not oracle or "reaction_saves" not in oracle:
        return {}
    cls = {r["index"]: r["cls"] for r in oracle["shots"]}
    on = sum(r["on_target"] for r in oracle["shots"])
    return {delay: {"saves": len(saved), "on_target": on, "save_rate": _rate(len(saved), on),
                    "classes": {c: sum(cls[i] == c for i in saved) for c in classes}}
            for delay, saved in oracle["reaction_saves"].items()}


def _blind(oracle: dict | None, keepers: dict, classes: list[str]) -> dict:
    """The shots with robots standing in them (deflections): saves of the oracle that learns a
    deflection only at the touch, beside every keeper's saves of the same shots, per class."""
    if not oracle or "blind_saves" not in oracle:
        return {}
    cls = {r["index"]: r["cls"] for r in oracle["shots"]}
    of, saved = oracle["blind_of"], set(oracle["blind_saves"])
    out = {}
    for c in classes:
        shots = [i for i in of if cls[i] == c]
        if not shots:
            continue
        row = {"on_target": len(shots), "oracle_deflection_blind": sum(i in saved for i in shots)}
        for name, data in keepers.items():
            outcome = {r["index"]: r["outcome"] for r in data["shots"]}
            row[name] = sum(outcome.get(i) == "saved" for i in shots)
        out[c] = row
    return out


def _done_when(s: dict, classes: list[str]) -> dict:
    k = s["keepers"]
    if not all(n in k for n in ("seed", "project", "oracle")):
        return {}
    p, o, sd = k["project"], k["oracle"], k["seed"]
    ratio = _rate(p["saves"], o["saves"])
    beats = {c: (p["classes"][c]["saves"], sd["classes"][c]["saves"]) for c in classes}
    return {"project_over_oracle": ratio, "met_project_over_oracle": ratio is not None and ratio >= TARGET_OF_ORACLE,
            "project_vs_seed_saves_per_class": beats,
            "met_project_beats_seed_every_class": all(a > b for a, b in beats.values()),
            "project_sign_changes_per_s_max": p.get("sign_changes_per_s_max"),
            # the line names the target and the heading; motion and head are reported beside
            "met_no_oscillation": all((p.get("sign_changes_per_s_max") or {}).get(k, 0) <= MAX_SIGN_CHANGES_PER_S
                                      for k in OSCILLATION_KEYS),
            "project_kicks_on_stuck_ball": p.get("kicks_on_stuck_ball"),
            "met_no_kick_on_stuck_ball": p.get("kicks_on_stuck_ball") == 0,
            # only a whole suite is held to the time (a stratified part is not)
            "met_whole_suite_wall": (s["wall_s"] < MAX_SUITE_WALL_S) if s["shots"] == s["suite_size"] else None}


def _class_order() -> tuple[str, ...]:
    from kerberos.sim.suite import CLASSES

    return CLASSES


def _cell(b: dict) -> str:
    rate = "-" if b["save_rate"] is None else f"{b['save_rate']:.2f}"
    share = "" if b["of_saveable"] is None else f" ({b['of_saveable']:.2f})"
    return f"{b['saves']:>3}/{b['on_target']:<3} {rate}{share}"


def format_table(s: dict) -> str:
    """Saves / on target, save rate and (share of the oracle-saveable) per class and keeper."""
    names = [n for n in ("seed", "project", "oracle") if n in s["keepers"]]
    classes = list(next(iter(s["keepers"].values()))["classes"])
    head = f"{'class':<12} {'unsaveable':>10}  " + "  ".join(f"{n:<22}" for n in names)
    lines = [f"saves suite, seed {s['seed']}: {s['shots']} of {s['suite_size']} shots; "
             "cells: saves/on target, save rate (share of the oracle's saves)",
             "stack vision: " + (", ".join(f"{k} {v}" for k, v in s.get("vision", {}).items()) or "uncalibrated"),
             head, "-" * len(head)]
    for c in classes:
        lines.append(f"{c:<12} {s['unsaveable'].get(c, 0):>10}  "
                     + "  ".join(f"{_cell(s['keepers'][n]['classes'][c]):<22}" for n in names))
    lines.append("-" * len(head))
    lines.append(f"{'overall':<12} {sum(s['unsaveable'].values()):>10}  "
                 + "  ".join(f"{_cell(s['keepers'][n]):<22}" for n in names))
    lines.append("")
    for n in names:
        k = s["keepers"][n]
        extra = ""
        if "kicks_hit" in k:
            extra = (f"; kicks fired {k['kicks_fired']}, plates that met the ball {k['kicks_hit']}, on a stuck ball "
                     f"{k['kicks_on_stuck_ball']} ({k['stuck_balls']} stuck); sign changes per s on a still ball, "
                     f"worst: {k['sign_changes_per_s_max']} (from the placing on, the stack still on the last "
                     f"shot's ball at first: {k['sign_changes_per_s_max_whole_staging']}); the stack had the placed "
                     f"ball after p50 {k['placed_ball_seen_s']['p50']} s, max {k['placed_ball_seen_s']['max']} s, "
                     f"never in {k['placed_ball_seen_s']['never'] or 'none'}; staging {k['staged_s_mean']} s; pose error "
                     f"max {k['pose_error_m_max']} m / {k['pose_error_deg_max']} deg, at the end "
                     f"{k['pose_error_m_last']} m")
            fits = k.get("line_fits") or {}
            if fits:
                extra += (f"; line fits used {fits.get('fits_used', 0)}, refused {fits.get('fits_refused', 0)}, none "
                          f"{fits.get('fits_none', 0)}; a lost keeper searched for {fits.get('searches', 0)} times, "
                          f"found {fits.get('relocalised', 0)}")
            rx = k.get("reaction", {})
            if rx.get("moving_s", {}).get("n"):
                extra += "; after the shot (p50 / p90, on target): " + ", ".join(
                    f"{label} {rx[key]['p50']:.3f} / {rx[key]['p90']:.3f} s"
                    for key, label in (("moving_s", "the RPS calls the ball moving"), ("sent_s", "the keeper sent"))
                    if rx[key]["n"])
        lines.append(f"{n}: wall {k['wall_s']} s, cpu {k['cpu_s']} s{extra}")
    if s.get("oracle_reaction"):
        lines.append("oracle holding still after the shot, saves / on target: " + ", ".join(
            f"{delay} s {v['saves']}/{v['on_target']}" for delay, v in s["oracle_reaction"].items()))
    if s.get("oracle_deflection_blind"):
        lines.append("shots with a robot standing in them, the oracle learning a deflection only at the touch: " + "; ".join(
            f"{c} {v['oracle_deflection_blind']}/{v['on_target']} (" + ", ".join(
                f"{k} {v[k]}" for k in v if k not in ("on_target", "oracle_deflection_blind")) + ")"
            for c, v in s["oracle_deflection_blind"].items()))
    d = s.get("done_when") or {}
    if d:
        lines.append("")
        lines.append(f"project / oracle saves: {d['project_over_oracle']} (target >= {TARGET_OF_ORACLE}): "
                     f"{'met' if d['met_project_over_oracle'] else 'not met'}")
        worse = [c for c, (a, b) in d["project_vs_seed_saves_per_class"].items() if a <= b]
        lines.append("project saves more than the seed in every class: "
                     + ("met" if not worse else f"not met ({', '.join(worse)})"))
        lines.append(f"no oscillation (target and heading <= {MAX_SIGN_CHANGES_PER_S} sign change per s): "
                     f"{'met' if d['met_no_oscillation'] else 'not met'}; "
                     f"no kick on a stuck ball: {'met' if d['met_no_kick_on_stuck_ball'] else 'not met'}")
    met_wall = d.get("met_whole_suite_wall")
    target = "" if met_wall is None else \
        f" (the whole suite, target under {MAX_SUITE_WALL_S:.0f} s: {'met' if met_wall else 'not met'})"
    lines.append(f"wall time {s['wall_s']} s on {s['cores']} cores{target}")
    if s.get("floor_us"):
        a, b = s["floor_us"]
        lines.append(f"the machine: floor (cv2 BGR->HSV of 320x240, as in kerberos bench render) {a:.0f} us "
                     f"before the suite, {b:.0f} us after; the wall time is {s['wall_s'] / (0.5e-6 * (a + b)):.3g} floors")
    return "\n".join(lines)


def write_json(s: dict, path: Path) -> None:
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(s, indent=1) + "\n")
