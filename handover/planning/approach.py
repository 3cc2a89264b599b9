"""Which way the object goes into the receiving hand.

The final approach is a straight line that ends with the object where the imagined hand
holds it. Backing off only along the gripper's own axis can bring the object in through
the receiver's fingers (a cup's handle swept up through a curled index finger and stopped
the approach 12 cm short of the palm). So candidate lines are scored by the object's
clearance to the hand along them, and the one that comes in most nearly along the palm's
normal (a person holds the palm out for the object to be put into), with the shortest
stretch past the fingers, is tried first.

Plain numpy and scipy: the object's surface points move by pure translation along a
straight TCP line with a fixed orientation, so the sweep is cheap to check exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class ApproachOption:
    """Where the final approach starts: ``distance_m`` back along ``direction_W`` (unit,
    from the handover pose out to the pre-handover pose)."""

    direction_W: np.ndarray
    distance_m: float
    contact_run_m: float  # how far out from the handover pose the object is still near the hand
    preference: float  # higher first: along the palm's normal, then the gripper's axis


def hemisphere_directions(axis: np.ndarray, count: int) -> np.ndarray:
    """``count`` unit vectors spread evenly (a Fibonacci lattice) over the hemisphere
    around ``axis``, the axis itself first."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.arange(count) + 0.5
    z = 1.0 - k / count  # cos of the polar angle, from 1 down to 0
    phi = np.pi * (3.0 - np.sqrt(5.0)) * k
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    local = np.column_stack([r * np.cos(phi), r * np.sin(phi), z])
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    return np.vstack([axis, local @ np.vstack([e1, e2, axis])])


def sweep_clearance(hand_tree: cKDTree, object_points_W: np.ndarray, direction_W: np.ndarray, offsets_m: np.ndarray,
                    up_to_m: float = np.inf, start_distance_m: np.ndarray | None = None) -> np.ndarray:
    """The object's distance to the hand points (m) with the object moved out by each
    offset (>= 0) along ``direction_W``; distances beyond ``up_to_m`` come back as inf (the
    search stops there, which is what makes it cheap). ``start_distance_m`` (M,), when
    known: each object point's distance to the hand at offset 0 (inf where farther than
    its own search went). A point moved by s is at least that less s from the hand, so
    the points that cannot come within ``up_to_m`` are not searched (the same answer,
    sooner)."""
    offsets_m = np.asarray(offsets_m, float)
    u = np.asarray(direction_W, float)
    if start_distance_m is None:
        moved = object_points_W[None, :, :] + offsets_m[:, None, None] * u[None, None, :]
        dist, _ = hand_tree.query(moved.reshape(-1, 3), distance_upper_bound=up_to_m)
        return dist.reshape(len(offsets_m), -1).min(axis=1)
    out = np.full(len(offsets_m), np.inf)
    for k, s in enumerate(offsets_m):
        points = object_points_W[start_distance_m - s <= up_to_m]
        if len(points):
            out[k] = hand_tree.query(points + s * u, distance_upper_bound=up_to_m)[0].min()
    return out


class _LazySweep:
    """``sweep_clearance`` along one line, computed at an offset only when asked for."""

    def __init__(self, tree, points_W, direction_W, offsets_m, up_to_m, start_distance_m):
        self._tree, self._points, self._u = tree, points_W, direction_W
        self._offsets, self._up_to, self._start = offsets_m, up_to_m, start_distance_m
        self._known: dict[int, float] = {}

    def at(self, k: int) -> float:
        if k not in self._known:
            self._known[k] = float(sweep_clearance(self._tree, self._points, self._u, self._offsets[k:k + 1], self._up_to,
                                                   self._start)[0])
        return self._known[k]

    def last_below(self, top: int, threshold_m: float) -> float:
        """The largest offset, of those up to index ``top``, where the clearance is under
        ``threshold_m`` (0 when none is). The clearance changes by at most the change in
        offset (the object moves rigidly), so an offset with clearance c vouches for its
        neighbours within c - threshold: they are not searched. ``threshold_m`` must lie
        under the sweep's ``up_to_m`` (an inf there only says "at least up_to")."""
        k = top
        while k >= 0:
            c = min(self.at(k), self._up_to)  # inf: farther than up_to
            if c < threshold_m:
                return float(self._offsets[k])
            j = k - 1
            while j >= 0 and self._offsets[k] - self._offsets[j] < c - threshold_m - 1e-12:  # (rounding's slack)
                j -= 1
            k = j
        return 0.0


def capsule_clearance(points_W: np.ndarray, capsule_W) -> np.ndarray:
    """The distance (m) from each set of points (..., M, 3) to a capsule (end A, end B,
    radius), the minimum over the last set axis; negative inside it."""
    a, b, radius = np.asarray(capsule_W[0], float), np.asarray(capsule_W[1], float), float(capsule_W[2])
    ab = b - a
    t = np.clip(((points_W - a) @ ab) / float(ab @ ab), 0.0, 1.0)
    return (np.linalg.norm(points_W - (a + t[..., None] * ab), axis=-1) - radius).min(axis=-1)


def rank_approaches(
    object_points_W: np.ndarray,
    hand_points_W: np.ndarray,
    palm_normal_W: np.ndarray,
    gripper_back_W: np.ndarray,
    *,
    distances_m: tuple[float, ...] = (0.08, 0.12, 0.16),
    max_contact_m: float = 0.05,
    long_contact_m: float = 0.10,
    path_clearance_m: float = 0.008,
    start_clearance_m: float = 0.02,
    directions: int = 48,
    step_m: float = 0.005,
    forearm_W=None,
    forearm_clearance_m: float = 0.01,
) -> list[ApproachOption]:
    """The approach lines, best first, for the object (its surface points at the handover
    pose, world) against the hand points. Along each line the object's *contact run* is how
    far out from the handover pose it stays within ``path_clearance_m`` of the hand (the
    stretch over which it slides past the fingers into the grasp); lines with a run over
    ``max_contact_m`` are dropped (or, where no line runs that short, as into a hand
    cupped deep round a bowl, those with a run up to ``long_contact_m`` along which the
    object comes no closer to the hand than at the handover pose, less a millimetre, and
    never into it, are kept), the rest ranked by the palm's normal, the gripper's own
    axis backwards (``gripper_back_W``, the classic back-off, always a candidate) and a short
    run. Each starts at the shortest of ``distances_m`` that is ``start_clearance_m`` clear.
    ``forearm_W`` (end A, end B, radius), when known: the object keeps
    ``forearm_clearance_m`` off the receiver's forearm all along the line (it goes into the
    hand, never over the arm). Empty when every line runs the object a long way through
    the hand, or into the forearm."""
    object_points_W = np.asarray(object_points_W, float)
    if object_points_W.ndim != 2 or object_points_W.shape[1] != 3 or not len(object_points_W):
        raise ValueError(f"object_points_W must be a non-empty (M, 3) array of points, got shape {object_points_W.shape}")
    tree = cKDTree(np.asarray(hand_points_W, float))
    palm = np.asarray(palm_normal_W, float) / np.linalg.norm(palm_normal_W)
    back = np.asarray(gripper_back_W, float) / np.linalg.norm(gripper_back_W)
    candidates = np.vstack([hemisphere_directions(palm, directions), back])
    offsets = np.arange(0.0, max(distances_m) + 1e-9, step_m)
    up_to = max(start_clearance_m, path_clearance_m) + 1e-3
    # Each object point's distance to the hand where it lies, to leave out of each search
    # the points that cannot come near the hand (``sweep_clearance``).
    start_distance, _ = tree.query(object_points_W, distance_upper_bound=offsets[-1] + up_to)
    options, long_runs = [], []
    for u in candidates:
        clearance = _LazySweep(tree, object_points_W, u, offsets, up_to, start_distance)
        for distance in sorted(distances_m):
            on_path = offsets[offsets <= distance + 1e-9]
            top = len(on_path) - 1
            if clearance.at(top) < start_clearance_m:
                continue
            run = clearance.last_below(top, path_clearance_m)
            # A longer run past the fingers only where the object comes no more than a
            # millimetre closer to the hand than it is where it is handed over, and never
            # into it: it slides in past them, untouched.
            short = run <= max_contact_m
            passes = short or (run <= long_contact_m and min(clearance.at(k) for k in range(1, top + 1)) >=
                               max(min(clearance.at(0), path_clearance_m) - 0.001, 0.0))
            if passes and (forearm_W is None or capsule_clearance(
                    object_points_W[None] + on_path[:, None, None] * u, forearm_W).min() >= forearm_clearance_m):
                preference = float(u @ palm + 0.25 * (u @ back) - run / max_contact_m)
                (options if short else long_runs).append(ApproachOption(u, float(distance), run, preference))
            break
    return sorted(options or long_runs, key=lambda o: -o.preference)
