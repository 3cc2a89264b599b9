"""The 16 household objects of the experiments, as data built from convex primitives.

Sets (after the paper): S0, loosely constrained (the receiver may hold them almost
anywhere sensible): bottle, bowl, can, cup, dispenser, eyeglasses, game_controller,
headphones. S1, functionally constrained (there is one right way to receive them):
binoculars, drill, hammer, knife, pincer, scissors, screwdriver, toothbrush.

Every dimension is true to life (a typical product is cited next to each design) and
NOT bent to fit the OnRobot 2FG7 (outward grip 35-73 mm, inward 1-39 mm). Thin parts
are at least 2 mm thick so a parallel gripper's contacts are well defined. Tori,
rims and hollow shapes are split into convex segments (``ring_of_boxes``,
``ring_of_capsules``).

Canonical frame O of every object: origin at the centre of its footprint on the
support surface, +z up in its stable resting pose, +x along the longest horizontal
extent (from the handle towards the working end for tools). Designs are written in
millimetres in a convenient frame; :mod:`handover.objects.generate` moves the origin
to the footprint centre with the lowest point at z = 0 (a pure translation).

``usage`` marks the part(s) the receiver should hold (the human-usage region); the
choice is explained per design.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from handover.objects.primitives import Box, Capsule, Cylinder, Ellipsoid, Primitive, Sphere, pose

__all__ = [
    "Material",
    "MATERIALS",
    "PartDesign",
    "ObjectDesign",
    "DESIGNS",
    "OBJECT_IDS",
    "S0_IDS",
    "S1_IDS",
    "box",
    "box_along",
    "cylinder",
    "cylinder_between",
    "capsule_between",
    "sphere",
    "ellipsoid",
    "ring_of_capsules",
    "ring_of_boxes",
]

MM = 1e-3  # designs are written in millimetres


# ----------------------------------------------------------------------------------
# materials (contact parameters for Drake's point contact)
# ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Material:
    """Friction against the 2FG7's silicone fingertips / a palm, and Hunt-Crossley
    dissipation (s/m). Values are typical dry-contact coefficients of the material
    against rubber-like pads: plastics and metals 0.6-0.7, rubber/foam grips higher."""

    mu_static: float
    mu_dynamic: float
    hunt_crossley_dissipation_s_per_m: float


MATERIALS: dict[str, Material] = {
    "plastic": Material(0.70, 0.60, 1.0),  # PET, PP, ABS
    "rubber": Material(1.00, 0.80, 2.0),  # TPE overmoulded grips
    "foam": Material(0.90, 0.80, 3.0),  # leatherette-covered cushions / padding
    "steel": Material(0.70, 0.60, 0.5),
    "aluminium": Material(0.70, 0.60, 0.5),
    "ceramic": Material(0.70, 0.60, 0.5),  # glazed stoneware
    "wood": Material(0.80, 0.70, 1.0),
    "glass": Material(0.70, 0.60, 0.5),
}


@dataclass(frozen=True)
class PartDesign:
    name: str
    primitives: tuple[Primitive, ...]
    usage: bool = False
    material: str = "plastic"

    def __post_init__(self):
        object.__setattr__(self, "primitives", tuple(self.primitives))
        if not self.primitives:
            raise ValueError(f"part {self.name!r} has no primitives")
        if self.material not in MATERIALS:
            raise ValueError(f"part {self.name!r}: unknown material {self.material!r}")


@dataclass(frozen=True)
class ObjectDesign:
    id: str
    name: str
    object_set: str  # "S0" or "S1"
    mass_kg: float
    parts: tuple[PartDesign, ...]
    color_rgba: tuple[float, float, float, float]
    source: str  # the real object the dimensions and mass follow
    usage_note: str  # why the usage parts are the usage region

    def __post_init__(self):
        object.__setattr__(self, "parts", tuple(self.parts))
        if self.object_set not in ("S0", "S1"):
            raise ValueError(f"{self.id}: set must be S0 or S1")
        names = [p.name for p in self.parts]
        if len(set(names)) != len(names):
            raise ValueError(f"{self.id}: duplicate part names {names}")
        if not any(p.usage for p in self.parts) or all(p.usage for p in self.parts):
            raise ValueError(f"{self.id}: needs both usage and non-usage parts")


# ----------------------------------------------------------------------------------
# builder helpers (arguments in millimetres and degrees)
# ----------------------------------------------------------------------------------
def _v(p) -> np.ndarray:
    return np.asarray(p, dtype=float) * MM


def _frame_z_along(axis) -> np.ndarray:
    """Rotation whose z column is ``axis``; x is horizontal when possible, chosen
    deterministically (for a horizontal axis, local y is world +z, so a lying
    cylinder's tessellation has a vertex line at its lowest generatrix)."""
    z = np.asarray(axis, dtype=float)
    z = z / np.linalg.norm(z)
    if abs(z[2]) > 1.0 - 1e-12:  # vertical: identity (or flipped about x)
        return np.eye(3) if z[2] > 0 else np.diag([1.0, -1.0, -1.0])
    ref = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(ref, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def box(size, at=(0, 0, 0), rpy_deg=(0, 0, 0)) -> Box:
    return Box(size=_v(size), X_OP=pose(_v(at), np.radians(rpy_deg)))


def box_along(p0, p1, width, height, up=(0, 0, 1)) -> Box:
    """Box from p0 to p1 (its x axis), ``width`` along z x x, ``height`` along ``up``
    made orthogonal to the segment."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    x = p1 - p0
    length = float(np.linalg.norm(x))
    x /= length
    z = np.asarray(up, float) - np.dot(up, x) * x
    z /= np.linalg.norm(z)
    y = np.cross(z, x)
    return Box(size=_v((length, width, height)), X_OP=pose(_v(0.5 * (p0 + p1)), R=np.column_stack([x, y, z])))


def cylinder(radius, length, at=(0, 0, 0), axis=(0, 0, 1)) -> Cylinder:
    return Cylinder(radius=radius * MM, length=length * MM, X_OP=pose(_v(at), R=_frame_z_along(axis)))


def cylinder_between(p0, p1, radius) -> Cylinder:
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    return cylinder(radius, float(np.linalg.norm(p1 - p0)), at=0.5 * (p0 + p1), axis=p1 - p0)


def capsule_between(p0, p1, radius) -> Capsule:
    """Capsule whose hemisphere centres are p0 and p1."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    return Capsule(
        radius=radius * MM,
        length=float(np.linalg.norm(p1 - p0)) * MM,
        X_OP=pose(_v(0.5 * (p0 + p1)), R=_frame_z_along(p1 - p0)),
    )


def sphere(radius, at=(0, 0, 0)) -> Sphere:
    return Sphere(radius=radius * MM, X_OP=pose(_v(at)))


def ellipsoid(radii, at=(0, 0, 0), rpy_deg=(0, 0, 0)) -> Ellipsoid:
    return Ellipsoid(radii=_v(radii), X_OP=pose(_v(at), np.radians(rpy_deg)))


_PLANES = {"xy": ((1, 0, 0), (0, 1, 0)), "xz": ((1, 0, 0), (0, 0, 1)), "yz": ((0, 1, 0), (0, 0, 1))}


def ring_of_capsules(centre, radii, tube_radius, n, plane="xy", a0_deg=0.0, a1_deg=360.0) -> list[Capsule]:
    """An elliptical ring (or arc from a0 to a1) of ``n`` capsules joined end to end;
    ``radii`` are the centreline's semi-axes along the plane's two axes."""
    u, v = (np.asarray(a, float) for a in _PLANES[plane])
    c = np.asarray(centre, float)
    a = np.radians(np.linspace(a0_deg, a1_deg, n + 1))
    pts = [c + radii[0] * math.cos(t) * u + radii[1] * math.sin(t) * v for t in a]
    return [capsule_between(pts[i], pts[i + 1], tube_radius) for i in range(n)]


def ring_of_boxes(
    centre, r_mid, thickness, height, n, plane="xy", a0_deg=0.0, a1_deg=360.0, tilt_deg=0.0, overlap=1.04
) -> list[Box]:
    """A wall of revolution (cylinder wall, or a cone wall with ``tilt_deg`` > 0
    leaning outward at the top) split into ``n`` flat boxes: radial ``thickness``,
    ``height`` along the plane normal, tangential width covering the outer surface
    (times ``overlap`` so neighbours overlap)."""
    u, v = (np.asarray(a, float) for a in _PLANES[plane])
    w = np.cross(u, v)
    c = np.asarray(centre, float)
    da = math.radians(a1_deg - a0_deg) / n
    beta = math.radians(tilt_deg)
    r_outer = r_mid + 0.5 * height * abs(math.sin(beta)) + 0.5 * thickness * math.cos(beta)
    width = 2.0 * r_outer * math.tan(0.5 * da) * overlap
    boxes = []
    for i in range(n):
        t = math.radians(a0_deg) + (i + 0.5) * da
        e_r = math.cos(t) * u + math.sin(t) * v
        e_t = -math.sin(t) * u + math.cos(t) * v
        z = math.cos(beta) * w + math.sin(beta) * e_r
        x = math.cos(beta) * e_r - math.sin(beta) * w
        boxes.append(Box(size=_v((thickness, width, height)), X_OP=pose(_v(c + r_mid * e_r), R=np.column_stack([x, e_t, z]))))
    return boxes


# ----------------------------------------------------------------------------------
# S0: loosely constrained
# ----------------------------------------------------------------------------------
def _bottle() -> ObjectDesign:
    # 500 ml PET water bottle: Ø65 x 210 mm, 28 mm neck finish with a Ø30 x 18 mm cap;
    # full: 500 g water + ~20 g PET = 0.52 kg.
    return ObjectDesign(
        id="bottle", name="water bottle", object_set="S0", mass_kg=0.52,
        parts=(
            PartDesign("body", [cylinder(32.5, 160, at=(0, 0, 80))], usage=True),
            PartDesign("shoulder", [ellipsoid((32.5, 32.5, 32), at=(0, 0, 158))]),
            PartDesign("neck", [cylinder(13, 15, at=(0, 0, 187.5))]),
            PartDesign("cap", [cylinder(15, 18, at=(0, 0, 201))]),
        ),
        color_rgba=(0.55, 0.78, 0.95, 1.0),
        source="500 ml PET water bottle, Ø65 x 210 mm, Ø30 mm cap, 0.52 kg full",
        usage_note="the cylindrical body is where one holds a bottle; the cap and neck are left free",
    )


def _bowl() -> ObjectDesign:
    # Stoneware cereal bowl Ø150 x 60 mm, 4.5 mm wall, Ø88 mm foot, ~0.30 kg.
    # Wall: a cone from r=40 mm at z=4 to r=75 mm at z=60 (centreline), in two rings.
    r0, z0, r1, z1 = 40.0, 4.0, 75.0, 60.0
    rm, zm = 0.5 * (r0 + r1), 0.5 * (z0 + z1)
    tilt = math.degrees(math.atan2(r1 - r0, z1 - z0))
    half_slant = 0.5 * math.hypot(r1 - r0, z1 - z0)
    lower = ring_of_boxes((0, 0, 0.5 * (z0 + zm)), 0.5 * (r0 + rm), 4.5, half_slant + 2.0, 24, tilt_deg=tilt)
    upper = ring_of_boxes((0, 0, 0.5 * (zm + z1)), 0.5 * (rm + r1), 4.5, half_slant + 2.0, 24, tilt_deg=tilt)
    return ObjectDesign(
        id="bowl", name="bowl", object_set="S0", mass_kg=0.30,
        parts=(
            PartDesign("bottom", [cylinder(44, 6, at=(0, 0, 3))], usage=True, material="ceramic"),
            PartDesign("lower_wall", lower, usage=True, material="ceramic"),
            PartDesign("upper_wall", upper, material="ceramic"),
        ),
        color_rgba=(0.93, 0.91, 0.85, 1.0),
        source="stoneware cereal bowl Ø150 x 60 mm, 4.5 mm wall, 0.30 kg",
        usage_note="a bowl is received from below: its outside bottom and lower wall; the rim and upper wall stay free",
    )


def _can() -> ObjectDesign:
    # 330 ml aluminium beverage can: Ø66 x 115 mm, Ø52 standing ring, Ø54 lid (202 end);
    # 13 g can + 330 g drink = 0.345 kg.
    return ObjectDesign(
        id="can", name="soda can", object_set="S0", mass_kg=0.345,
        parts=(
            PartDesign("bottom", [cylinder(26, 8, at=(0, 0, 4)), ellipsoid((33, 33, 8), at=(0, 0, 8))], material="aluminium"),
            PartDesign("body", [cylinder(33, 92, at=(0, 0, 54))], usage=True, material="aluminium"),
            PartDesign("top", [ellipsoid((33, 33, 10), at=(0, 0, 100)), cylinder(27, 11, at=(0, 0, 109.5))], material="aluminium"),
        ),
        color_rgba=(0.80, 0.10, 0.12, 1.0),
        source="330 ml aluminium beverage can, Ø66 x 115 mm, 0.345 kg full",
        usage_note="the straight cylindrical body; the necked top (drinking end) and the bottom are left free",
    )


def _cup() -> ObjectDesign:
    # Ceramic mug: Ø82 x 95 mm, 5 mm wall (24 flat segments), 6 mm bottom, D-shaped
    # handle of a Ø12 mm bar on the +x side; ~0.32 kg empty.
    wall = ring_of_boxes((0, 0, 47.5), 38.5, 5.0, 95.0, 24)
    handle = ring_of_capsules((42, 0, 50), (26, 28), 6.0, 8, plane="xz", a0_deg=-90, a1_deg=90)
    return ObjectDesign(
        id="cup", name="mug", object_set="S0", mass_kg=0.32,
        parts=(
            PartDesign("bottom", [cylinder(39, 6, at=(0, 0, 3))], material="ceramic"),
            PartDesign("wall", wall, material="ceramic"),
            PartDesign("handle", handle, usage=True, material="ceramic"),
        ),
        color_rgba=(0.20, 0.45, 0.70, 1.0),
        source="300 ml ceramic mug, Ø82 x 95 mm, 5 mm wall, 0.32 kg",
        usage_note="the handle: a mug is offered so the receiver can take it by the handle",
    )


def _dispenser() -> ObjectDesign:
    # 250 ml liquid-soap pump bottle: Ø60 x 140 mm body, collar Ø28, pump head Ø28
    # with a 45 mm nozzle along +x, 195 mm tall; ~0.30 kg full.
    return ObjectDesign(
        id="dispenser", name="soap dispenser", object_set="S0", mass_kg=0.30,
        parts=(
            PartDesign("body", [cylinder(30, 135, at=(0, 0, 67.5))], usage=True),
            PartDesign("shoulder", [ellipsoid((30, 30, 15), at=(0, 0, 135)), cylinder(14, 15, at=(0, 0, 152.5))]),
            PartDesign(
                "pump_head",
                [
                    cylinder(5, 22, at=(0, 0, 169)),
                    cylinder(14, 16, at=(0, 0, 187)),
                    box_along((8, 0, 189), (55, 0, 189), 10, 8),
                ],
            ),
        ),
        color_rgba=(0.95, 0.85, 0.55, 1.0),
        source="250 ml liquid-soap pump bottle, Ø60 x 195 mm with pump, 0.30 kg full",
        usage_note="the bottle body; the pump head and nozzle are what the receiver presses, so they stay free",
    )


def _eyeglasses() -> ObjectDesign:
    # Frame size 52-18-140 (ISO 8624 marking: lens width 52, bridge 18, temple 140 mm),
    # 140 mm total width, lenses 52 x 38 mm, Ø3 mm rim wire, 3 x 5 mm temples; ~28 g.
    # Resting pose: upright and open, on the bottom of both rims and the two ear-bend
    # tips, temples pointing back (-y).
    front, hinges, temples = [], [], {}
    for s, side in ((1, "right"), (-1, "left")):
        cx = 36.0 * s
        front += ring_of_capsules((cx, 0, 20.5), (26, 19), 1.5, 16, plane="xz")
        front.append(ellipsoid((25, 1.25, 18), at=(cx, 0, 20.5)))
        hinges.append(box_along((56.0 * s, 0, 32), (68.5 * s, -6, 32), 4, 6))
        temples[side] = [
            box_along((68.5 * s, -6, 32), (68.5 * s, -100, 32), 3, 5),
            capsule_between((68.5 * s, -100, 32), (68.5 * s, -128, 1.75), 1.75),
        ]
    bridge = ring_of_capsules((0, 0, 28), (12.1, 6), 1.5, 6, plane="xz", a0_deg=0, a1_deg=180)
    return ObjectDesign(
        id="eyeglasses", name="eyeglasses", object_set="S0", mass_kg=0.028,
        parts=(
            PartDesign("front", front),
            PartDesign("bridge", bridge),
            PartDesign("hinges", hinges, material="steel"),
            PartDesign("right_temple", temples["right"], usage=True),
            PartDesign("left_temple", temples["left"], usage=True),
        ),
        color_rgba=(0.10, 0.10, 0.12, 1.0),
        source="eyeglasses frame 52-18-140 (ISO 8624), 140 mm wide, 28 g",
        usage_note="the temples (arms): the receiver takes glasses by the arms, keeping fingers off the lenses",
    )


def _game_controller() -> ObjectDesign:
    # Gamepad like the Xbox Wireless Controller: ~153 x 104 x 61 mm, 0.28 kg with AA
    # batteries. Lies buttons-up on its two Ø40 mm grips.
    grips = [capsule_between((42 * s, 10, 20), (56 * s, -42, 20), 20) for s in (1, -1)]
    return ObjectDesign(
        id="game_controller", name="game controller", object_set="S0", mass_kg=0.28,
        parts=(
            PartDesign("body", [box((110, 66, 28), at=(0, 8, 38))]),
            PartDesign("grips", grips, usage=True),
            PartDesign("thumbsticks", [cylinder(9, 10, at=(-28, 14, 56)), cylinder(9, 10, at=(20, -4, 56))], material="rubber"),
        ),
        color_rgba=(0.15, 0.15, 0.17, 1.0),
        source="gamepad (Xbox Wireless Controller class), ~153 x 104 x 61 mm, 0.28 kg",
        usage_note="the two grips, where the palms hold a controller; the body with the sticks and buttons stays free",
    )


def _headphones() -> ObjectDesign:
    # Over-ear headphones (Sony WH-1000XM4 class: 254 g, Ø70 mm ear cups). Resting pose:
    # laid flat, the headband's edge and the two cups' rims on the table; headband of
    # 30 x 10 mm section on a 100 mm radius arc (16 segments) in the xy plane.
    band = ring_of_boxes((0, 0, 15), 100, 10, 30, 16, a0_deg=0, a1_deg=180)
    cups = []
    for s, side in ((1, "right"), (-1, "left")):
        cups.append(
            PartDesign(
                f"{side}_cup",
                [cylinder_between((72 * s, 0, 35), (100 * s, 0, 35), 35)],
            )
        )
        cups.append(
            PartDesign(f"{side}_cushion", [cylinder_between((60 * s, 0, 35), (72 * s, 0, 35), 33)], material="foam")
        )
    return ObjectDesign(
        id="headphones", name="headphones", object_set="S0", mass_kg=0.25,
        parts=(PartDesign("headband", band, usage=True, material="foam"), *cups),
        color_rgba=(0.25, 0.25, 0.28, 1.0),
        source="over-ear headphones (Sony WH-1000XM4 class), ~210 x 140 x 70 mm laid flat, 0.25 kg",
        usage_note="the headband: handing headphones over by the band leaves the cups free to put on",
    )


# ----------------------------------------------------------------------------------
# S1: functionally constrained
# ----------------------------------------------------------------------------------
def _binoculars() -> ObjectDesign:
    # 8x42 roof-prism binoculars: 145 mm long, Ø46 mm barrels at 68 mm spacing,
    # ~0.65 kg. Lying on both barrels, eyepieces towards -x.
    barrels, eyepieces = [], []
    for y in (34, -34):
        barrels.append(cylinder_between((-55, y, 23), (70, y, 23), 23))
        eyepieces.append(cylinder_between((-75, y, 23), (-55, y, 23), 18))
    return ObjectDesign(
        id="binoculars", name="binoculars", object_set="S1", mass_kg=0.65,
        parts=(
            PartDesign("barrels", barrels, usage=True, material="rubber"),
            PartDesign("eyepieces", eyepieces, material="rubber"),
            PartDesign(
                "bridge",
                [
                    cylinder_between((-40, 0, 30), (40, 0, 30), 9),
                    box((70, 40, 14), at=(0, 0, 32)),
                    cylinder(11, 16, at=(-48, 0, 36), axis=(0, 1, 0)),
                ],
            ),
        ),
        color_rgba=(0.12, 0.14, 0.12, 1.0),
        source="8x42 roof-prism binoculars, 145 x 114 x 47 mm, 0.65 kg",
        usage_note="the two barrels, held in both hands when using them; the eyepieces and focus bridge stay free",
    )


def _drill() -> ObjectDesign:
    # Compact 18 V cordless drill-driver with a 2 Ah slide battery: ~250 x 80 x 220 mm,
    # ~1.45 kg, standing on its battery (its stable pose); chuck towards +x.
    return ObjectDesign(
        id="drill", name="cordless drill", object_set="S1", mass_kg=1.45,
        parts=(
            PartDesign("battery", [box((110, 78, 55), at=(0, 0, 27.5))]),
            PartDesign("grip", [box_along((-12, 0, 50), (0, 0, 170), 38, 48, up=(1, 0, 0))], usage=True, material="rubber"),
            PartDesign("trigger", [box((14, 16, 30), at=(27, 0, 148))]),
            PartDesign(
                "motor_housing",
                [cylinder_between((-70, 0, 190), (95, 0, 190), 30), ellipsoid((18, 30, 30), at=(-70, 0, 190))],
            ),
            PartDesign(
                "chuck",
                [cylinder_between((95, 0, 190), (150, 0, 190), 21), cylinder_between((150, 0, 190), (160, 0, 190), 12)],
                material="steel",
            ),
        ),
        color_rgba=(0.95, 0.55, 0.10, 1.0),
        source="compact 18 V cordless drill-driver with 2 Ah battery, ~250 x 78 x 220 mm, 1.45 kg",
        usage_note="the pistol grip, which the receiver takes with the index finger at the trigger",
    )


def _hammer() -> ObjectDesign:
    # 16 oz claw hammer: Ø28 mm handle, 314 mm overall, 103 mm head (28 x 28 mm
    # section, Ø28 striking face, claw); ~0.60 kg. Lying on its side: handle along +x,
    # head along y (striking face +y, claw -y).
    return ObjectDesign(
        id="hammer", name="claw hammer", object_set="S1", mass_kg=0.60,
        parts=(
            PartDesign("handle", [capsule_between((14, 0, 14), (300, 0, 14), 14)], usage=True, material="wood"),
            PartDesign(
                "head",
                [
                    box((28, 50, 28), at=(300, 5, 14)),
                    cylinder_between((300, 30, 14), (300, 55, 14), 14),
                    box_along((300, -20, 14), (294, -48, 14), 20, 24),
                ],
                material="steel",
            ),
        ),
        color_rgba=(0.60, 0.42, 0.25, 1.0),
        source="16 oz claw hammer, ~310 mm long, 100 mm head, 0.60 kg",
        usage_note="the handle; the head (striking face and claw) must point away from the receiver",
    )


def _knife() -> ObjectDesign:
    # Kitchen utility knife: 222 mm overall, 100 x 22 x 16 mm handle, 2 mm thick blade
    # ~24 mm deep; ~90 g. Lying flat.
    return ObjectDesign(
        id="knife", name="kitchen knife", object_set="S1", mass_kg=0.09,
        parts=(
            PartDesign("handle", [box((100, 22, 16), at=(50, 0, 8))], usage=True),
            PartDesign(
                "blade",
                [box((98, 24, 2), at=(144, 1, 8)), box_along((185, 4, 8), (220, 10, 8), 14, 2)],
                material="steel",
            ),
        ),
        color_rgba=(0.15, 0.12, 0.10, 1.0),
        source="kitchen utility knife, 120 mm blade + 100 mm handle, 2 mm blade, 90 g",
        usage_note="the handle; the blade must point away from the receiver",
    )


def _pincer() -> ObjectDesign:
    # 180 mm combination pliers (DIN ISO 5746): jaws 60 mm, pivot Ø24, handles Ø14 with
    # plastic sleeves spreading to 74 mm; ~0.27 kg. Lying flat.
    return ObjectDesign(
        id="pincer", name="pliers", object_set="S1", mass_kg=0.27,
        parts=(
            PartDesign("jaws", [box((35, 20, 12), at=(137.5, 0, 7)), box((25, 12, 9), at=(167.5, 0, 7))], material="steel"),
            PartDesign("pivot", [cylinder(12, 14, at=(120, 0, 7))], material="steel"),
            PartDesign(
                "handles",
                [capsule_between((112, 6, 7), (8, 30, 7), 7), capsule_between((112, -6, 7), (8, -30, 7), 7)],
                usage=True,
                material="rubber",
            ),
        ),
        color_rgba=(0.85, 0.15, 0.15, 1.0),
        source="180 mm combination pliers (DIN ISO 5746), 0.27 kg",
        usage_note="the handles (the pliers' finger grips); the jaws must point away from the receiver",
    )


def _scissors() -> ObjectDesign:
    # 8-inch (200 mm) office scissors, closed: two stacked 2.5 mm blades, finger loops
    # of Ø7 mm plastic (thumb loop Ø21 inside, finger loop 33 x 19 inside); ~80 g.
    loops = ring_of_capsules((32, 17, 3.5), (14, 14), 3.5, 12) + ring_of_capsules((28, -20, 3.5), (20, 13), 3.5, 14)
    blades = []
    for z in (1.25, 3.75):
        blades += [box((80, 16, 2.5), at=(130, 0, z)), box_along((165, 1, z), (200, 2, z), 9, 2.5)]
    return ObjectDesign(
        id="scissors", name="scissors", object_set="S1", mass_kg=0.08,
        parts=(
            PartDesign("finger_loops", loops, usage=True),
            PartDesign("shanks", [box_along((45, 12, 2.5), (95, 2, 2.5), 7, 5), box_along((47, -15, 2.5), (95, -2, 2.5), 7, 5)]),
            PartDesign("pivot", [cylinder(5, 7, at=(95, 0, 3.5))], material="steel"),
            PartDesign("blades", blades, material="steel"),
        ),
        color_rgba=(0.10, 0.35, 0.75, 1.0),
        source="8-inch (200 mm) office scissors, 80 g",
        usage_note="the finger loops; the blades must point away from the receiver",
    )


def _screwdriver() -> ObjectDesign:
    # Slotted screwdriver 6.5 x 100 mm (ISO 2380 blade), 100 mm hexagonal-section handle
    # 28 mm across flats (32 mm across corners: it does not roll), Ø6 mm shaft, 205 mm
    # overall; ~0.10 kg. Lying on a flat of its handle; the shaft is cantilevered.
    a = 14.0  # apothem (half across flats)
    R = a / math.cos(math.radians(30))  # circumradius
    hexagon = [box((100, R, 2 * a), at=(50, 0, a), rpy_deg=(roll, 0, 0)) for roll in (0, 60, 120)]
    return ObjectDesign(
        id="screwdriver", name="screwdriver", object_set="S1", mass_kg=0.10,
        parts=(
            PartDesign("handle", hexagon, usage=True, material="rubber"),
            PartDesign("ferrule", [cylinder_between((100, 0, a), (110, 0, a), 7)]),
            PartDesign(
                "shaft",
                [cylinder_between((95, 0, a), (198, 0, a), 3), box((8, 6.5, 2), at=(201, 0, a))],
                material="steel",
            ),
        ),
        color_rgba=(0.95, 0.80, 0.10, 1.0),
        source="slotted screwdriver 6.5 x 100 mm (ISO 2380), 100 mm handle, 0.10 kg",
        usage_note="the handle; the tip must point away from the receiver",
    )


def _toothbrush() -> ObjectDesign:
    # Manual toothbrush: 190 mm, 115 x 15 x 11 mm handle, 5 mm neck, 30 x 12 mm head with
    # an 11 mm bristle block; ~20 g. Lying on its back, bristles up.
    return ObjectDesign(
        id="toothbrush", name="toothbrush", object_set="S1", mass_kg=0.02,
        parts=(
            PartDesign("handle", [box((115, 15, 11), at=(57.5, 0, 5.5))], usage=True, material="rubber"),
            PartDesign("neck", [box((49, 7, 5), at=(137.5, 0, 2.5))]),
            PartDesign("head", [box((30, 12, 5), at=(175, 0, 2.5))]),
            PartDesign("bristles", [box((26, 10, 11), at=(175, 0, 10.5))]),
        ),
        color_rgba=(0.30, 0.75, 0.65, 1.0),
        source="manual toothbrush, 190 mm, 20 g",
        usage_note="the handle; the head with the bristles stays clear of the receiver's fingers",
    )


S0_IDS: tuple[str, ...] = ("bottle", "bowl", "can", "cup", "dispenser", "eyeglasses", "game_controller", "headphones")
S1_IDS: tuple[str, ...] = ("binoculars", "drill", "hammer", "knife", "pincer", "scissors", "screwdriver", "toothbrush")
OBJECT_IDS: tuple[str, ...] = S0_IDS + S1_IDS

_BUILDERS = {
    "bottle": _bottle, "bowl": _bowl, "can": _can, "cup": _cup, "dispenser": _dispenser,
    "eyeglasses": _eyeglasses, "game_controller": _game_controller, "headphones": _headphones,
    "binoculars": _binoculars, "drill": _drill, "hammer": _hammer, "knife": _knife,
    "pincer": _pincer, "scissors": _scissors, "screwdriver": _screwdriver, "toothbrush": _toothbrush,
}

DESIGNS: dict[str, ObjectDesign] = {oid: _BUILDERS[oid]() for oid in OBJECT_IDS}
for _oid, _d in DESIGNS.items():
    assert _d.id == _oid, _oid
