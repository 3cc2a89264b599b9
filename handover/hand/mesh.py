"""The procedural template surface of the open hand model (our own; no MANO data).

Six closed components, each a genus-0 watertight triangle mesh with outward normals:

* the palm: a rounded, slightly boxy slab from 12 mm proximal of the wrist crease to just
  past the MCP heads (its distal edge follows the metacarpal arch), 11 rings × 16 + 2 poles;
* one tube per digit from inside the palm to the fingertip, elliptical in cross-section
  (10 around), with a hemispherical tip and a small dome closing its buried base. Rings sit
  just either side of every joint so LBS bends a short band rather than a whole segment.

Vertex count 778, MANO's, so arrays shaped like MANO's fit: palm 178, then the digits in
MANO's joint order — index 122, middle 132, pinky 102, ring 122, thumb 122 (12, 13, 10, 12,
12 rings of 10, + 2 poles). 1532 faces (= 2V − 4·6 for six closed components; MANO's open
wrist gives it 1538).

Skinning: a digit vertex belongs to the segment it lies on, i.e. follows the joint at
that segment's proximal end (as in MANO); around each joint it blends into the parent with
a smoothstep across the joint band. The buried base of each tube follows the wrist. The
palm follows the wrist, with up to 50 % of the MCP joints near the knuckles and of the
thumb CMC over the thenar eminence. ``part_ids`` is the bone with the largest weight
(0 = palm; see ``PART_NAMES``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from handover.hand import skeleton as sk

MM = 1e-3

PART_NAMES: tuple[str, ...] = (
    "palm",
    "index_proximal", "index_middle", "index_distal",
    "middle_proximal", "middle_middle", "middle_distal",
    "pinky_proximal", "pinky_middle", "pinky_distal",
    "ring_proximal", "ring_middle", "ring_distal",
    "thumb_metacarpal", "thumb_proximal", "thumb_distal",
)  # fmt: skip

NUM_AROUND_DIGIT = 10
NUM_AROUND_PALM = 16
# Rings per digit (tube rings + 2 on the tip hemisphere), chosen to total 778 vertices.
DIGIT_RINGS: dict[str, int] = {"index": 12, "middle": 13, "pinky": 10, "ring": 12, "thumb": 12}
# Longitudinal position (0 = wrist end, 1 = knuckles) and cross-section scale of the palm rings.
_PALM_RING_XN = np.array([0.015, 0.07, 0.17, 0.31, 0.45, 0.59, 0.72, 0.82, 0.90, 0.955, 0.985])
_PALM_RING_SCALE = np.array([0.55, 0.84, 0.96, 1.0, 1.0, 1.0, 1.0, 0.99, 0.95, 0.85, 0.6])
_PALM_PROXIMAL_X_M = -12.0 * MM  # the palm (and MANO's mesh) reaches a little past the crease
_PALM_DISTAL_PAST_MCP_M = 9.0 * MM  # the knuckles' skin lies ~ a phalanx radius past the joint
_CROSS_SECTION_EXPONENT = 0.6  # superellipse exponent (< 1: squarer than an ellipse)
_TUBE_BASE_DEPTH_M = {"index": 12 * MM, "middle": 12 * MM, "pinky": 12 * MM, "ring": 12 * MM, "thumb": 8 * MM}
_JOINT_RING_OFFSET = 0.45  # rings at ±0.45 r either side of a joint
_BLEND_WIDTH = 2.0  # skinning blend half-width, in units of the joint ring offset


@dataclass(frozen=True)
class TemplateTopology:
    faces: np.ndarray  # (F, 3) int64, outward (counter-clockwise seen from outside)
    weights: np.ndarray  # (V, 16) LBS weights, rows sum to 1
    part_ids: np.ndarray  # (V,) int, into PART_NAMES
    fingertip_ids: np.ndarray  # (5,) vertex indices, order thumb, index, middle, ring, pinky
    palm_center_ids: np.ndarray  # palmar-surface vertices of the middle of the palm
    component_ids: np.ndarray  # (V,) 0 = palm, 1..5 = digits in MANO order
    num_vertices: int


def _sgnpow(x, e):
    return np.sign(x) * np.abs(x) ** e


def _smoothstep(t):
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _ring_faces(start_a: int, start_b: int, n: int) -> list[tuple[int, int, int]]:
    faces = []
    for i in range(n):
        j = (i + 1) % n
        faces.append((start_a + i, start_b + i, start_b + j))
        faces.append((start_a + i, start_b + j, start_a + j))
    return faces


def _tube_faces(offset: int, num_rings: int, n: int) -> np.ndarray:
    """Faces of a closed tube: pole0, rings..., pole1 (vertex order as built below)."""
    pole0 = offset
    first = offset + 1
    pole1 = offset + 1 + num_rings * n
    faces = []
    for i in range(n):
        faces.append((pole0, first + i, first + (i + 1) % n))
    for r in range(num_rings - 1):
        faces += _ring_faces(first + r * n, first + (r + 1) * n, n)
    last = first + (num_rings - 1) * n
    for i in range(n):
        faces.append((last + (i + 1) % n, last + i, pole1))
    return np.asarray(faces, dtype=np.int64)


def _digit_ring_s(d: sk.Digit, num_rings: int) -> tuple[np.ndarray, np.ndarray]:
    """Axial positions of the tube rings (then the tip hemisphere) and their radii."""
    n_tube = num_rings - 2
    r = d.radii_m
    s1, s2 = d.joint_s_m[1], d.joint_s_m[2]
    offsets = [_JOINT_RING_OFFSET * r[0], _JOINT_RING_OFFSET * r[1], _JOINT_RING_OFFSET * r[2]]
    tip_start = d.tip_s_m - r[3]
    base = -_TUBE_BASE_DEPTH_M[d.name] * (r[0] / sk.SEGMENT_RADII_M[d.name][0])
    anchors = [base, -offsets[0], offsets[0], s1 - offsets[1], s1 + offsets[1], s2 - offsets[2], s2 + offsets[2], tip_start]
    extra = n_tube - len(anchors)
    # Extra rings go mid-segment, proximal segment first; a fixed rule, so every shape
    # gets the same topology (the β basis is a difference of two such templates).
    gap_order = [2, 4, 6]
    if not 0 <= extra <= len(gap_order):
        raise ValueError(f"digit {d.name}: {num_rings} rings do not fit the ring layout")
    ring_s = list(anchors)
    for g in sorted(gap_order[:extra], reverse=True):
        ring_s.insert(g + 1, 0.5 * (anchors[g] + anchors[g + 1]))
    ring_s = np.asarray(ring_s)
    # Radius: piecewise linear through the joints, constant over the buried base.
    radius = np.interp(ring_s, [0.0, s1, s2, tip_start], r)
    # Tip hemisphere rings at 30° and 60° of elevation.
    elev = np.radians([30.0, 60.0])
    hemi_s = tip_start + r[3] * np.sin(elev)
    hemi_r = r[3] * np.cos(elev)
    return np.concatenate((ring_s, hemi_s)), np.concatenate((radius, hemi_r))


def _digit_vertices(d: sk.Digit, num_rings: int) -> tuple[np.ndarray, np.ndarray]:
    """(1 + num_rings * n + 1, 3) vertices: base pole, rings, tip pole; and each vertex's s."""
    ring_s, ring_r = _digit_ring_s(d, num_rings)
    n = NUM_AROUND_DIGIT
    lateral = np.cross(d.axis, d.pad_normal)  # width direction
    phi = 2.0 * np.pi * np.arange(n) / n
    cs = np.cos(phi)[:, None] * lateral + sk.FINGER_THICKNESS_RATIO * np.sin(phi)[:, None] * d.pad_normal
    rings = d.base_m + ring_s[:, None, None] * d.axis + ring_r[:, None, None] * cs[None]
    base_pole_s = ring_s[0] - 0.5 * ring_r[0]
    verts = np.concatenate(
        (
            (d.base_m + base_pole_s * d.axis)[None],
            rings.reshape(-1, 3),
            (d.base_m + d.tip_s_m * d.axis)[None],
        )
    )
    s = np.concatenate(([base_pole_s], np.repeat(ring_s, n), [d.tip_s_m]))
    return verts, s


def _palm_normalized():
    """Palm vertices in normalised coordinates (xn ∈ [0,1], yn, zn ∈ [-1,1])."""
    n = NUM_AROUND_PALM
    v = 2.0 * np.pi * np.arange(n) / n
    yn_ring = _sgnpow(np.cos(v), _CROSS_SECTION_EXPONENT)
    zn_ring = _sgnpow(np.sin(v), _CROSS_SECTION_EXPONENT)
    xn = np.concatenate(([0.0], np.repeat(_PALM_RING_XN, n), [1.0]))
    scale = np.concatenate(([0.0], np.repeat(_PALM_RING_SCALE, n), [0.0]))
    yn = np.concatenate(([0.0], np.tile(yn_ring, len(_PALM_RING_XN)), [0.0])) * scale
    zn = np.concatenate(([0.0], np.tile(zn_ring, len(_PALM_RING_XN)), [0.0])) * scale
    return xn, yn, zn


def _palm_vertices(skel: sk.Skeleton) -> np.ndarray:
    xn, yn, zn = _palm_normalized()
    s = skel.scale
    # Half-width grows from the wrist (≈ 0.72 of the breadth: wrist breadth ≈ 61 mm at
    # an 85 mm hand breadth, Pheasant & Haslegrave) to the full breadth by mid-palm.
    width_profile = np.interp(xn, [0.0, 0.45, 1.0], [0.72, 1.0, 1.0])
    y = yn * width_profile
    y = y * (skel.palm_half_breadth_m / np.abs(y).max())  # exact breadth across the MCP heads
    # Centred on the wrist at the proximal end, on the palm's midline from mid-palm on.
    y = y + np.interp(xn, [0.0, 0.45, 1.0], [0.0, 1.0, 1.0]) * skel.palm_center_y_m
    # Half-thickness: ≈ 17 mm at the wrist, 15.5 mm mid-palm, 12.5 mm at the knuckles
    # (hand thickness at metacarpal III ≈ 26–30 mm, ANSUR II).
    half_thickness = np.interp(xn, [0.0, 0.5, 1.0], [17.0 * MM, 15.5 * MM, 12.5 * MM]) * skel.palm_thickness_scale
    z = zn * half_thickness
    # The distal edge follows the metacarpal arch (middle MCP most distal).
    names = ("index", "middle", "ring", "pinky")
    mcp_y = np.array([skel.digits[k].base_m[1] for k in names])
    distal_x = np.array([skel.palm_distal_x_m[k] for k in names]) + _PALM_DISTAL_PAST_MCP_M * s
    x_end = np.interp(y, mcp_y, distal_x)
    x_start = _PALM_PROXIMAL_X_M * s
    x = x_start + xn * (x_end - x_start)
    return np.stack((x, y, z), axis=1)


def build_template(params: sk.ShapeParams = sk.ShapeParams()) -> tuple[np.ndarray, np.ndarray]:
    """Rest-pose vertices (778, 3) and joints (16, 3) of the right hand, metres."""
    skel = sk.build_skeleton(params)
    parts = [_palm_vertices(skel)]
    for name in sk.DIGIT_NAMES:
        parts.append(_digit_vertices(skel.digits[name], DIGIT_RINGS[name])[0])
    return np.concatenate(parts), skel.joints_m.copy()


@lru_cache(maxsize=1)
def template_topology() -> TemplateTopology:
    """Faces, skinning weights, part ids and landmark vertices (fixed for all shapes)."""
    skel = sk.build_skeleton()
    palm = _palm_vertices(skel)
    n_palm = len(palm)
    faces = [_tube_faces(0, len(_PALM_RING_XN), NUM_AROUND_PALM)]
    weights = [np.zeros((n_palm, sk.NUM_JOINTS))]
    comp = [np.zeros(n_palm, dtype=np.int64)]
    verts = [palm]
    tip_ids = {}
    offset = n_palm
    for ci, name in enumerate(sk.DIGIT_NAMES, start=1):
        d = skel.digits[name]
        v, s = _digit_vertices(d, DIGIT_RINGS[name])
        n_rings = (len(v) - 2) // NUM_AROUND_DIGIT
        faces.append(_tube_faces(offset, n_rings, NUM_AROUND_DIGIT))
        w = np.zeros((len(v), sk.NUM_JOINTS))
        bounds = [0.0, d.joint_s_m[1], d.joint_s_m[2]]
        half = [_BLEND_WIDTH * _JOINT_RING_OFFSET * r for r in d.radii_m[:3]]
        sig = [_smoothstep((s - b + h) / (2.0 * h)) for b, h in zip(bounds, half)]
        w[:, 0] = 1.0 - sig[0]
        w[:, d.joint_ids[0]] = sig[0] - sig[1]
        w[:, d.joint_ids[1]] = sig[1] - sig[2]
        w[:, d.joint_ids[2]] = sig[2]
        weights.append(w)
        comp.append(np.full(len(v), ci, dtype=np.int64))
        verts.append(v)
        tip_ids[name] = offset + len(v) - 1
        offset += len(v)

    # Palm weights: knuckles partly follow their MCP joint, the thenar the thumb's CMC.
    w_palm = weights[0]
    names = ("index", "middle", "ring", "pinky")
    mcp_y = np.array([skel.digits[k].base_m[1] for k in names])
    for k, name in enumerate(names):
        hat = np.zeros(len(names))
        hat[k] = 1.0
        h = np.interp(palm[:, 1], mcp_y, hat)  # linear hats, flat beyond the outer fingers
        mcp_x = skel.digits[name].base_m[0]
        w_palm[:, skel.digits[name].joint_ids[0]] = 0.5 * h * _smoothstep((palm[:, 0] - (mcp_x - 12 * MM)) / (24 * MM))
    thumb = skel.digits["thumb"]
    rel = palm - thumb.base_m
    s_t = rel @ thumb.axis
    r_t = np.linalg.norm(rel - s_t[:, None] * thumb.axis, axis=1)
    w_palm[:, 13] = 0.5 * _smoothstep(s_t / (15 * MM)) * np.clip(1.0 - r_t / (25 * MM), 0.0, 1.0)
    total = w_palm.sum(1)
    w_palm *= np.where(total > 1.0, 1.0 / np.maximum(total, 1e-12), 1.0)[:, None]
    w_palm[:, 0] = 1.0 - w_palm.sum(1)

    vertices = np.concatenate(verts)
    faces = np.concatenate(faces)
    weights = np.concatenate(weights)
    component_ids = np.concatenate(comp)
    faces = _orient_outward(vertices, faces, component_ids)
    part_ids = weights.argmax(1)
    xn, yn, zn = _palm_normalized()
    palm_center = np.flatnonzero((zn > 0.7) & (xn > 0.3) & (xn < 0.75) & (np.abs(yn) < 0.6))
    return TemplateTopology(
        faces=faces,
        weights=weights,
        part_ids=part_ids,
        fingertip_ids=np.array([tip_ids[n] for n in sk.TIP_ORDER], dtype=np.int64),
        palm_center_ids=palm_center.astype(np.int64),
        component_ids=component_ids,
        num_vertices=len(vertices),
    )


def _orient_outward(vertices: np.ndarray, faces: np.ndarray, component_ids: np.ndarray) -> np.ndarray:
    """Flip each component's winding if its signed volume is negative."""
    faces = faces.copy()
    face_comp = component_ids[faces[:, 0]]
    tri = vertices[faces]
    signed = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])) / 6.0
    for c in np.unique(face_comp):
        sel = face_comp == c
        if signed[sel].sum() < 0:
            faces[sel] = faces[sel][:, ::-1]
    return faces
