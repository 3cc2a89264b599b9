"""Generate the object catalogue's model files from :mod:`handover.objects.designs`.

    python -m handover.objects.generate [--out models/objects] [ids ...]

For each object id writes ``<out>/<id>/<id>.obj`` (the visual mesh: the boolean union
of all primitive meshes, manifold3d engine, watertight), ``<id>.sdf`` (SDFormat 1.9:
one model, one link ``<id>_body`` with the inertial of the union mesh at uniform
density scaled to the target mass, the OBJ as visual, one native-primitive collision
per primitive named ``<part>_<k>`` with Drake proximity properties) and ``<id>.json``
(metadata: mass, COM, inertia about the COM, bounds, parts and their primitives).

The output is deterministic: the union is canonicalised (vertices rounded to 1 um and
sorted, faces sorted) and numbers are printed with fixed precision, so running it twice
gives byte-identical files and a test can check the committed files are up to date.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from handover.meshio import obj_text as mesh_obj_text

from handover.objects.designs import DESIGNS, MATERIALS, OBJECT_IDS, ObjectDesign, PartDesign
from handover.objects.primitives import ROUNDING_NOISE, _fmt, _fmt_vec

__all__ = ["BuiltObject", "build_object", "generate", "object_files", "main", "DEFAULT_OUT_DIR"]

DEFAULT_OUT_DIR = Path(__file__).resolve().parents[2] / "models" / "objects"
FOOTPRINT_TOL_M = 1e-3  # vertices this close to the lowest point form the footprint


@dataclass(frozen=True, eq=False)
class BuiltObject:
    design: ObjectDesign
    parts: tuple[PartDesign, ...]  # primitives moved into the canonical frame O
    vertices: np.ndarray  # (V,3) union mesh in O, rounded to 1 um
    faces: np.ndarray  # (F,3)
    union_ok: bool
    volume_m3: float
    com_O_m: np.ndarray
    inertia_kg_m2: np.ndarray  # about the COM, axes of O


def _union(meshes: list[trimesh.Trimesh], object_id: str) -> tuple[trimesh.Trimesh, bool]:
    try:
        u = trimesh.boolean.union(meshes, engine="manifold")
        if u.is_watertight and u.volume > 0:
            return u, True
        reason = "result not watertight"
    except Exception as e:  # pragma: no cover - depends on the engine
        reason = f"{type(e).__name__}: {e}"
    msg = f"{object_id}: boolean union failed ({reason}); falling back to concatenating the part meshes"
    warnings.warn(msg)
    print(f"WARNING: {msg}", file=sys.stderr)
    return trimesh.util.concatenate(meshes), False


def build_object(design: ObjectDesign) -> BuiltObject:
    """Union the design's primitives, move it into its canonical frame, compute the
    mass properties of the union at uniform density."""
    prims = [p for part in design.parts for p in part.primitives]
    union, ok = _union([p.mesh() for p in prims], design.id)

    # canonical frame: lowest point (of the exact primitives) at z = 0, origin at the
    # centre of the footprint (bounding box of the mesh vertices touching the table)
    z_min = min(float(p.bounds_O()[0, 2]) for p in prims)
    low = union.vertices[union.vertices[:, 2] < z_min + FOOTPRINT_TOL_M]
    c_xy = np.round(0.5 * (low[:, :2].min(axis=0) + low[:, :2].max(axis=0)), 5)
    shift = np.array([-c_xy[0], -c_xy[1], -z_min])
    parts = tuple(
        PartDesign(part.name, [p.translated(shift) for p in part.primitives], usage=part.usage, material=part.material)
        for part in design.parts
    )
    v = union.vertices + shift
    vertices, faces = _canonical_mesh(v, union.faces)

    mesh = trimesh.Trimesh(vertices, faces, process=False)
    mp = mesh.mass_properties  # density 1
    volume = float(mp["volume"])
    if volume <= 0:
        raise RuntimeError(f"{design.id}: union mesh has non-positive volume {volume}")
    density = design.mass_kg / volume
    return BuiltObject(
        design=design,
        parts=parts,
        vertices=vertices,
        faces=faces,
        union_ok=ok,
        volume_m3=volume,
        com_O_m=np.asarray(mp["center_mass"], dtype=float),
        inertia_kg_m2=np.asarray(mp["inertia"], dtype=float) * density,
    )


def _canonical_mesh(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    v = np.round(np.asarray(vertices, dtype=float), 6) + 0.0  # +0.0 turns -0.0 into 0.0
    f = np.asarray(faces, dtype=np.int64)
    used = np.unique(f)  # drop vertices no face uses
    remap = -np.ones(len(v), dtype=np.int64)
    remap[used] = np.arange(len(used))
    v, f = v[used], remap[f]
    order = np.lexsort((v[:, 2], v[:, 1], v[:, 0]))
    inv = np.empty_like(order)
    inv[order] = np.arange(len(order))
    v, f = v[order], inv[f]
    k = np.argmin(f, axis=1)  # rotate each triangle to start at its smallest index
    f = np.take_along_axis(f, (k[:, None] + np.arange(3)[None, :]) % 3, axis=1)
    f = f[np.lexsort((f[:, 2], f[:, 1], f[:, 0]))]
    return v, f


# ----------------------------------------------------------------------------------
# writers
# ----------------------------------------------------------------------------------
def _r(x: float, digits: int = 10) -> float:
    """Round to ``digits`` significant digits, for short, stable JSON numbers."""
    x = float(x)
    return 0.0 if abs(x) < ROUNDING_NOISE else float(f"{x:.{digits}g}") + 0.0


def _rl(a, digits: int = 10):
    a = np.asarray(a, dtype=float)
    if a.ndim == 0:
        return _r(a, digits)
    return [_rl(x, digits) for x in a]


def obj_text(built: BuiltObject) -> str:
    d = built.design
    header = [
        f"# {d.id}: {d.name}. Generated by handover.objects.generate from handover/objects/designs.py; do not edit.",
        f"# {len(built.vertices)} vertices, {len(built.faces)} triangles, metres, object frame O",
        f"o {d.id}",
    ]
    return mesh_obj_text(built.vertices, built.faces, header)


HYDROELASTIC_RESOLUTION_M = 0.004
# Drake tessellates a rigid hydroelastic cylinder with ceil(2 pi r / hint) vertices round
# and a capsule with floor(2 pi r / hint) (drake geometry/proximity/make_cylinder_mesh.h,
# make_capsule_mesh.cc); it refines a sphere or an ellipsoid by the hint against its
# largest radius. At 4 mm a 6 mm screwdriver shaft became a pentagon and a 3 mm spectacle
# rim a triangle: squeezed on an edge, they rolled and sank 1-2 mm into the pads, and the
# grasp twisted out in the handover simulation. Cylinders, capsules and spheres get at
# least 12 segments round, the least the planning mesh has (primitives._sections).
MIN_HYDROELASTIC_SEGMENTS = 12


def hydroelastic_resolution_m(prim) -> float:
    """The rigid hydroelastic mesh's resolution hint for one primitive: 4 mm, finer for a
    cylinder, capsule or sphere too thin to get ``MIN_HYDROELASTIC_SEGMENTS`` round at
    that. (Boxes are meshed exactly; an ellipsoid is refined by its largest radius, which
    4 mm serves: the catalogue's thinnest, a spectacle lens, is 50 mm across.)"""
    radius = getattr(prim, "radius", None)
    if radius is None:
        return HYDROELASTIC_RESOLUTION_M
    # Half a segment over the count: Drake rounds a cylinder's up and a capsule's down.
    return min(HYDROELASTIC_RESOLUTION_M, round(2.0 * math.pi * radius / (MIN_HYDROELASTIC_SEGMENTS + 0.5), 6))


def sdf_text(built: BuiltObject) -> str:
    d = built.design
    I = built.inertia_kg_m2
    out = [
        '<?xml version="1.0"?>',
        f"<!-- {d.id}: {d.name} ({d.source}). Generated by handover.objects.generate; do not edit. -->",
        '<sdf version="1.9" xmlns:drake="http://drake.mit.edu">',
        f'  <model name="{d.id}">',
        f'    <link name="{d.id}_body">',
        "      <inertial>",
        f"        <pose>{_fmt_vec(built.com_O_m)} 0 0 0</pose>",
        f"        <mass>{_fmt(d.mass_kg)}</mass>",
        "        <inertia>",
        f"          <ixx>{_fmt(I[0, 0])}</ixx><ixy>{_fmt(I[0, 1])}</ixy><ixz>{_fmt(I[0, 2])}</ixz>",
        f"          <iyy>{_fmt(I[1, 1])}</iyy><iyz>{_fmt(I[1, 2])}</iyz><izz>{_fmt(I[2, 2])}</izz>",
        "        </inertia>",
        "      </inertial>",
        '      <visual name="visual">',
        f"        <geometry><mesh><uri>{d.id}.obj</uri></mesh></geometry>",
        f"        <material><diffuse>{_fmt_vec(d.color_rgba)}</diffuse></material>",
        "      </visual>",
    ]
    for part in built.parts:
        mat = MATERIALS[part.material]
        for k, prim in enumerate(part.primitives):
            out += [
                f'      <collision name="{part.name}_{k}">',
                f"        <pose>{prim.sdf_pose()}</pose>",
                f"        <geometry>{prim.sdf_geometry()}</geometry>",
                "        <drake:proximity_properties>",
                # Rigid hydroelastic: against the gripper's compliant pads a grasp is a
                # contact patch that resists twisting, not a single point.
                "          <drake:rigid_hydroelastic/>",
                f"          <drake:mesh_resolution_hint>{_fmt(hydroelastic_resolution_m(prim))}</drake:mesh_resolution_hint>",
                f"          <drake:mu_dynamic>{_fmt(mat.mu_dynamic)}</drake:mu_dynamic>",
                f"          <drake:mu_static>{_fmt(mat.mu_static)}</drake:mu_static>",
                f"          <drake:hunt_crossley_dissipation>{_fmt(mat.hunt_crossley_dissipation_s_per_m)}"
                "</drake:hunt_crossley_dissipation>",
                "        </drake:proximity_properties>",
                "      </collision>",
            ]
    out += ["    </link>", "  </model>", "</sdf>"]
    return "\n".join(out) + "\n"


def metadata(built: BuiltObject) -> dict:
    d = built.design
    lo, hi = built.vertices.min(axis=0), built.vertices.max(axis=0)
    parts = []
    for part in built.parts:
        mat = MATERIALS[part.material]
        prims = []
        for k, p in enumerate(part.primitives):
            pd = p.to_dict()
            prims.append(
                {
                    "collision": f"{part.name}_{k}",
                    "type": pd.pop("type"),
                    **{key: _rl(val) for key, val in pd.items() if key != "X_OP"},
                    "X_OP": _rl(pd["X_OP"]),
                }
            )
        parts.append(
            {
                "name": part.name,
                "usage": bool(part.usage),
                "material": part.material,
                "mu_static": mat.mu_static,
                "mu_dynamic": mat.mu_dynamic,
                "primitives": prims,
            }
        )
    return {
        "id": d.id,
        "name": d.name,
        "set": d.object_set,
        "source": d.source,
        "usage_note": d.usage_note,
        "mass_kg": _r(d.mass_kg),
        "volume_m3": _r(built.volume_m3),
        "density_kg_m3": _r(d.mass_kg / built.volume_m3),
        "com_O_m": _rl(built.com_O_m),
        "inertia_about_com_kg_m2": _rl(built.inertia_kg_m2),
        "bounding_box": {"min_m": _rl(lo), "max_m": _rl(hi), "extents_m": _rl(hi - lo)},
        "color_rgba": list(d.color_rgba),
        "files": {"sdf": f"{d.id}.sdf", "mesh": f"{d.id}.obj"},
        "mesh": {
            "vertices": int(len(built.vertices)),
            "faces": int(len(built.faces)),
            "boolean_union": "manifold" if built.union_ok else "failed; concatenated part meshes",
        },
        "parts": parts,
    }


def _json_text(meta: dict) -> str:
    """Indented JSON with number vectors and matrices kept on one line."""
    text = json.dumps(meta, indent=1, ensure_ascii=False)
    text = re.sub(r"\[\s+([-0-9.eE+,\s]+?)\s+\]", lambda m: "[" + re.sub(r"\s+", " ", m.group(1)) + "]", text)
    text = re.sub(r"\[\s+((?:\[[^\[\]]*\],?\s*)+?)\s*\]", lambda m: "[" + re.sub(r"\],\s+", "], ", m.group(1)).rstrip() + "]", text)
    return text + "\n"


def object_files(built: BuiltObject) -> dict[str, str]:
    """File name -> text content for one object."""
    oid = built.design.id
    return {
        f"{oid}.obj": obj_text(built),
        f"{oid}.sdf": sdf_text(built),
        f"{oid}.json": _json_text(metadata(built)),
    }


def generate(out_dir: Path | str = DEFAULT_OUT_DIR, ids=None, verbose: bool = False) -> list[Path]:
    """Write the model files of ``ids`` (default: all) under ``out_dir``; returns the paths."""
    out_dir = Path(out_dir)
    ids = tuple(ids) if ids else OBJECT_IDS
    unknown = [i for i in ids if i not in DESIGNS]
    if unknown:
        raise ValueError(f"unknown object id(s) {unknown}; valid ids: {', '.join(OBJECT_IDS)}")
    written = []
    for oid in ids:
        built = build_object(DESIGNS[oid])
        folder = out_dir / oid
        folder.mkdir(parents=True, exist_ok=True)
        for name, text in object_files(built).items():
            path = folder / name
            path.write_bytes(text.encode("utf-8"))
            written.append(path)
        if verbose:
            ext = built.vertices.max(axis=0) - built.vertices.min(axis=0)
            print(
                f"{oid:16s} {built.design.object_set} {built.design.mass_kg:6.3f} kg  "
                f"{ext[0] * 1e3:5.0f} x {ext[1] * 1e3:5.0f} x {ext[2] * 1e3:5.0f} mm  "
                f"{len(built.vertices):6d} v  {'union' if built.union_ok else 'CONCATENATED'}"
            )
    return written


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT_DIR, help="output folder (default: the repo's models/objects)")
    ap.add_argument("ids", nargs="*", help=f"object ids (default: all): {', '.join(OBJECT_IDS)}")
    args = ap.parse_args(argv)
    try:
        paths = generate(args.out, args.ids or None, verbose=True)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {len(paths)} files under {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
