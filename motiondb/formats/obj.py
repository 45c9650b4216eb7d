"""Wavefront OBJ meshes: the vertices and faces of an object's or environment element's mesh,
and the boxes of its connected parts (the support surfaces of the motion analysis)."""

from __future__ import annotations

import numpy as np

from motiondb.errors import InputError


def read_obj(path: str) -> tuple[np.ndarray, list[list[int]]]:
    """Vertices (k, 3) (``v x y z`` lines, metres) and faces (``f`` lines: 0-based vertex
    indices; ``i/t/n`` and negative indices as in the format) of a Wavefront OBJ mesh."""
    vertices: list[list[float]] = []
    faces: list[list[int]] = []
    with open(path) as handle:
        for number, line in enumerate(handle, 1):
            if line.startswith("v "):
                try:
                    vertices.append([float(t) for t in line.split()[1:4]])
                except ValueError:
                    raise InputError(path, f"line {number}: bad vertex {line.strip()!r}") from None
            elif line.startswith("f "):
                try:
                    face = [int(t.split("/")[0]) for t in line.split()[1:]]
                except ValueError:
                    raise InputError(path, f"line {number}: bad face {line.strip()!r}") from None
                face = [i - 1 if i > 0 else len(vertices) + i for i in face]
                if len(face) < 3 or not all(0 <= i < len(vertices) for i in face):
                    raise InputError(path, f"line {number}: expected a face of at least 3 "
                                           f"vertices defined above, found {line.strip()!r}")
                faces.append(face)
    if len(vertices) < 2:
        raise InputError(path, "mesh has fewer than 2 vertices")
    return np.array(vertices), faces


def part_bounds(vertices: np.ndarray,
                faces: list[list[int]]) -> list[tuple[tuple[float, ...], tuple[float, ...]]]:
    """Bounds (low, high corner) of each connected part of a mesh (faces sharing vertices),
    largest first; a mesh without faces is one part of all its vertices. The steps of a
    staircase made of one box per step are its parts."""
    parent = list(range(len(vertices)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for face in faces:
        for other in face[1:]:
            parent[root(other)] = root(face[0])
    used = sorted({i for face in faces for i in face}) or list(range(len(vertices)))
    parts: dict[int, list[int]] = {}
    for i in used:
        parts.setdefault(root(i), []).append(i)
    bounds = [(tuple(vertices[m].min(axis=0).tolist()), tuple(vertices[m].max(axis=0).tolist()))
              for m in parts.values()]
    return sorted(bounds, key=lambda b: (-float(np.prod(np.subtract(b[1], b[0]))), b))
