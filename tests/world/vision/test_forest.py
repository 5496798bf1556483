import numpy as np
import pytest

from kerberos.world.vision.forest import Forest, fit_forest


def test_a_pure_split_is_learnt_exactly():
    X = np.array([[0.0, 5.0], [1.0, 5.0], [2.0, 5.0], [10.0, 5.0], [11.0, 5.0], [12.0, 5.0]])
    y = np.array([0, 0, 0, 1, 1, 1])
    f = fit_forest(X, y, n_trees=20, min_leaf=1, seed=3)
    assert f.n_features == 2 and (f.feature != 1).all()  # the constant feature is never used
    lo, hi = f.predict_proba(np.array([[-5.0, 0.0], [20.0, 0.0]]))
    assert lo < 0.1 and hi > 0.9  # a bootstrap sample of six rows may hold only one class
    assert f.predict_proba(np.zeros((0, 2))).shape == (0,)


def test_learns_a_nonlinear_rule_and_is_deterministic():
    rng = np.random.default_rng(1)
    X = rng.normal(size=(1500, 4))
    y = (X[:, 0] ** 2 + X[:, 1] ** 2 < 1.0)  # a disc: no single threshold separates it
    f = fit_forest(X[:1000], y[:1000], n_trees=40, seed=7)
    p = f.predict_proba(X[1000:])
    assert np.mean((p >= 0.5) == y[1000:]) > 0.9
    assert np.array_equal(p, fit_forest(X[:1000], y[:1000], n_trees=40, seed=7).predict_proba(X[1000:]))
    assert 0.0 <= p.min() and p.max() <= 1.0


def test_round_trip_and_validation():
    rng = np.random.default_rng(2)
    X, y = rng.normal(size=(100, 3)), rng.random(100) > 0.5
    f = fit_forest(X, y, n_trees=3, seed=0)
    g = Forest.from_arrays(f.to_arrays())
    assert np.array_equal(g.predict_proba(X), f.predict_proba(X)) and g.depth == f.depth
    a = f.to_arrays()
    a["left"] = a["left"] + 10_000
    with pytest.raises(ValueError, match="out of range"):
        Forest.from_arrays(a)
    with pytest.raises(ValueError):
        fit_forest(X, y[:5])
