"""The rigid symmetries of a catalogue object: turns about its frame's axes, through the
centre of its bounding box, that map its surface, its usage region and its centre of
mass onto themselves (a can about its axis, a screwdriver half a turn about its shaft).

A receiving hand imagined around the object holds it the same way after such a turn, so
the handover may present the object turned by one: the grasp that picked it from the
table then meets the hand from another side (``handover_grasp.select_over_imagined_hands``).
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.spatial import cKDTree

# Turns tried: half turns about x and y; quarter turns about z (the resting axis).
_CANDIDATE_TURNS = ((0, 180.0), (1, 180.0), (2, 90.0), (2, 180.0), (2, 270.0))
SURFACE_TOLERANCE_M = 0.0015  # the turned surface lies this close to the original (99th percentile)
COM_TOLERANCE_M = 0.002
USAGE_AGREEMENT = 0.99  # share of turned points whose usage label matches where they land
_SURFACE_SAMPLES = 80000
_QUERY_SAMPLES = 1500


def _turn(axis: int, degrees: float, centre: np.ndarray) -> np.ndarray:
    a = np.radians(degrees)
    c, s = np.cos(a), np.sin(a)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = centre - R @ centre
    return X


def _surface_points(mesh, count: int) -> np.ndarray:
    """``count`` points uniformly (area-weighted) on a mesh's surface, seeded."""
    rng = np.random.default_rng(0)
    triangles = np.asarray(mesh.triangles, float)
    face = rng.choice(len(triangles), size=count, p=mesh.area_faces / mesh.area_faces.sum())
    r1, r2 = np.sqrt(rng.random(count))[:, None], rng.random(count)[:, None]
    t = triangles[face]
    return (1.0 - r1) * t[:, 0] + r1 * (1.0 - r2) * t[:, 1] + r1 * r2 * t[:, 2]


@functools.lru_cache(maxsize=None)
def _symmetries(object_model) -> tuple[np.ndarray, ...]:
    # A dense sample of the surface to land on; a sparser labelled one to turn.
    surface = cKDTree(_surface_points(object_model.mesh, _SURFACE_SAMPLES))
    cloud = object_model.sample_point_cloud(_QUERY_SAMPLES, 0)
    points, usage = cloud.points_O_m, np.asarray(cloud.usage_mask, bool)
    centre = np.asarray(object_model.mesh.bounds, float).mean(axis=0)
    com = np.asarray(object_model.com_O_m, float)
    found = []
    for axis, degrees in _CANDIDATE_TURNS:
        X = _turn(axis, degrees, centre)
        turned = points @ X[:3, :3].T + X[:3, 3]
        d, _ = surface.query(turned)
        if (np.quantile(d, 0.99) <= SURFACE_TOLERANCE_M
                and np.linalg.norm(X[:3, :3] @ com + X[:3, 3] - com) <= COM_TOLERANCE_M
                and np.mean(object_model.part_usage[object_model.part_labels(turned)] == usage) >= USAGE_AGREEMENT):
            X.setflags(write=False)
            found.append(X)
    return tuple(found)


def object_symmetries(object_model) -> tuple[np.ndarray, ...]:
    """The object's symmetries (4x4 transforms in its frame O, the identity left out),
    found once per object."""
    return _symmetries(object_model)
