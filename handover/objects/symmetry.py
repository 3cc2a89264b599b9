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

from handover.objects.primitives import pose

# Turns tried: half turns about x and y; quarter turns about z (the resting axis).
_CANDIDATE_TURNS = ((0, 180.0), (1, 180.0), (2, 90.0), (2, 180.0), (2, 270.0))
SURFACE_TOLERANCE_M = 0.0015  # the turned surface lies this close to the original (99th percentile)
COM_TOLERANCE_M = 0.002
USAGE_AGREEMENT = 0.99  # share of turned points whose usage label matches where they land
_SURFACE_SAMPLES = 80000
_QUERY_SAMPLES = 1500


def _turn(axis: int, degrees: float, centre: np.ndarray) -> np.ndarray:
    """The turn by ``degrees`` about the frame's ``axis`` through ``centre`` (4x4)."""
    X = pose(rpy=np.radians(degrees) * np.eye(3)[axis])
    X[:3, 3] = centre - X[:3, :3] @ centre
    return X


@functools.lru_cache(maxsize=None)
def object_symmetries(object_model) -> tuple[np.ndarray, ...]:
    """The object's symmetries (4x4 transforms in its frame O, the identity left out),
    found once per object."""
    # A dense sample of the surface to land on; a sparser labelled one to turn.
    surface = cKDTree(object_model.sample_surface_points(_SURFACE_SAMPLES, 0)[0])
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

