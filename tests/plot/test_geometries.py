"""Pictures of the spherical and the flat uniformization: real pictures with both checker colours."""

import numpy as np
from matplotlib.colors import to_rgb

from hyperbary.plot.geometries import (COLOURS, latlong_checker, lattice_checker, sphere_checkerboard_figure,
                                       torus_checkerboard_figure, torus_lattice_figure)
from hyperbary.surface.examples import sphere
from hyperbary.surface.flat import torus_of_revolution, uniformize_torus
from hyperbary.surface.spherical import uniformize_sphere


def _fractions(fig):
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(float) / 255
    out = []
    for c in COLOURS:
        rgb = np.array(to_rgb(c))
        # shaded copies of the colour: the same hue direction, any brightness
        v = img.reshape(-1, 3)
        s = (v @ rgb) / np.maximum(np.linalg.norm(v, axis=1) * np.linalg.norm(rgb), 1e-9)
        out.append(float(((s > 0.995) & (v.sum(axis=1) > 0.3)).mean()))
    return out


def test_sphere_picture_has_both_checker_colours():
    V, F = sphere(200)
    fig = sphere_checkerboard_figure(V * [1, 1.5, 0.7], uniformize_sphere(V * [1, 1.5, 0.7], F), level=2)
    a, b = _fractions(fig)
    assert a > 0.05 and b > 0.05


def test_torus_pictures_have_both_checker_colours():
    V, F = torus_of_revolution(24, 10)
    T = uniformize_torus(V, F)
    for fig in (torus_lattice_figure(T, copies=1), torus_checkerboard_figure(V, F, T, level=2)):
        a, b = _fractions(fig)
        assert a > 0.05 and b > 0.05


def test_checkers():
    # a cell step in latitude or longitude flips the parity
    p = np.array([[1.0, 0.0, 0.0]])
    q = np.array([[np.cos(0.3), np.sin(0.3), 0.0]])        # one 15-degree cell east (n_lon = 24)
    assert latlong_checker(p)[0] != latlong_checker(q)[0]
    L = np.array([[1.0, 0.0], [0.3, 2.0]])
    assert lattice_checker(np.array([[0.05, 0.05]]), L, 4)[0] == lattice_checker(np.array([[0.05, 0.05]]) + L[1], L, 4)[0]
