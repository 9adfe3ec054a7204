"""Hyperbolic uniformization of triangle meshes (surfaces of Euler characteristic < 0)."""
