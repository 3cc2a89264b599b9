"""One OBJ writer for every mesh the project generates: vertices, one normal per face
(flat shading; Drake's renderer requires normals in an OBJ), faces. Deterministic text,
so generated files can be compared byte for byte."""

from __future__ import annotations

import numpy as np


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    v = np.asarray(vertices, float)
    f = np.asarray(faces)
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.where(length > 0, n / np.maximum(length, 1e-300), np.array([0.0, 0.0, 1.0]))


def obj_text(vertices: np.ndarray, faces: np.ndarray, header: list[str] = (), vertex_digits: int = 6) -> str:
    lines = [f"# {h}" if not h.startswith(("#", "o ")) else h for h in header]
    lines += [f"v {x:.{vertex_digits}f} {y:.{vertex_digits}f} {z:.{vertex_digits}f}" for x, y, z in np.asarray(vertices, float).tolist()]
    lines += [f"vn {x:.5f} {y:.5f} {z:.5f}" for x, y, z in face_normals(vertices, faces).tolist()]
    lines += [f"f {a + 1}//{k + 1} {b + 1}//{k + 1} {c + 1}//{k + 1}" for k, (a, b, c) in enumerate(np.asarray(faces).tolist())]
    return "\n".join(lines) + "\n"
