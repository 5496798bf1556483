"""True ball paths for the prediction benchmark, and what the stereo makes of them.

A path is stepped with the simulator's physics (``kerberos.sim.physics``) from a seeded shot
of the default mix (``kerberos.sim.shots``), without robots. Frames come at the cameras'
rate with a random phase; each frame's position gets the "default noise":

- independent Gaussian error on x, y and z with sigma proportional to the ball's distance
  from the keeper's head (on the base line centre, ``head_height_m`` up);
- sigma is ``CORE_REL`` of the distance for most frames and ``TAIL_REL`` for a fraction
  ``TAIL_FRACTION``, a mixture chosen so that the 3D error is about 0.7 % of the distance
  at p50 and 5 % at p95, the stereo error measured in simulated matches
  (``docs/simulation.md``: p50 0.5-0.7 %, p95 4.9-8.0 %). One Gaussian cannot have both:
  its p95 is only 1.8 times its p50.

The error each frame reports (``sigma_m``) is the core sigma: what a calibrated locator
would claim; the tail is what it does not know about.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kerberos.sim.physics import BallState, step_ball
from kerberos.sim.shots import Shot
from kerberos.world.field import FieldConfig

CORE_REL = 0.0043  # per-axis sigma / distance
TAIL_REL = 0.032
TAIL_FRACTION = 0.10
STEP_S = 0.002  # the physics' own substep: bounces are placed to 2 ms
MAX_FLIGHT_S = 4.0
CONTACTS = ("wall", "post", "bar", "net", "keeper_touch", "opponent_touch")


def clearances(n: int, seed: int, field: FieldConfig, x_line_m: float) -> list[Shot]:
    """Lobs kicked from near the base line out into the open field: they bounce several times.

    For the landing error after a bounce; the default mix's second landings are mostly in
    the goal, where the net spoils the truth.
    """
    rng = np.random.default_rng(seed + 1)
    r = field.ball_radius_m
    return [Shot((x_line_m + float(rng.uniform(0.3, 1.5)), float(rng.uniform(-1.0, 1.0)), r),
                 (float(rng.uniform(2.0, 4.0)), float(rng.uniform(-0.8, 0.8)), float(rng.uniform(2.5, 5.0))),
                 "lob") for _ in range(n)]


@dataclass(frozen=True)
class TruePath:
    """The ball every ``STEP_S`` from the shot on: t (s), x, y, z (m); and what it hit."""

    kind: str  # 'ground', 'lob' or 'clearance'
    t: np.ndarray  # shape (n,)
    xyz: np.ndarray  # shape (n, 3)
    landings: tuple[tuple[float, float, float], ...]  # (t_s, x, y) of each ground impact
    contacts_t: tuple[float, ...]  # times of every other contact (walls, goal)

    def crossing(self, x_line_m: float) -> tuple[float, float, float] | None:
        """(t_s, y, z) where the centre first passes x = ``x_line_m`` (linear between steps)."""
        below = np.nonzero(self.xyz[:, 0] <= x_line_m)[0]
        if below.size == 0 or below[0] == 0:
            return None
        i = below[0]
        (x0, y0, z0), (x1, y1, z1) = self.xyz[i - 1], self.xyz[i]
        w = (x0 - x_line_m) / (x0 - x1)
        t = self.t[i - 1] + w * (self.t[i] - self.t[i - 1])
        return float(t), float(y0 + w * (y1 - y0)), float(z0 + w * (z1 - z0))

    def next_landing(self, t_s: float) -> tuple[float, float, float] | None:
        """The first ground impact at or after ``t_s`` (a frame taken in the step of a bounce
        is at that bounce, as the models' ``landing`` says), if nothing else is touched before it."""
        for land in self.landings:
            if land[0] >= t_s:
                if any(t_s < c < land[0] for c in self.contacts_t):
                    return None
                return land
        return None


def true_path(shot: Shot, field: FieldConfig, x_end_m: float, kind: str | None = None) -> TruePath:
    """Step the shot until the ball is past ``x_end_m`` (towards our goal), rolls, stops, or
    ``MAX_FLIGHT_S`` passes; ``kind`` overrides the shot's."""
    ball: BallState = shot.ball()
    ts, pts, landings, contacts = [0.0], [(ball.x_m, ball.y_m, ball.z_m)], [], []
    t = 0.0
    while t < MAX_FLIGHT_S and ball.x_m > x_end_m and ball.speed_mps() > 0.0:
        if kind == "clearance" and landings and ball.vz_mps == 0.0 and ball.z_m <= field.ball_radius_m:
            break  # rolls: nothing more to land
        ball, events = step_ball(ball, STEP_S, field)
        t += STEP_S
        for e in events:
            if e.kind == "ground_bounce":
                landings.append((t, e.x_m, e.y_m))
            elif e.kind in CONTACTS:
                contacts.append(t)
        ts.append(t)
        pts.append((ball.x_m, ball.y_m, ball.z_m))
    return TruePath(kind or shot.kind, np.array(ts), np.array(pts), tuple(landings), tuple(contacts))


@dataclass(frozen=True)
class Frames:
    """What the stereo reports of one path: capture times (ns) and noisy centres.

    The first ``kicked`` frames are of the ball lying where it is kicked from, before the kick
    (negative ``t_s``); the others follow the shot.
    """

    t_ns: np.ndarray  # shape (n,), int64
    t_s: np.ndarray  # the same in seconds since the shot
    xyz: np.ndarray  # shape (n, 3), measured
    sigma_m: np.ndarray  # shape (n,), the reported (core) error
    dist_m: np.ndarray  # shape (n,), true distance from the keeper's head
    kicked: int = 0  # index of the first frame at or after the kick


def _noisy(true: np.ndarray, rng: np.random.Generator, eye_m, noise_scale: float) -> tuple[np.ndarray, np.ndarray]:
    """(measured, distance) of true centres with the default noise times ``noise_scale``."""
    dist = np.linalg.norm(true - np.asarray(eye_m), axis=1)
    rel = np.where(rng.random(len(true)) < TAIL_FRACTION, TAIL_REL, CORE_REL) * noise_scale
    return true + rng.normal(size=true.shape) * (rel * dist)[:, None], dist


def observe(path: TruePath, rng: np.random.Generator, frame_hz: float, eye_m: tuple[float, float, float],
            t_end_s: float, noise_scale: float = 1.0, pre_kick_s: float = 0.0,
            rng_pre: np.random.Generator | None = None) -> Frames:
    """Frames from a random phase up to ``t_end_s``, with the default noise times ``noise_scale``;
    before them, at the same rate, ``pre_kick_s`` of the ball lying where it is kicked from (its
    noise drawn from ``rng_pre``, so that the shot's own frames are the same with or without)."""
    every = max(1, round(1.0 / (frame_hz * STEP_S)))
    first = int(rng.integers(0, every))
    idx = np.arange(first, path.t.size, every)
    idx = idx[path.t[idx] <= t_end_s]
    meas, dist = _noisy(path.xyz[idx], rng, eye_m, noise_scale)
    t_s = path.t[idx]
    n_pre = int(pre_kick_s * frame_hz)
    if n_pre > 0:
        t_pre = t_s[0] - np.arange(n_pre, 0, -1) * every * STEP_S
        m_pre, d_pre = _noisy(np.repeat(path.xyz[:1], n_pre, axis=0), rng_pre or rng, eye_m, noise_scale)
        t_s, meas, dist = np.concatenate([t_pre, t_s]), np.concatenate([m_pre, meas]), np.concatenate([d_pre, dist])
    t_ns = np.round(t_s * 1e9).astype(np.int64) + 10**12  # an arbitrary monotonic start
    return Frames(t_ns, t_s, meas, CORE_REL * noise_scale * dist, dist, max(n_pre, 0))


def realised_noise(frames: list[Frames], paths: list[TruePath]) -> dict:
    """p50 / p95 of the 3D error over distance actually drawn (a check of the mixture)."""
    rel = []
    for f, p in zip(frames, paths):
        true = np.array([p.xyz[max(0, int(round(t / STEP_S)))] for t in f.t_s])  # before the kick: where it lay
        err = np.linalg.norm(f.xyz - true, axis=1)
        rel.append(err / np.maximum(f.dist_m, 1e-9))
    r = np.concatenate(rel) if rel else np.zeros(1)
    return {"p50_rel": round(float(np.percentile(r, 50)), 4), "p95_rel": round(float(np.percentile(r, 95)), 4)}


def horizon_index(t_frames_s: np.ndarray, t_event_s: float, h_s: float) -> int | None:
    """The newest frame at least ``h_s`` before the event, or None."""
    i = int(np.searchsorted(t_frames_s, t_event_s - h_s, side="right")) - 1
    return i if i >= 0 else None

