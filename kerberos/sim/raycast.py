"""Vectorised ray casting for the renderer: rectangles, boxes, spheres, a mip-mapped floor.

Rays come as one origin ``o`` (3,) and unit directions ``d`` of shape (3, n) float32 in
the field frame (rows x, y, z, contiguous so every row op is a flat loop). Hit distances
``t`` are metres along the ray. Misses are ``inf``.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from kerberos.sim.scene import Rect, TextureFrame

_EPS = 1e-6


def nearest_rect(rects: tuple[Rect, ...], o: np.ndarray, d: np.ndarray, t_best: np.ndarray,
                 id_best: np.ndarray) -> None:
    """Lower ``t_best`` (n,) to the nearest rectangle hit, writing its index into ``id_best`` (n,).

    Rectangles that no ray can reach (all rays head away from the plane) are skipped.
    """
    if d.shape[1] == 0:
        return
    d_min, d_max = d.min(axis=1), d.max(axis=1)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inv = 1.0 / d
        for i, r in enumerate(rects):
            gap = r.coord_m - o[r.axis]  # the ray must move towards the plane
            if (gap > 0 and d_max[r.axis] <= 0) or (gap < 0 and d_min[r.axis] >= 0):
                continue
            t = inv[r.axis] * np.float32(gap)
            hit = t > 0
            hit &= t < t_best
            for a, lo, hi in zip([x for x in range(3) if x != r.axis], r.lo, r.hi):
                p = d[a] * t
                p += np.float32(o[a])
                hit &= p >= lo
                hit &= p <= hi
            np.copyto(t_best, t, where=hit)
            id_best[hit] = i


def box_hit(o: np.ndarray, d: np.ndarray, centre_xy: tuple[float, float], theta_rad: float,
            half_lw: tuple[float, float], height_m: float):
    """Nearest hit of rays with a box standing on the floor, rotated by theta about z.

    Returns (t (n,) with inf on a miss, face (n,) int8: 0 = side along the box x normal,
    1 = side along its y normal, 2 = top/bottom, normal (3, n) float32 unit in the field frame).
    Rays starting inside the box miss it.
    """
    c, s = math.cos(theta_rad), math.sin(theta_rad)
    rel = (o[0] - centre_xy[0], o[1] - centre_xy[1])
    o_box = (c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1], o[2] - height_m / 2.0)
    d_box = (c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2])
    half = (half_lw[0], half_lw[1], height_m / 2.0)
    near, far = [], []
    with np.errstate(divide="ignore", invalid="ignore"):
        for k in range(3):
            inv = 1.0 / d_box[k]
            t1 = (-half[k] - o_box[k]) * inv
            t2 = (half[k] - o_box[k]) * inv
            near.append(np.fmin(t1, t2))
            far.append(np.fmax(t1, t2))
    t_near = np.maximum(np.maximum(near[0], near[1]), near[2])
    t_far = np.minimum(np.minimum(far[0], far[1]), far[2])
    hit = (t_near <= t_far) & (t_near > _EPS)
    t = np.where(hit, t_near, np.float32(np.inf)).astype(np.float32)
    face = np.where(near[2] >= t_near, 2, np.where(near[0] >= t_near, 0, 1)).astype(np.int8)
    # the normal faces the ray: minus the sign of the direction along the face axis
    n_box = [np.where(face == k, -np.sign(d_box[k]), 0.0).astype(np.float32) for k in range(3)]
    normal = np.stack([c * n_box[0] - s * n_box[1], s * n_box[0] + c * n_box[1], n_box[2]])
    return t, face, normal


def sphere_hit(o: np.ndarray, d: np.ndarray, centre: np.ndarray, radius_m: float):
    """Nearest hit of rays with a sphere: (t (n,) with inf on a miss, unit normal (3, n))."""
    oc = np.asarray(o, np.float64) - np.asarray(centre, np.float64)
    b = d[0] * np.float32(oc[0]) + d[1] * np.float32(oc[1]) + d[2] * np.float32(oc[2])
    disc = b * b - np.float32(oc @ oc - radius_m * radius_m)
    hit = disc >= 0
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    hit &= t > _EPS
    t = np.where(hit, t, np.float32(np.inf))
    normal = (d * np.where(hit, t, 0.0) + oc[:, None].astype(np.float32)) / np.float32(radius_m)
    return t, normal


class MipFloor:
    """The floor texture as a mip pyramid packed in one uint32 (BGRA) atlas, sampled nearest.

    Each ray picks the level whose texel matches its footprint on the floor, so distant lines
    fade as a real pixel would average them instead of flickering (aliasing). Level k sits at
    atlas row 2*H - (2*H >> k) with the row stride of level 0, so a texel's index is pure
    integer arithmetic (no per-pixel table lookups).
    """

    def __init__(self, texture: np.ndarray, frame: TextureFrame, levels: int = 5):
        self.frame, self.levels = frame, levels
        step = 1 << levels
        h, w = texture.shape[:2]
        tex = cv2.copyMakeBorder(texture, 0, -h % step, 0, -w % step, cv2.BORDER_REPLICATE)
        self.height, self.width = tex.shape[:2]
        atlas = np.zeros((2 * self.height, self.width), np.uint32)
        for k in range(levels):
            row = 2 * self.height - ((2 * self.height) >> k)
            atlas[row:row + tex.shape[0], :tex.shape[1]] = pack_bgr(tex.reshape(-1, 3)).reshape(tex.shape[:2])
            # each texel of the next level the mean of the 2 x 2 it covers: the sampler takes coarse
            # texel k for fine texels 2k and 2k + 1 (cv2.pyrDown centres it on 2k, which drew every
            # distant line half a coarse texel off: 0.5 cm at the next level, 1.5 and 3.5 cm beyond)
            tex = cv2.resize(tex, (tex.shape[1] // 2, tex.shape[0] // 2), interpolation=cv2.INTER_AREA)
        self.atlas = atlas.ravel()
        # level k is chosen when the footprint is between 2^(k-1/2) and 2^(k+1/2) texels
        self.bins = [np.float32(2.0 ** (k - 0.5)) for k in range(1, levels)]

    def sample(self, gx: np.ndarray, gy: np.ndarray, footprint_m: np.ndarray) -> np.ndarray:
        """Packed colours (n,) uint32 at floor points (gx, gy) (n,) metres, footprint (n,) metres.

        Points off the texture take its border colour (the grey floor outside).
        """
        f = self.frame
        scale = np.float32(1.0 / f.res_m)
        j = np.clip((gx - np.float32(f.x_min_m)) * scale, 0, self.width - 1).astype(np.int32)
        i = np.clip((np.float32(f.y_max_m) - gy) * scale, 0, self.height - 1).astype(np.int32)
        texels = footprint_m * scale
        level = (texels > self.bins[0]).astype(np.int32)
        for b in self.bins[1:]:  # a few compares beat np.digitize's binary search by 10x
            level += texels > b
        lin = np.right_shift(np.int32(2 * self.height), level)
        np.subtract(np.int32(2 * self.height), lin, out=lin)
        lin += i >> level
        lin *= np.int32(self.width)
        lin += j >> level
        return self.atlas[lin]


def pack_bgr(bgr: np.ndarray) -> np.ndarray:
    """(n, 3) uint8 BGR to (n,) uint32 whose little-endian bytes are B, G, R, 255."""
    bgr = np.asarray(bgr, np.uint32).reshape(-1, 3)
    return bgr[:, 0] | (bgr[:, 1] << 8) | (bgr[:, 2] << 16) | np.uint32(0xFF000000)
