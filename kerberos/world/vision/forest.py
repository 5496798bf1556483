"""A small random forest (extremely randomised trees) for two classes, in numpy.

OpenCV 5 no longer ships ``cv2.ml`` in its main modules (it moved to opencv_contrib, whose
wheel would replace the project's ``cv2``), so the forest that picks the ball among the
colour candidates is this one: ~30 features, a few thousand training rows, a few dozen
candidates per frame. Training (offline, ``fit_forest``) draws for every node a few
random features and one random threshold each, between the node's minimum and maximum
of that feature, and keeps the split with the lowest Gini impurity (Geurts et al. 2006,
"Extremely randomized trees"); each tree sees a bootstrap sample. Prediction walks all
trees for all rows at once, one level per numpy step.

All trees live in flat arrays: node ``i`` tests ``X[:, feature[i]] <= threshold[i]`` and
goes to ``left[i]`` or ``right[i]``; a leaf has ``feature[i] == -1`` and points to itself,
and ``value[i]`` is its fraction of positive training rows. ``roots[t]`` is tree t's root.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_ARRAYS = ("feature", "threshold", "left", "right", "value", "roots")


@dataclass(frozen=True, slots=True, eq=False)
class Forest:
    """A trained forest; ``predict_proba(X (N, F)) -> (N,)`` mean leaf value over the trees."""

    feature: np.ndarray  # (nodes,) int32, -1 at a leaf
    threshold: np.ndarray  # (nodes,) float32
    left: np.ndarray  # (nodes,) int32
    right: np.ndarray  # (nodes,) int32
    value: np.ndarray  # (nodes,) float32, P(positive) of the leaf's training rows
    roots: np.ndarray  # (trees,) int32
    depth: int  # longest root-to-leaf path
    n_features: int

    def __post_init__(self) -> None:
        dtypes = {"feature": np.int32, "threshold": np.float32, "left": np.int32, "right": np.int32,
                  "value": np.float32, "roots": np.int32}
        n = len(np.asarray(self.feature))
        for name, dt in dtypes.items():
            a = np.array(getattr(self, name), dtype=dt).ravel()
            if name != "roots" and len(a) != n:
                raise ValueError(f"forest: {name} has {len(a)} nodes, feature has {n}")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        inner = self.feature >= 0
        if n == 0 or len(self.roots) == 0 or (self.feature >= self.n_features).any() or (
                (self.left < 0) | (self.left >= n) | (self.right < 0) | (self.right >= n)).any() or (
                (self.roots < 0) | (self.roots >= n)).any() or not inner.any() and self.depth != 0:
            raise ValueError("forest: node indices out of range")

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        """P(positive) of each row of ``X`` (N, n_features) -> (N,) float64 in [0, 1]."""
        X = np.asarray(X, dtype=np.float32).reshape(-1, self.n_features)
        if len(X) == 0:
            return np.zeros(0)
        node = np.broadcast_to(self.roots[:, None], (len(self.roots), len(X))).copy()  # (trees, N)
        rows = np.broadcast_to(np.arange(len(X))[None, :], node.shape)
        for _ in range(self.depth):
            f = self.feature[node]
            go_left = X[rows, np.maximum(f, 0)] <= self.threshold[node]
            node = np.where(f < 0, node, np.where(go_left, self.left[node], self.right[node]))
        return self.value[node].mean(axis=0).astype(np.float64)

    def to_arrays(self) -> dict[str, np.ndarray]:
        out = {name: np.asarray(getattr(self, name)) for name in _ARRAYS}
        out["shape"] = np.array([self.depth, self.n_features], np.int64)
        return out

    @classmethod
    def from_arrays(cls, arrays) -> "Forest":
        depth, n_features = (int(v) for v in np.asarray(arrays["shape"]).ravel()[:2])
        return cls(*(np.asarray(arrays[name]) for name in _ARRAYS), depth=depth, n_features=n_features)


def _gini(pos: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Weighted Gini impurity n * 2 p (1 - p) of nodes with ``pos`` positives of ``n`` rows."""
    with np.errstate(invalid="ignore", divide="ignore"):
        p = np.where(n > 0, pos / np.maximum(n, 1), 0.0)
    return 2.0 * n * p * (1.0 - p)


def _best_split(X: np.ndarray, y: np.ndarray, rng: np.random.Generator, k: int, min_leaf: int):
    """(feature, threshold) of the best of ``k`` random splits of rows (X, y), or None."""
    lo, hi = X.min(axis=0), X.max(axis=0)
    usable = np.flatnonzero(hi > lo)
    if len(usable) == 0:
        return None
    feats = rng.choice(usable, size=min(k, len(usable)), replace=False)
    thr = rng.uniform(lo[feats], hi[feats]).astype(np.float32)
    goes_left = X[:, feats] <= thr  # (n, k)
    n_left = goes_left.sum(axis=0)
    pos_left = (goes_left & (y[:, None] > 0)).sum(axis=0)
    n, pos = len(y), int(y.sum())
    cost = _gini(pos_left, n_left) + _gini(pos - pos_left, n - n_left)
    cost = np.where((n_left >= min_leaf) & (n - n_left >= min_leaf), cost, np.inf)
    best = int(np.argmin(cost))
    if not np.isfinite(cost[best]):
        return None
    return int(feats[best]), float(thr[best])


def fit_forest(X: np.ndarray, y: np.ndarray, n_trees: int = 100, max_depth: int = 12, min_leaf: int = 2,
               features_per_split: int | None = None, seed: int = 0) -> Forest:
    """Train on rows ``X`` (N, F) with labels ``y`` (N,) in {0, 1}; deterministic for a ``seed``.

    Each tree grows on a bootstrap sample until a node is pure, ``max_depth`` deep or would
    leave a side with fewer than ``min_leaf`` rows. ``features_per_split``: random features
    tried at each node (default sqrt(F)).
    """
    X = np.asarray(X, dtype=np.float32)
    y = (np.asarray(y).ravel() > 0).astype(np.int8)
    if X.ndim != 2 or len(X) != len(y) or len(y) == 0:
        raise ValueError(f"fit_forest: X (N, F) and y (N,) needed, got {X.shape} and {y.shape}")
    k = features_per_split or max(1, int(round(np.sqrt(X.shape[1]))))
    rng = np.random.default_rng(seed)
    feature, threshold, left, right, value, roots = [], [], [], [], [], []
    depth_seen = 0
    for _ in range(n_trees):
        rows = rng.integers(0, len(y), len(y))
        roots.append(len(feature))
        stack = [(rows, 0, len(feature))]
        feature.append(-1), threshold.append(0.0), left.append(0), right.append(0), value.append(0.0)
        while stack:
            idx, depth, node = stack.pop()
            yy = y[idx]
            value[node] = float(yy.mean())
            depth_seen = max(depth_seen, depth)
            if depth >= max_depth or yy.min() == yy.max() or len(idx) < 2 * min_leaf:
                continue
            split = _best_split(X[idx], yy, rng, k, min_leaf)
            if split is None:
                continue
            f, t = split
            feature[node], threshold[node] = f, t
            mask = X[idx, f] <= t
            left[node], right[node] = len(feature), len(feature) + 1
            for child_rows in (idx[mask], idx[~mask]):
                child = len(feature)
                feature.append(-1), threshold.append(0.0), left.append(child), right.append(child)
                value.append(0.0)
                stack.append((child_rows, depth + 1, child))
    return Forest(np.array(feature), np.array(threshold), np.array(left), np.array(right), np.array(value),
                  np.array(roots), depth=depth_seen, n_features=X.shape[1])
