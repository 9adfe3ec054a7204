"""Sphere pictures: the orthographic view centred on the drawn points, and the morph figures on it."""

import numpy as np

from hyperbary.morph import enclosing_cage, morph_curves
from hyperbary.plot import morph_strip_figure
from hyperbary.plot.base import SphereView


def test_the_view_is_orthographic_about_the_mean_direction(rng):
    X = rng.normal(size=(50, 3)) + [0.0, 0.0, 4.0]
    X /= np.linalg.norm(X, axis=1, keepdims=True)
    view = SphereView(X)
    m = X.sum(axis=0) / np.linalg.norm(X.sum(axis=0))
    np.testing.assert_allclose(view.centre, m, atol=1e-15)
    uv = view(X)
    np.testing.assert_allclose((uv ** 2).sum(axis=1), 1.0 - (X @ m) ** 2, atol=1e-14)   # distance to the axis
    edges = view.edges(X[:3], n=9)
    assert edges.shape == (27, 2)
    np.testing.assert_allclose(edges[::9], uv[:3], atol=1e-15)


def test_sphere_morph_strip_draws_every_frame():
    t = np.linspace(0.0, 1.0, 3)
    c0 = np.c_[0.3 * np.cos(np.arange(30) / 30 * 2 * np.pi), 0.2 * np.sin(np.arange(30) / 30 * 2 * np.pi),
               np.ones(30)]
    c0 /= np.linalg.norm(c0, axis=1, keepdims=True)
    c1 = c0[:, [1, 0, 2]][::-1]
    cage = enclosing_cage([c0, c1], model="sphere")
    F = morph_curves(c0, c1, cage, t, model="sphere", method="intrinsic")
    fig = morph_strip_figure({"intrinsic": (F, np.zeros(3, bool))}, cage, t, model="sphere")
    assert len(fig.axes) == 3
    # each axes holds the horizon, the cage and the frame, the frame as drawn being the view of F
    view = SphereView(cage, F)
    for k, ax in enumerate(fig.axes):
        drawn = ax.lines[-1].get_xydata()
        np.testing.assert_allclose(drawn[:-1], view(F[k]), atol=1e-15)
