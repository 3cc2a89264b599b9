"""Writes models/ur5e/: a UR5e URDF from Universal Robots' published parameters.

Facts used (they carry over; the files are our own):
- DH table and link masses / centres of mass: Universal Robots, "DH parameters for
  calculations of kinematics and dynamics" (support article), UR5e column.
- Inertia tensors about the centres of mass, in the DH link frames: the
  `physical_parameters.yaml` of Universal Robots' ROS 2 description (ur5e).
- Joint limits, speeds and torques: UR5e technical specifications (±360° every joint,
  the elbow software-limited to ±180° in ROS set-ups; 180°/s; 150/150/150/28/28/28 N m).
- Frame convention (base_link, base, tool0, flange): Universal Robots' ROS description.
  Each link frame sits on its joint axis, so a child frame is
  X_parent_child = Tx(a_{i-1}) Rx(alpha_{i-1}) Tz(d_i) Rz(q_i), the modified-DH form of
  the standard table; `base_link` is the DH base turned pi about z.

Visual meshes are built from the same cylinders as the collision geometry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from handover.meshio import obj_text

# Universal Robots' DH table for the UR5e (standard convention), metres and radians.
DH_A_M = (0.0, -0.425, -0.3922, 0.0, 0.0, 0.0)
DH_D_M = (0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996)
DH_ALPHA_RAD = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)
LINK_MASSES_KG = (3.761, 8.058, 2.846, 1.37, 1.3, 0.365)
# Centres of mass in the DH frames (UR's article).
COM_DH_M = (
    (0.0, -0.02561, 0.00193),
    (0.2125, 0.0, 0.11336),
    (0.15, 0.0, 0.0265),
    (0.0, -0.0018, 0.01634),
    (0.0, 0.0018, 0.01634),
    (0.0, 0.0, -0.001159),
)
# Inertia tensors about the COM, DH frame axes: (ixx, ixy, ixz, iyy, iyz, izz), kg m^2.
INERTIA_DH = (
    (0.00700210, 0.00000073, -0.00001053, 0.00648091, 0.00049994, 0.00657286),
    (0.01505885, -0.00005400, 0.00000563, 0.33388086, -0.00000181, 0.33247207),
    (0.00399632, -0.00001365, 0.00137272, 0.07879254, -0.00000660, 0.07848510),
    (0.00165491, -0.00000282, -0.00000438, 0.00135962, 0.00010157, 0.00126279),
    (0.00135617, -0.00000274, 0.00000444, 0.00127827, -0.00005048, 0.00096614),
    (0.00018694, 0.00000006, -0.00000017, 0.00018908, -0.00000092, 0.00025756),
)
BASE_MASS_KG = 4.0
JOINT_NAMES = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
LINK_NAMES = ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link")
JOINT_LIMITS_RAD = (2 * math.pi, 2 * math.pi, math.pi, 2 * math.pi, 2 * math.pi, 2 * math.pi)
JOINT_VELOCITY_LIMIT_RAD_S = (math.pi,) * 6
JOINT_EFFORT_LIMIT_NM = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
MAX_REACH_M = 0.85


@dataclass(frozen=True)
class Cylinder:
    """A cylinder in a link frame: centre, unit axis, radius, length."""

    center: tuple[float, float, float]
    axis: str  # "x", "y" or "z"
    radius: float
    length: float


# Geometry in each link's own frame (z = its joint axis). Radii from the UR5e's
# published outline drawing (base Ø149 mm, joint housings Ø ~120/100/90 mm).
LINK_GEOMETRY: dict[str, tuple[Cylinder, ...]] = {
    "base_link": (Cylinder((0, 0, 0.045), "z", 0.075, 0.09),),
    "shoulder_link": (Cylinder((0, 0, -0.005), "z", 0.06, 0.135),),
    "upper_arm_link": (
        Cylinder((0, 0, 0.125), "z", 0.06, 0.13),
        Cylinder((-0.2125, 0, 0.138), "x", 0.045, 0.31),
    ),
    "forearm_link": (
        Cylinder((0, 0, 0.07), "z", 0.05, 0.23),
        Cylinder((-0.195, 0, 0.007), "x", 0.038, 0.29),
    ),
    "wrist_1_link": (Cylinder((0, 0, -0.06), "z", 0.045, 0.21),),
    "wrist_2_link": (Cylinder((0, 0, -0.005), "z", 0.045, 0.1),),
    "wrist_3_link": (
        Cylinder((0, 0, -0.031), "z", 0.045, 0.047),
        Cylinder((0, 0, -0.004), "z", 0.0315, 0.008),
    ),
}
LINK_COLORS = {
    "base_link": "0.55 0.6 0.65 1",
    "shoulder_link": "0.38 0.66 0.85 1",
    "upper_arm_link": "0.75 0.77 0.8 1",
    "forearm_link": "0.75 0.77 0.8 1",
    "wrist_1_link": "0.38 0.66 0.85 1",
    "wrist_2_link": "0.38 0.66 0.85 1",
    "wrist_3_link": "0.2 0.2 0.22 1",
}


def _rx(alpha: float) -> np.ndarray:
    c, s = math.cos(alpha), math.sin(alpha)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _axis_rotation_rpy(axis: str) -> tuple[float, float, float]:
    """rpy turning a z-aligned cylinder onto the named axis."""
    return {"z": (0.0, 0.0, 0.0), "x": (0.0, math.pi / 2, 0.0), "y": (math.pi / 2, 0.0, 0.0)}[axis]


def joint_origins() -> list[tuple[tuple[float, float, float], tuple[float, float, float]]]:
    """(xyz, rpy) of each joint in its parent link frame (modified-DH form)."""
    origins = []
    for i in range(6):
        a_prev = DH_A_M[i - 1] if i > 0 else 0.0
        alpha_prev = DH_ALPHA_RAD[i - 1] if i > 0 else 0.0
        # Tx(a) Rx(alpha) Tz(d) = translation (a, Rx(alpha) [0,0,d]) then rotation Rx(alpha).
        p = np.array([a_prev, 0.0, 0.0]) + _rx(alpha_prev) @ np.array([0.0, 0.0, DH_D_M[i]])
        origins.append((tuple(float(round(v, 12)) for v in p), (alpha_prev, 0.0, 0.0)))
    return origins


def com_and_inertia_in_link(i: int) -> tuple[np.ndarray, np.ndarray]:
    """COM and inertia (about the COM) of link i in its URDF link frame.

    The published values are in the standard-DH frame i, which is the URDF frame i
    followed by Tx(a_i) Rx(alpha_i).
    """
    R = _rx(DH_ALPHA_RAD[i])
    p = np.array([DH_A_M[i], 0.0, 0.0]) + R @ np.array(COM_DH_M[i])
    ixx, ixy, ixz, iyy, iyz, izz = INERTIA_DH[i]
    I_dh = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    return p, R @ I_dh @ R.T


def _fmt(v) -> str:
    return " ".join(f"{float(x):.10g}" for x in v)


def _cylinder_mesh(c: Cylinder) -> trimesh.Trimesh:
    m = trimesh.creation.cylinder(radius=c.radius, height=c.length, sections=40)
    R = {"z": np.eye(3), "x": trimesh.transformations.rotation_matrix(math.pi / 2, [0, 1, 0])[:3, :3],
         "y": trimesh.transformations.rotation_matrix(math.pi / 2, [1, 0, 0])[:3, :3]}[c.axis]
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = c.center
    m.apply_transform(T)
    return m


def _geometry_xml(link: str) -> str:
    out = []
    out.append(
        f'    <visual>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n'
        f'      <geometry><mesh filename="package://handover_models/ur5e/meshes/{link}.obj"/></geometry>\n'
        f'      <material name="{link}_color"><color rgba="{LINK_COLORS[link]}"/></material>\n    </visual>'
    )
    for k, c in enumerate(LINK_GEOMETRY[link]):
        out.append(
            f'    <collision name="{link}_collision_{k}">\n'
            f'      <origin xyz="{_fmt(c.center)}" rpy="{_fmt(_axis_rotation_rpy(c.axis))}"/>\n'
            f'      <geometry><cylinder radius="{c.radius}" length="{c.length}"/></geometry>\n    </collision>'
        )
    return "\n".join(out)


def urdf_text() -> str:
    lines = [
        '<?xml version="1.0"?>',
        "<!-- Generated by `python -m handover.modelgen`; do not edit. UR5e from Universal Robots'",
        "     published DH, mass and inertia tables (see handover/modelgen/ur5e.py). -->",
        '<robot name="ur5e" xmlns:drake="http://drake.mit.edu">',
        # base_link and shoulder_link touch through the massless base_link_inertia.
        '  <drake:collision_filter_group name="base_and_shoulder">',
        '    <drake:member link="base_link"/>',
        '    <drake:member link="shoulder_link"/>',
        '    <drake:ignored_collision_filter_group name="base_and_shoulder"/>',
        "  </drake:collision_filter_group>",
        '  <link name="base_link">',
        "    <inertial>",
        '      <origin xyz="0 0 0.03" rpy="0 0 0"/>',
        f'      <mass value="{BASE_MASS_KG}"/>',
        '      <inertia ixx="0.0061" ixy="0" ixz="0" iyy="0.0061" iyz="0" izz="0.0113"/>',
        "    </inertial>",
        _geometry_xml("base_link"),
        "  </link>",
        # base_link_inertia is the DH base frame; UR's ROS description turns it pi about z.
        '  <link name="base_link_inertia"/>',
        '  <joint name="base_link-base_link_inertia" type="fixed">',
        '    <parent link="base_link"/><child link="base_link_inertia"/>',
        f'    <origin xyz="0 0 0" rpy="0 0 {math.pi:.12g}"/>',
        "  </joint>",
    ]
    parent = "base_link_inertia"
    for i, (xyz, rpy) in enumerate(joint_origins()):
        link = LINK_NAMES[i]
        com, inertia = com_and_inertia_in_link(i)
        lines += [
            f'  <link name="{link}">',
            "    <inertial>",
            f'      <origin xyz="{_fmt(com)}" rpy="0 0 0"/>',
            f'      <mass value="{LINK_MASSES_KG[i]}"/>',
            f'      <inertia ixx="{inertia[0,0]:.10g}" ixy="{inertia[0,1]:.10g}" ixz="{inertia[0,2]:.10g}" '
            f'iyy="{inertia[1,1]:.10g}" iyz="{inertia[1,2]:.10g}" izz="{inertia[2,2]:.10g}"/>',
            "    </inertial>",
            _geometry_xml(link),
            "  </link>",
            f'  <joint name="{JOINT_NAMES[i]}" type="revolute">',
            f'    <parent link="{parent}"/><child link="{link}"/>',
            f'    <origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy)}"/>',
            '    <axis xyz="0 0 1"/>',
            f'    <limit lower="{-JOINT_LIMITS_RAD[i]:.12g}" upper="{JOINT_LIMITS_RAD[i]:.12g}" '
            f'effort="{JOINT_EFFORT_LIMIT_NM[i]}" velocity="{JOINT_VELOCITY_LIMIT_RAD_S[i]:.12g}"/>',
            '    <dynamics damping="0.0" friction="0.0"/>',
            "  </joint>",
            f'  <transmission name="{JOINT_NAMES[i]}_transmission">',
            "    <type>transmission_interface/SimpleTransmission</type>",
            f'    <joint name="{JOINT_NAMES[i]}"><hardwareInterface>hardware_interface/PositionJointInterface</hardwareInterface></joint>',
            f'    <actuator name="{JOINT_NAMES[i]}_motor"><mechanicalReduction>1</mechanicalReduction></actuator>',
            "  </transmission>",
        ]
        parent = link
    lines += [
        # `base` is the frame the UR controller reports poses in (base_link turned pi).
        '  <link name="base"/>',
        '  <joint name="base_link-base_fixed_joint" type="fixed">',
        f'    <parent link="base_link"/><child link="base"/><origin xyz="0 0 0" rpy="0 0 {math.pi:.12g}"/>',
        "  </joint>",
        '  <link name="flange"/>',
        '  <joint name="wrist_3-flange" type="fixed">',
        f'    <parent link="wrist_3_link"/><child link="flange"/><origin xyz="0 0 0" rpy="0 {-math.pi/2:.12g} {-math.pi/2:.12g}"/>',
        "  </joint>",
        # tool0 coincides with wrist_3_link: z out of the flange face (the DH frame 6).
        '  <link name="tool0"/>',
        '  <joint name="flange-tool0" type="fixed">',
        f'    <parent link="flange"/><child link="tool0"/><origin xyz="0 0 0" rpy="{math.pi/2:.12g} 0 {math.pi/2:.12g}"/>',
        "  </joint>",
        "</robot>",
        "",
    ]
    return "\n".join(lines)


def write(models_dir: Path) -> list[Path]:
    out_dir = models_dir / "ur5e"
    (out_dir / "meshes").mkdir(parents=True, exist_ok=True)
    written = []
    for link, cylinders in LINK_GEOMETRY.items():
        mesh = trimesh.util.concatenate([_cylinder_mesh(c) for c in cylinders])
        path = out_dir / "meshes" / f"{link}.obj"
        path.write_text(obj_text(mesh.vertices, mesh.faces, ["generated by handover.modelgen"]))
        written.append(path)
    urdf = out_dir / "ur5e.urdf"
    urdf.write_text(urdf_text())
    written.append(urdf)
    return written


# The DH base frame in base_link: turned pi about z (as Universal Robots' URDFs have it).
X_BASE_LINK_DH = np.diag([-1.0, -1.0, 1.0, 1.0])


def dh_link_transform(i: int, q: float) -> np.ndarray:
    """Standard DH: frame i+1 in frame i, Rz(q) Tz(d) Tx(a) Rx(alpha), for joint i (0-based)."""
    ct, st = math.cos(q), math.sin(q)
    ca, sa = math.cos(DH_ALPHA_RAD[i]), math.sin(DH_ALPHA_RAD[i])
    return np.array(
        [
            [ct, -st * ca, st * sa, DH_A_M[i] * ct],
            [st, ct * ca, -ct * sa, DH_A_M[i] * st],
            [0, sa, ca, DH_D_M[i]],
            [0, 0, 0, 1],
        ]
    )


def dh_forward_kinematics(q: np.ndarray) -> np.ndarray:
    """X_{base_link, tool0} from the standard DH table (4x4), for checking the URDF."""
    X = X_BASE_LINK_DH.copy()
    for i in range(6):
        X = X @ dh_link_transform(i, float(q[i]))
    return X
