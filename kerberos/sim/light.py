"""The hall's light, seeded per match: brightness, colour temperature, uneven light over the field.

The seed calibrated its colour table for the hall it played in (4.2.1: "the light conditions
in a RoboCup field are well defined and no large changes appear"); a team arriving at a
venue finds another light. ``Light.draw(seed)`` gives a hall whose light differs from the
reference (the light the nominal colours are defined under) by:

- brightness: x0.85-1.15 (uniform): halls are lit to a few hundred lux, unevenly per hall;
- colour temperature: 3200-6500 K (uniform in mired) against the cameras' fixed white balance
  at 5000 K: a warm hall tints everything orange, a cold one blue (per-channel gains from a
  black body's chromaticity, to first order);
- unevenness: a few lamps above the field, so the floor and everything on it is up to
  +-15 % brighter under a lamp than between them (a smooth field of gains in the field's
  coordinates, applied to every surface where the camera's ray meets it).

``scaled(k)`` is the same hall with all its lamps k times as bright (the seed's light change).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

WHITE_BALANCE_K = 5000.0
GRID_M = 0.1  # resolution of the unevenness grid
EXTENT_M = 8.0  # the grid covers +-EXTENT_M in x and +-EXTENT_M / 1.5 in y


def channel_gains(kelvin: float) -> np.ndarray:
    """(B, G, R) gains of a light of ``kelvin`` seen by a camera balanced for WHITE_BALANCE_K."""
    # first-order fit of a black body's R/G and B/G ratios against mired, around 5000 K
    dm = 1e6 / kelvin - 1e6 / WHITE_BALANCE_K  # mired difference: + warmer
    return np.array([1.0 - 0.0022 * dm, 1.0, 1.0 + 0.0016 * dm], np.float32).clip(0.3, 2.0)


@dataclass(frozen=True, slots=True, eq=False)
class Light:
    brightness: float = 1.0
    kelvin: float = WHITE_BALANCE_K
    lamps: tuple[tuple[float, float, float, float], ...] = ()  # (x_m, y_m, sigma_m, amplitude)

    @classmethod
    def draw(cls, seed: int) -> "Light":
        rng = np.random.default_rng([seed, 4021])
        mired = rng.uniform(1e6 / 6500.0, 1e6 / 3200.0)
        lamps = tuple((float(rng.uniform(-6, 6)), float(rng.uniform(-4, 4)), float(rng.uniform(1.5, 3.0)),
                       float(rng.uniform(0.1, 0.3))) for _ in range(4))
        return cls(float(rng.uniform(0.85, 1.15)), 1e6 / mired, lamps)

    def scaled(self, k: float) -> "Light":
        return Light(self.brightness * k, self.kelvin, self.lamps)

    def describe(self) -> dict:
        return {"brightness": self.brightness, "kelvin": self.kelvin, "lamps": [list(x) for x in self.lamps]}

    def grid(self) -> tuple[np.ndarray, float, float]:
        """The unevenness as a grid of gains (rows y, cols x), normalised to a mean of 1 over the field."""
        xs = np.arange(-EXTENT_M, EXTENT_M + GRID_M, GRID_M)
        ys = np.arange(-EXTENT_M / 1.5, EXTENT_M / 1.5 + GRID_M, GRID_M)
        X, Y = np.meshgrid(xs, ys)
        g = np.ones_like(X)
        for x, y, s, a in self.lamps:
            g += a * np.exp(-((X - x) ** 2 + (Y - y) ** 2) / (2 * s * s))
        inside = (np.abs(X) <= 6) & (np.abs(Y) <= 4)
        g /= g[inside].mean()
        g = 1.0 + np.clip(g - 1.0, -0.15, 0.15)
        return g.astype(np.float32), float(xs[0]), float(ys[0])


class LightPainter:
    """Applies a ``Light`` to packed colours of rays that met a surface (the renderer's per-frame step)."""

    def __init__(self, light: Light) -> None:
        self.light = light
        self.grid, self.x0, self.y0 = light.grid()
        self.gains = (channel_gains(light.kelvin) * light.brightness).astype(np.float32)
        # per grid cell the gains of B, G, R and the pad byte (1: it rides along)
        self._cells = self.grid.reshape(-1, 1) * np.append(self.gains, np.float32(1.0))

    def apply(self, col8: np.ndarray, origin: np.ndarray, d: np.ndarray, depth: np.ndarray) -> None:
        """col8 (n, 4) uint8 BGR+pad, in place; rays ``origin`` (3,) + ``depth`` (n,) * ``d`` (3, n).

        Each pixel takes the gain of the grid cell its ray ends in (the nearest cell at the
        grid's edge, cell 0 for a ray that ends nowhere), rounded half up, saturated at 255.
        """
        with np.errstate(invalid="ignore", over="ignore"):
            x = origin[0] + depth * d[0]
            y = origin[1] + depth * d[1]
        gy, gx = self.grid.shape
        x -= self.x0
        x /= GRID_M
        y -= self.y0
        y /= GRID_M
        for v, top in ((x, gx - 1), (y, gy - 1)):
            np.fmax(v, 0.0, out=v)  # fmax: NaN (a ray to nowhere) becomes 0
            np.minimum(v, top, out=v)
        cell = y.astype(np.intp)
        cell *= gx
        cell += x.astype(np.intp)
        lit = np.take(self._cells, cell, axis=0)  # 10x faster than self._cells[cell] (numpy 2.4)
        lit *= col8
        lit += np.float32(0.5)
        np.minimum(lit, 255.0, out=lit)
        lit[:, 3] = 255.0
        np.copyto(col8, lit, casting="unsafe")
