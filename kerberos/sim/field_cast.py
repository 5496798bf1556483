"""Ray casting of the static field of seed 1.2.1: floor, border walls, goal boxes, the hall.

From a camera inside the field (the keeper's cameras always are) the field is a convex
room: a ray that meets the floor inside it meets nothing static first, and one that leaves
it does so through one border wall, over it, or through a goal mouth. That gives a cheap
exact cast: a few operations for every ray, a wall exit for the rays that leave, and a
goal-box exit (through the mouth) or entry (over the wall) for the few that go on. From
anywhere else every rectangle is tested (slow but exact).
"""

from __future__ import annotations

import numpy as np

from kerberos.sim import raycast as rc
from kerberos.sim.scene import HALL_BGR, draw_field_texture, goal_rects, lambert, shade_bgr, wall_rects
from kerberos.world.field import NOMINAL_BGR, Color, FieldConfig

_EPS = 1e-6


def _pack(bgr_list) -> np.ndarray:
    return rc.pack_bgr(np.array(bgr_list, np.uint8))


def _shaded(color: Color, normals) -> np.ndarray:
    """Packed colours (k,) of a colour on faces with the given unit normals (k, 3)."""
    return _pack([shade_bgr(NOMINAL_BGR[color], lambert(np.array(n, float))) for n in normals])


class FieldCaster:
    """Colours and distances of the static field for rays (origin o (3,), unit d (3, n) float32)."""

    def __init__(self, field: FieldConfig, rng: np.random.Generator):
        self.field = field
        texture, frame = draw_field_texture(field, rng)
        self.floor = rc.MipFloor(texture, frame)
        self.rects = wall_rects(field) + goal_rects(field)
        # inside faces of the walls, indexed by 2 * (x wall) + (ray heading to + along that axis)
        self._walls = _shaded(Color.WHITE, [(0, 1, 0), (0, -1, 0), (1, 0, 0), (-1, 0, 0)])
        # inner faces of each goal: back wall (facing the field), side at +y, side at -y, top (underside)
        self._goal_colors = {s: (c, _shaded(c, [(-s, 0, 0), (0, -1, 0), (0, 1, 0), (0, 0, -1)]))
                             for s, c in ((-1, field.our_goal_color_class()), (1, field.their_goal_color_class()))}
        self.hall = _pack([HALL_BGR])[0]

    def cast(self, o: np.ndarray, d: np.ndarray, pixel_rad: float, col: np.ndarray, depth: np.ndarray,
             brute_force: bool = False) -> None:
        """Fill col (n,) packed uint32 and depth (n,) float32 metres (inf: the hall) for rays d (3, n).

        ``pixel_rad`` is the angle one pixel spans; it picks the floor texture's mip level.
        ``brute_force`` tests every rectangle even from inside the field: the slow reference
        the fast path is checked against.
        """
        f = self.field
        t_floor = np.float32(-o[2]) / np.minimum(d[2], np.float32(-_EPS))  # huge when looking up
        gx = d[0] * t_floor + np.float32(o[0])
        gy = d[1] * t_floor + np.float32(o[1])
        footprint = t_floor * np.float32(pixel_rad) / np.sqrt(np.maximum(-d[2], np.float32(1e-3)))
        col[:] = self.floor.sample(gx, gy, footprint)
        depth[:] = t_floor
        if abs(o[0]) < f.half_length_m and abs(o[1]) < f.half_width_m and not brute_force:
            leave = np.abs(gx) > f.half_length_m
            leave |= np.abs(gy) > f.half_width_m
            leave |= d[2] >= -_EPS
            self._leave_field(o, d, np.flatnonzero(leave), col, depth)
        else:
            self._all_rects(o, d, col, depth)

    def _leave_field(self, o, d, cand, col, depth) -> None:
        """Rays ``cand`` leave the field: wall, or past it (hall, floor outside, a goal box)."""
        f = self.field
        dc = np.take(d, cand, axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            tx = (np.copysign(np.float32(f.half_length_m), dc[0]) - np.float32(o[0])) / dc[0]
            ty = (np.copysign(np.float32(f.half_width_m), dc[1]) - np.float32(o[1])) / dc[1]
        on_x = tx < ty
        t = np.where(on_x, tx, ty)
        hz = dc[2] * t + np.float32(o[2])
        in_mouth = on_x & (np.abs(dc[1] * t + np.float32(o[1])) < f.half_goal_width_m)
        wall = (hz <= f.border_height_m) & ~in_mouth
        idx = cand[wall]
        depth[idx] = t[wall]
        col[idx] = self._walls[(on_x * 2 + (np.where(on_x, dc[0], dc[1]) > 0))[wall]]
        up = cand[~wall & (dc[2] >= -_EPS)]
        col[up] = self.hall
        depth[up] = np.inf
        for s in (-1, 1):
            toward = on_x & ((dc[0] > 0) if s > 0 else (dc[0] < 0))
            mouth = toward & in_mouth & (hz < f.goal_height_m)
            p = np.flatnonzero(mouth)
            self._goal_inside(s, o, np.take(dc, p, axis=1), cand[p], col, depth)
            # over the border: a ray already above the goal box there and not coming down
            # cannot meet its outside (most of them: the hall)
            above = (hz > f.goal_height_m) & (dc[2] >= 0)
            p = np.flatnonzero(toward & ~wall & ~mouth & ~above)
            self._goal_outside(s, o, np.take(dc, p, axis=1), cand[p], col, depth)

    def _goal_inside(self, s: int, o, d, idx, col, depth) -> None:
        """Rays ``idx`` (directions d) entered goal ``s`` (-1 ours, +1 theirs) through its mouth:
        they end on its back, a side, its top or its floor, whichever they reach first."""
        if len(idx) == 0:
            return
        f = self.field
        with np.errstate(divide="ignore", invalid="ignore"):
            t_back = (np.float32(s * (f.half_length_m + f.goal_depth_m)) - np.float32(o[0])) / d[0]
            t_side = (np.copysign(np.float32(f.half_goal_width_m), d[1]) - np.float32(o[1])) / d[1]
            t_top = (np.float32(f.goal_height_m) - np.float32(o[2])) / d[2]
        going_up = d[2] > 0
        t_z = np.where(going_up, t_top, depth[idx])  # depth holds the floor distance here
        t = np.minimum(np.minimum(t_back, t_side), t_z)
        face = np.where(t == t_back, 0, np.where(t == t_side, np.where(d[1] > 0, 1, 2), 3))
        painted = (face < 3) | going_up  # the goal's floor keeps the carpet texture
        col[idx[painted]] = self._goal_colors[s][1][face[painted]]
        depth[idx] = t

    def _goal_outside(self, s: int, o, d, idx, col, depth) -> None:
        """Rays ``idx`` passed over the border near goal ``s``: they may hit its outside faces."""
        if len(idx) == 0:
            return
        f = self.field
        x_mid = s * (f.half_length_m + f.goal_depth_m / 2.0)
        t, _, normal = rc.box_hit(o, d, (x_mid, 0.0), 0.0, (f.goal_depth_m / 2.0, f.half_goal_width_m),
                                  f.goal_height_m)
        hit = t < depth[idx]
        if hit.any():
            colour = np.asarray(NOMINAL_BGR[self._goal_colors[s][0]], np.float32)
            shaded = colour * lambert(normal[:, hit].T)[:, None]
            col[idx[hit]] = rc.pack_bgr(np.clip(shaded, 0, 255).astype(np.uint8))
            depth[idx[hit]] = t[hit]

    def _all_rects(self, o, d, col, depth) -> None:
        """Camera outside the field: test every wall and goal rectangle against every ray."""
        looking_up = d[2] >= -_EPS
        t_best = np.where(looking_up, np.float32(np.inf), depth)
        id_best = np.full(d.shape[1], -1, np.int16)
        rc.nearest_rect(self.rects, o, d, t_best, id_best)
        palette = _pack([r.shaded_bgr(o[r.axis] - r.coord_m) for r in self.rects])
        hit = id_best >= 0
        col[hit] = palette[id_best[hit]]
        col[looking_up & ~hit] = self.hall
        depth[:] = t_best
