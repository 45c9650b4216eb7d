"""Wavefront OBJ meshes: the vertices of an object's or environment element's mesh."""

from __future__ import annotations

import numpy as np

from motiondb.errors import InputError


def read_obj_vertices(path: str) -> np.ndarray:
    """Vertices (k, 3) of a Wavefront OBJ mesh (``v x y z`` lines, metres)."""
    vertices = []
    with open(path) as handle:
        for number, line in enumerate(handle, 1):
            if line.startswith("v "):
                try:
                    vertices.append([float(t) for t in line.split()[1:4]])
                except ValueError:
                    raise InputError(path, f"line {number}: bad vertex {line.strip()!r}") from None
    if len(vertices) < 2:
        raise InputError(path, "mesh has fewer than 2 vertices")
    return np.array(vertices)
