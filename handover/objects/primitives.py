"""Convex primitive parts of the catalogue objects.

Every primitive has a pose ``X_OP`` (4x4, the primitive frame P in the object frame
O), a triangle mesh (``mesh()``, in O), an analytic signed distance function
(``signed_distance(points_O)``, vectorised, metres, negative inside), its axis-aligned
bounds in O and its SDFormat geometry element. The conventions match SDFormat and
Drake: cylinders and capsules are along P's z axis and ``length`` is the length of the
cylindrical part (a capsule's total length is ``length + 2 radius``); a box's ``size``
is its full extent along P's x, y, z.

Mesh tessellation adapts to size (segments of about 4 mm, 12 to 32 around a circle) so
the catalogue stays small; it is a deterministic function of the parameters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

__all__ = [
    "Primitive",
    "Box",
    "Cylinder",
    "Capsule",
    "Sphere",
    "Ellipsoid",
    "primitive_from_dict",
    "pose",
    "pose_to_xyz_rpy",
]


def pose(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0), R=None) -> np.ndarray:
    """A 4x4 pose from a translation and roll-pitch-yaw (SDFormat/Drake convention,
    R = Rz(yaw) Ry(pitch) Rx(roll)) or an explicit rotation matrix ``R``."""
    X = np.eye(4)
    if R is None:
        X[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
    else:
        X[:3, :3] = np.asarray(R, dtype=float)
    X[:3, 3] = np.asarray(xyz, dtype=float)
    return X


def pose_to_xyz_rpy(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`pose`: translation and roll-pitch-yaw of a 4x4 pose."""
    X = np.asarray(X, dtype=float)
    if np.allclose(X[:3, :3], np.eye(3), atol=1e-12):
        rpy = np.zeros(3)
    else:
        rpy = Rotation.from_matrix(X[:3, :3]).as_euler("xyz")
    return X[:3, 3].copy(), rpy


# Below this a number in the generated files is rounding noise (a centre of mass 1e-18 m
# off the axis, an angle of 2e-16 rad) that another numpy release computes differently:
# it is written as 0, so the files do not depend on the release.
ROUNDING_NOISE = 1e-12


def _fmt(x: float) -> str:
    if abs(float(x)) < ROUNDING_NOISE:
        return "0"
    s = f"{float(x):.9g}"
    return "0" if s in ("-0", "0") else s


def _fmt_vec(v) -> str:
    return " ".join(_fmt(x) for x in v)


def _sections(radius: float) -> int:
    """Segments around a circle of this radius: chords of about 4 mm, 12..32.

    A multiple of 4, so a cylinder or capsule lying along a horizontal axis has a line
    of vertices exactly at its lowest (and highest) generatrix."""
    n = int(math.ceil(2.0 * math.pi * radius / 0.004 / 4.0)) * 4
    return max(12, min(32, n))


def _to_local(X_OP: np.ndarray, points_O) -> np.ndarray:
    p = np.asarray(points_O, dtype=float).reshape(-1, 3)
    R = X_OP[:3, :3]
    return (p - X_OP[:3, 3]) @ R  # = R^T (p - t) row-wise


def _as_pose(X) -> np.ndarray:
    X = np.array(X, dtype=float).reshape(4, 4)
    X.setflags(write=False)
    return X


@dataclass(frozen=True, eq=False)
class Primitive:
    """Base class; subclasses define ``X_OP`` and their size parameters."""

    type_name = "primitive"

    # --- to be provided by subclasses -------------------------------------------------
    def _local_sdf(self, q: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _local_mesh(self) -> trimesh.Trimesh:  # pragma: no cover - abstract
        raise NotImplementedError

    def _local_support(self, d: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        """Support function h(d) = max_{q in P} d.q for unit directions d (K,3) in P."""
        raise NotImplementedError

    def params(self) -> dict:  # pragma: no cover - abstract
        raise NotImplementedError

    def sdf_geometry(self) -> str:  # pragma: no cover - abstract
        raise NotImplementedError

    # --- shared -----------------------------------------------------------------------
    def signed_distance(self, points_O) -> np.ndarray:
        """Signed distance (m) of points in O to this primitive; negative inside."""
        return self._local_sdf(_to_local(self.X_OP, points_O))

    def mesh(self) -> trimesh.Trimesh:
        """Watertight triangle mesh of the primitive, in O."""
        m = self._local_mesh()
        m.apply_transform(self.X_OP)
        return m

    def bounds_O(self) -> np.ndarray:
        """Exact axis-aligned bounds (2,3) of the primitive in O."""
        R = self.X_OP[:3, :3]
        dirs = np.vstack([np.eye(3), -np.eye(3)])  # in O
        h = self._local_support(dirs @ R)  # directions expressed in P
        t = self.X_OP[:3, 3]
        return np.vstack([t - h[3:], t + h[:3]])

    def translated(self, offset_O) -> "Primitive":
        X = np.array(self.X_OP)
        X[:3, 3] += np.asarray(offset_O, dtype=float)
        return type(self)(**{**self._fields(), "X_OP": X})

    def _fields(self) -> dict:
        raise NotImplementedError  # pragma: no cover

    def to_dict(self) -> dict:
        return {"type": self.type_name, **self.params(), "X_OP": [[float(v) for v in row] for row in self.X_OP]}

    def sdf_pose(self) -> str:
        xyz, rpy = pose_to_xyz_rpy(self.X_OP)
        return f"{_fmt_vec(xyz)} {_fmt_vec(rpy)}"


@dataclass(frozen=True, eq=False)
class Box(Primitive):
    """Box with full extents ``size`` (m) along P's x, y, z, centred at P."""

    size: tuple[float, float, float]
    X_OP: np.ndarray = field(default_factory=lambda: np.eye(4))
    type_name = "box"

    def __post_init__(self):
        object.__setattr__(self, "size", tuple(float(s) for s in self.size))
        object.__setattr__(self, "X_OP", _as_pose(self.X_OP))
        if min(self.size) <= 0:
            raise ValueError(f"Box size must be positive, got {self.size}")

    def _fields(self):
        return {"size": self.size}

    def params(self):
        return {"size_m": list(self.size)}

    def _local_sdf(self, q):
        d = np.abs(q) - 0.5 * np.asarray(self.size)
        outside = np.linalg.norm(np.maximum(d, 0.0), axis=1)
        inside = np.minimum(d.max(axis=1), 0.0)
        return outside + inside

    def _local_mesh(self):
        return trimesh.creation.box(extents=self.size)

    def _local_support(self, d):
        return np.abs(d) @ (0.5 * np.asarray(self.size))

    def sdf_geometry(self):
        return f"<box><size>{_fmt_vec(self.size)}</size></box>"


@dataclass(frozen=True, eq=False)
class Cylinder(Primitive):
    """Cylinder of ``radius`` and ``length`` along P's z axis, centred at P."""

    radius: float
    length: float
    X_OP: np.ndarray = field(default_factory=lambda: np.eye(4))
    type_name = "cylinder"

    def __post_init__(self):
        object.__setattr__(self, "radius", float(self.radius))
        object.__setattr__(self, "length", float(self.length))
        object.__setattr__(self, "X_OP", _as_pose(self.X_OP))
        if self.radius <= 0 or self.length <= 0:
            raise ValueError("Cylinder radius and length must be positive")

    def _fields(self):
        return {"radius": self.radius, "length": self.length}

    def params(self):
        return {"radius_m": self.radius, "length_m": self.length}

    def _local_sdf(self, q):
        d = np.stack([np.hypot(q[:, 0], q[:, 1]) - self.radius, np.abs(q[:, 2]) - 0.5 * self.length], axis=1)
        return np.minimum(d.max(axis=1), 0.0) + np.linalg.norm(np.maximum(d, 0.0), axis=1)

    def _local_mesh(self):
        return trimesh.creation.cylinder(radius=self.radius, height=self.length, sections=_sections(self.radius))

    def _local_support(self, d):
        return self.radius * np.hypot(d[:, 0], d[:, 1]) + 0.5 * self.length * np.abs(d[:, 2])

    def sdf_geometry(self):
        return f"<cylinder><radius>{_fmt(self.radius)}</radius><length>{_fmt(self.length)}</length></cylinder>"


@dataclass(frozen=True, eq=False)
class Capsule(Primitive):
    """Capsule: a cylinder of ``radius`` and ``length`` along P's z axis capped by two
    hemispheres (total length ``length + 2 radius``), centred at P."""

    radius: float
    length: float
    X_OP: np.ndarray = field(default_factory=lambda: np.eye(4))
    type_name = "capsule"

    def __post_init__(self):
        object.__setattr__(self, "radius", float(self.radius))
        object.__setattr__(self, "length", float(self.length))
        object.__setattr__(self, "X_OP", _as_pose(self.X_OP))
        if self.radius <= 0 or self.length < 0:
            raise ValueError("Capsule radius must be positive and length non-negative")

    def _fields(self):
        return {"radius": self.radius, "length": self.length}

    def params(self):
        return {"radius_m": self.radius, "length_m": self.length}

    def _local_sdf(self, q):
        z = np.clip(q[:, 2], -0.5 * self.length, 0.5 * self.length)
        return np.sqrt(q[:, 0] ** 2 + q[:, 1] ** 2 + (q[:, 2] - z) ** 2) - self.radius

    def _local_mesh(self):
        n = _sections(self.radius)
        return trimesh.creation.capsule(height=self.length, radius=self.radius, count=[n // 2, n])

    def _local_support(self, d):
        return self.radius + 0.5 * self.length * np.abs(d[:, 2])

    def sdf_geometry(self):
        return f"<capsule><radius>{_fmt(self.radius)}</radius><length>{_fmt(self.length)}</length></capsule>"


@dataclass(frozen=True, eq=False)
class Sphere(Primitive):
    """Sphere of ``radius`` centred at P."""

    radius: float
    X_OP: np.ndarray = field(default_factory=lambda: np.eye(4))
    type_name = "sphere"

    def __post_init__(self):
        object.__setattr__(self, "radius", float(self.radius))
        object.__setattr__(self, "X_OP", _as_pose(self.X_OP))
        if self.radius <= 0:
            raise ValueError("Sphere radius must be positive")

    def _fields(self):
        return {"radius": self.radius}

    def params(self):
        return {"radius_m": self.radius}

    def _local_sdf(self, q):
        return np.linalg.norm(q, axis=1) - self.radius

    def _local_mesh(self):
        n = _sections(self.radius)
        return trimesh.creation.uv_sphere(radius=self.radius, count=[n // 2 + 1, n // 2])

    def _local_support(self, d):
        return np.full(len(d), self.radius)

    def sdf_geometry(self):
        return f"<sphere><radius>{_fmt(self.radius)}</radius></sphere>"


@dataclass(frozen=True, eq=False)
class Ellipsoid(Primitive):
    """Ellipsoid with semi-axes ``radii`` along P's x, y, z, centred at P.

    Its signed distance is the true Euclidean distance to the closest surface point
    (negative inside), found by Newton's method on the closest-point equation
    sum_i (r_i q_i / (t + r_i^2))^2 = 1 (Eberly), which converges monotonically from
    the start points used here.
    """

    radii: tuple[float, float, float]
    X_OP: np.ndarray = field(default_factory=lambda: np.eye(4))
    type_name = "ellipsoid"

    def __post_init__(self):
        object.__setattr__(self, "radii", tuple(float(r) for r in self.radii))
        object.__setattr__(self, "X_OP", _as_pose(self.X_OP))
        if min(self.radii) <= 0:
            raise ValueError(f"Ellipsoid radii must be positive, got {self.radii}")

    def _fields(self):
        return {"radii": self.radii}

    def params(self):
        return {"radii_m": list(self.radii)}

    def _local_sdf(self, q):
        r = np.asarray(self.radii)
        r2 = r * r
        y = np.maximum(np.abs(q), 1e-12)  # by symmetry; off the axes (limit is continuous)
        inside = np.sum((y / r) ** 2, axis=1) < 1.0
        # start left of the root of the convex, decreasing F(t): Newton then never overshoots
        ry = r * y
        t = np.where(inside, np.max(-r2 + ry, axis=1), 0.0)
        for _ in range(60):
            a = ry / (t[:, None] + r2)
            F = np.sum(a * a, axis=1) - 1.0
            dF = -2.0 * np.sum(a * a / (t[:, None] + r2), axis=1)
            step = F / dF
            t = t - step
            if np.all(np.abs(step) <= 1e-14 * (np.abs(t) + r2.min())):
                break
        x = r2 * y / (t[:, None] + r2)
        d = np.linalg.norm(x - y, axis=1)
        return np.where(inside, -d, d)

    def _local_mesh(self):
        n = _sections(max(self.radii))
        m = trimesh.creation.uv_sphere(radius=1.0, count=[n // 2 + 1, n // 2])
        m.apply_transform(np.diag([*self.radii, 1.0]))
        return m

    def _local_support(self, d):
        return np.linalg.norm(d * np.asarray(self.radii), axis=1)

    def sdf_geometry(self):
        return f"<ellipsoid><radii>{_fmt_vec(self.radii)}</radii></ellipsoid>"


_TYPES = {cls.type_name: cls for cls in (Box, Cylinder, Capsule, Sphere, Ellipsoid)}


def primitive_from_dict(d: dict) -> Primitive:
    """Rebuild a primitive from :meth:`Primitive.to_dict` output (the metadata JSON)."""
    t = d["type"]
    X = np.asarray(d["X_OP"], dtype=float)
    if t == "box":
        return Box(size=d["size_m"], X_OP=X)
    if t == "cylinder":
        return Cylinder(radius=d["radius_m"], length=d["length_m"], X_OP=X)
    if t == "capsule":
        return Capsule(radius=d["radius_m"], length=d["length_m"], X_OP=X)
    if t == "sphere":
        return Sphere(radius=d["radius_m"], X_OP=X)
    if t == "ellipsoid":
        return Ellipsoid(radii=d["radii_m"], X_OP=X)
    raise ValueError(f"unknown primitive type {t!r}; valid types: {', '.join(sorted(_TYPES))}")
