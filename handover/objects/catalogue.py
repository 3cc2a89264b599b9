"""Load the generated object models (``models/objects/<id>/``) as :class:`ObjectModel`.

The model files are written by ``python -m handover.objects.generate``; they are found
at ``<repo>/models/objects`` or, when the environment variable ``HANDOVER_MODELS_DIR``
is set, at ``$HANDOVER_MODELS_DIR/objects`` (``HANDOVER_MODELS_DIR`` names the models
folder, the one holding ``objects/``; a folder that directly holds the ``<id>/``
folders is accepted as well).
"""

from __future__ import annotations

import functools
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from handover.objects.designs import OBJECT_IDS, S0_IDS, S1_IDS
from handover.objects.primitives import Primitive, primitive_from_dict
from handover.types import ObjectPointCloud

__all__ = [
    "OBJECT_IDS",
    "S0_IDS",
    "S1_IDS",
    "ObjectPart",
    "ObjectModel",
    "UnknownObjectError",
    "load_object",
    "models_dir",
    "objects_dir",
]

MODELS_DIR_ENV = "HANDOVER_MODELS_DIR"


class UnknownObjectError(ValueError):
    """An object id that is not in the catalogue."""

    def __init__(self, object_id):
        self.object_id = object_id
        super().__init__(f"unknown object id {object_id!r}; valid ids: {', '.join(OBJECT_IDS)}")


def models_dir() -> Path:
    """The models folder: ``$HANDOVER_MODELS_DIR`` if set, else ``<repo>/models``."""
    env = os.environ.get(MODELS_DIR_ENV)
    if env:
        return Path(env).expanduser().resolve()
    return Path(__file__).resolve().parents[2] / "models"


def objects_dir() -> Path:
    """The folder holding ``<id>/<id>.{sdf,obj,json}``."""
    d = models_dir()
    if (d / "objects").is_dir() or not any((d / oid).is_dir() for oid in OBJECT_IDS):
        return d / "objects"
    return d


@dataclass(frozen=True)
class ObjectPart:
    """A named part: convex primitives in O, and whether it is the human-usage region."""

    name: str
    usage: bool
    primitives: tuple[Primitive, ...]
    material: str = "plastic"
    mu_static: float = 0.7
    mu_dynamic: float = 0.6


def _read_obj(path: Path) -> trimesh.Trimesh:
    """Read the generator's OBJ (``v x y z`` and ``f a//n b//n c//n`` lines), unprocessed."""
    v, f = [], []
    for line in path.read_text().splitlines():
        if line.startswith("v "):
            v.append(line[2:])
        elif line.startswith("f "):
            f.append(" ".join(corner.split("/")[0] for corner in line[2:].split()))
    vertices = np.array(" ".join(v).split(), dtype=float).reshape(-1, 3)
    faces = np.array(" ".join(f).split(), dtype=np.int64).reshape(-1, 3) - 1
    return trimesh.Trimesh(vertices, faces, process=False)


def _as_rng(rng) -> np.random.Generator:
    if isinstance(rng, np.random.Generator):
        return rng
    return np.random.default_rng(rng)


@dataclass(frozen=True, eq=False)
class ObjectModel:
    """One catalogue object in its canonical frame O (origin at the centre of its
    footprint on the table, +z up in its stable resting pose, +x along its longest
    horizontal extent). Lengths in metres, mass in kg."""

    id: str
    name: str
    object_set: str  # "S0" (loosely constrained) or "S1" (functionally constrained)
    mass_kg: float
    com_O_m: np.ndarray  # (3,)
    inertia_kg_m2: np.ndarray  # (3,3) about the COM, axes of O
    sdf_path: Path
    mesh_path: Path
    mesh: trimesh.Trimesh  # the union of all parts, watertight
    parts: tuple[ObjectPart, ...]
    source: str = ""
    usage_note: str = ""

    # ---- structure -------------------------------------------------------------------
    @property
    def part_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parts)

    @property
    def usage_part_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parts if p.usage)

    @functools.cached_property
    def primitives(self) -> tuple[Primitive, ...]:
        """All primitives, part after part (the SDF's collision order)."""
        return tuple(q for p in self.parts for q in p.primitives)

    @functools.cached_property
    def primitive_part_index(self) -> np.ndarray:
        """(P,) index into ``parts`` of each primitive in ``primitives``."""
        return np.array([i for i, p in enumerate(self.parts) for _ in p.primitives], dtype=np.int64)

    @functools.cached_property
    def usage_primitives(self) -> tuple[Primitive, ...]:
        """The primitives of the usage parts (where the receiver should hold it)."""
        return tuple(q for p in self.parts if p.usage for q in p.primitives)

    @functools.cached_property
    def part_usage(self) -> np.ndarray:
        """(n_parts,) bool: which parts are usage parts."""
        return np.array([p.usage for p in self.parts], dtype=bool)

    @property
    def bounds_O_m(self) -> np.ndarray:
        """(2,3) axis-aligned bounds of the mesh in O: [min, max]."""
        return np.asarray(self.mesh.bounds, dtype=float)

    @property
    def extents_m(self) -> np.ndarray:
        """(3,) axis-aligned extents of the mesh along O's x, y, z."""
        b = self.bounds_O_m
        return b[1] - b[0]

    def footprint_O_m(self, tol_m: float = 1e-3) -> np.ndarray:
        """(K,2) convex hull (counter-clockwise) of the mesh vertices within ``tol_m``
        of the table (z = 0): the support polygon of the resting pose."""
        from scipy.spatial import ConvexHull

        v = np.asarray(self.mesh.vertices)
        low = v[v[:, 2] < tol_m, :2]
        if len(low) < 3:
            return low
        try:
            hull = ConvexHull(low)
        except Exception:  # collinear contact points: a degenerate support
            return low
        return low[hull.vertices]

    # ---- distances and labels --------------------------------------------------------
    def primitive_signed_distances(self, points_O) -> np.ndarray:
        """(N, P) signed distance (m) of each point to each primitive."""
        p = np.asarray(points_O, dtype=float).reshape(-1, 3)
        return np.stack([q.signed_distance(p) for q in self.primitives], axis=1)

    def signed_distance(self, points_O) -> np.ndarray:
        """(N,) signed distance (m) to the object, negative inside: the minimum over all
        primitives' analytic distances (exact outside, a bound inside)."""
        return self.primitive_signed_distances(points_O).min(axis=1)

    def part_signed_distances(self, points_O) -> np.ndarray:
        """(N, n_parts) signed distance of each point to each part."""
        d = self.primitive_signed_distances(points_O)
        out = np.full((len(d), len(self.parts)), np.inf)
        for i in range(len(self.parts)):
            out[:, i] = d[:, self.primitive_part_index == i].min(axis=1)
        return out

    def part_labels(self, points_O) -> np.ndarray:
        """(N,) index of the part each point lies on (its nearest primitive's part)."""
        d = self.primitive_signed_distances(points_O)
        return self.primitive_part_index[np.argmin(d, axis=1)]

    def is_usage_point(self, points_O, max_distance_m: float = 0.005) -> np.ndarray:
        """(N,) bool: the point's nearest part is a usage part and it lies within
        ``max_distance_m`` of that part's surface (or inside it)."""
        d = self.primitive_signed_distances(points_O)
        k = np.argmin(d, axis=1)
        return self.part_usage[self.primitive_part_index[k]] & (d[np.arange(len(d)), k] <= max_distance_m)

    # ---- sampling --------------------------------------------------------------------
    @functools.cached_property
    def _surface(self):
        tri = np.asarray(self.mesh.triangles, dtype=float)  # (F,3,3)
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        norm = np.linalg.norm(cross, axis=1)
        normals = np.divide(cross, norm[:, None], out=np.zeros_like(cross), where=norm[:, None] > 0)
        cum = np.cumsum(0.5 * norm)
        return tri, normals, cum

    def mesh_vertices_O(self, max_count: int = 400) -> np.ndarray:
        """Every k-th vertex of the mesh, at most about ``max_count`` (O, m): a cheap,
        deterministic outline of the surface for proximity checks."""
        vertices = np.asarray(self.mesh.vertices, float)
        return vertices[:: max(1, len(vertices) // max_count)]

    def sample_surface_points(self, n: int, rng: np.random.Generator | int | None = 0) -> tuple[np.ndarray, np.ndarray]:
        """``n`` points uniformly (area-weighted) on the union mesh's surface, (n, 3), and
        the mesh face each lies on, (n,); unlabelled, so cheap for dense samples."""
        g = _as_rng(rng)
        tri, _, cum = self._surface
        f = np.searchsorted(cum, g.random(n) * cum[-1], side="right")
        f = np.minimum(f, len(cum) - 1)
        r1 = np.sqrt(g.random(n))[:, None]
        r2 = g.random(n)[:, None]
        t = tri[f]
        return (1.0 - r1) * t[:, 0] + r1 * (1.0 - r2) * t[:, 1] + r1 * r2 * t[:, 2], f

    def sample_point_cloud(self, n_points: int, rng: np.random.Generator | int | None = 0) -> ObjectPointCloud:
        """``n_points`` points uniformly (area-weighted) on the union mesh's surface,
        with outward unit normals, part labels and the usage mask. ``rng``: a Generator,
        or a seed (same seed, same cloud); ``None`` draws fresh entropy."""
        if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)):
            raise ValueError(f"n_points must be a positive integer, got {n_points!r}")
        if n_points <= 0:
            raise ValueError(f"n_points must be a positive integer, got {n_points}")
        pts, f = self.sample_surface_points(int(n_points), rng)
        normals = self._surface[1]
        labels = self.part_labels(pts)
        return ObjectPointCloud(
            object_id=self.id,
            points_O_m=pts,
            normals_O=normals[f].copy(),
            labels=labels,
            part_names=self.part_names,
            usage_mask=self.part_usage[labels],
        )


def _load(object_id: str, folder: Path) -> ObjectModel:
    d = folder / object_id
    meta_path, sdf_path, mesh_path = d / f"{object_id}.json", d / f"{object_id}.sdf", d / f"{object_id}.obj"
    for p in (meta_path, sdf_path, mesh_path):
        if not p.is_file():
            raise FileNotFoundError(
                f"object model file {p} is missing; generate the catalogue with "
                f"`python -m handover.objects.generate` (or set {MODELS_DIR_ENV} to the models folder)"
            )
    meta = json.loads(meta_path.read_text(encoding="utf-8"))
    parts = tuple(
        ObjectPart(
            name=p["name"],
            usage=bool(p["usage"]),
            primitives=tuple(primitive_from_dict(q) for q in p["primitives"]),
            material=p.get("material", "plastic"),
            mu_static=float(p.get("mu_static", 0.7)),
            mu_dynamic=float(p.get("mu_dynamic", 0.6)),
        )
        for p in meta["parts"]
    )
    com = np.asarray(meta["com_O_m"], dtype=float)
    inertia = np.asarray(meta["inertia_about_com_kg_m2"], dtype=float)
    com.setflags(write=False)
    inertia.setflags(write=False)
    return ObjectModel(
        id=meta["id"],
        name=meta["name"],
        object_set=meta["set"],
        mass_kg=float(meta["mass_kg"]),
        com_O_m=com,
        inertia_kg_m2=inertia,
        sdf_path=sdf_path,
        mesh_path=mesh_path,
        mesh=_read_obj(mesh_path),
        parts=parts,
        source=meta.get("source", ""),
        usage_note=meta.get("usage_note", ""),
    )


@functools.lru_cache(maxsize=None)
def _load_cached(object_id: str, folder: str) -> ObjectModel:
    return _load(object_id, Path(folder))


def load_object(object_id: str) -> ObjectModel:
    """The catalogue object ``object_id`` (cached per models folder).

    Raises :class:`UnknownObjectError` (a ``ValueError``) listing the valid ids for an
    unknown id, ``FileNotFoundError`` if the model files have not been generated."""
    if not isinstance(object_id, str) or object_id not in OBJECT_IDS:
        raise UnknownObjectError(object_id)
    return _load_cached(object_id, str(objects_dir()))
