"""Writes models/hand/: the simulated receiver's hand, generated from the open hand model.

One URDF per side. The palm is the root link (the station welds it at the sampled wrist
pose); every finger segment is a link with a capsule for collision and its piece of the
hand model's skinned mesh (rest pose, rigidly attached) as visual. Each joint keeps the
hand model's anatomical decomposition R = Rot(e_flex, flex) Rot(e_abd, abd) Rot(e_twist, twist):
a revolute joint for flexion everywhere, a second one for abduction at the finger MCPs
and the thumb's CMC and MCP; twist (passive, a few degrees) is left out. Joint limits are
the hand model's anatomical ones; every joint has a transmission so Drake makes actuators.

Masses: segments as solid capsules of soft tissue and bone, 1100 kg/m^3 (the density of
the hand, Dempster 1955 as tabulated by Winter, "Biomechanics and Motor Control").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from handover.hand import skeleton as sk
from handover.hand.limits import LIMITS_RAD
from handover.hand.model import get_hand_model
from handover.meshio import obj_text
from handover.perception.hand_segmentation import SKIN_RGBA
from handover.types import Hand

TISSUE_DENSITY_KG_M3 = 1100.0
TWO_DOF_JOINTS = (1, 4, 7, 10, 13, 14)  # finger MCPs, thumb CMC and MCP
# Finger joint strength: a few N m at the MCP, less distally (grip studies put a finger's
# flexion torque at the MCP around 1-3 N m); the PD gains give a soft, human-like hold.
JOINT_EFFORT_NM = {"mcp": 1.5, "pip": 0.8, "dip": 0.5, "cmc": 2.0, "ip": 0.6}
SKIN_COLOR = " ".join(f"{c:g}" for c in SKIN_RGBA)  # the colour hand perception segments


@dataclass(frozen=True)
class ReceiverJoint:
    name: str  # e.g. "index_mcp_flex"
    hand_joint: int  # 1..15, MANO order
    dof: int  # 0 flexion, 1 abduction (index into the anatomical angles)


def receiver_joints() -> list[ReceiverJoint]:
    """The simulated hand's joints in the order of its positions (URDF order)."""
    joints = []
    for j in range(1, sk.NUM_JOINTS):
        joints.append(ReceiverJoint(f"{sk.JOINT_NAMES[j]}_flex", j, 0))
        if j in TWO_DOF_JOINTS:
            joints.append(ReceiverJoint(f"{sk.JOINT_NAMES[j]}_abd", j, 1))
    return joints


def urdf_path(models_dir: Path, side: Hand | str) -> Path:
    return models_dir / "hand" / f"receiver_{Hand(side).value}.urdf"


def _fmt(v) -> str:
    return " ".join(f"{float(x):.6g}" for x in v)


def _rpy_z_to(v: np.ndarray) -> tuple[float, float, float]:
    """rpy that turns +z onto the unit vector v (URDF: R = Rz(y) Ry(p) Rx(r))."""
    v = v / np.linalg.norm(v)
    pitch = math.atan2(math.hypot(v[0], v[1]), v[2])
    yaw = math.atan2(v[1], v[0])
    return 0.0, pitch, yaw


def _capsule_inertia(m: float, r: float, length: float) -> tuple[float, float]:
    # Solid cylinder approximation (about the centre): transverse, axial.
    return m * (3 * r * r + length * length) / 12.0, m * r * r / 2.0


def _axes_for_side(side: Hand) -> np.ndarray:
    """Anatomical axes (16, 3, 3) [e_flex, e_abd, e_twist] of this side's rest hand.

    A mirror M turns a rotation about e by +a into one about M e by -a; the left hand's
    axes are -M e so that the same angles mean the same motion on both hands.
    """
    axes = sk.anatomical_axes()
    if side == Hand.LEFT:
        axes = -(sk.MIRROR_Y @ axes)
    return axes


def _mesh_pieces(side: Hand) -> tuple[np.ndarray, np.ndarray, dict[int, tuple[np.ndarray, np.ndarray]]]:
    """Rest joints (16, 3), tips (5, 3) and, per part (0 palm, j segment), its mesh piece."""
    import torch

    model = get_hand_model(side)
    with torch.no_grad():
        out = model.forward(torch.zeros(1, 16, 3, dtype=torch.float64))
    vertices = out.vertices[0].numpy()
    joints = out.joints[0].numpy()
    tips = out.keypoints[0].numpy()[16:]
    faces = np.asarray(model.faces)
    part = np.asarray(model.part_ids)
    face_part = part[faces[:, 0]]  # a face goes with its first vertex's part
    pieces = {}
    for p in range(16):
        f = faces[face_part == p]
        used = np.unique(f)
        remap = -np.ones(len(vertices), dtype=int)
        remap[used] = np.arange(len(used))
        pieces[p] = (vertices[used], remap[f])
    return joints, tips, pieces


def _segment_end(j: int, joints: np.ndarray, tips: np.ndarray) -> np.ndarray:
    children = [c for c, parent in enumerate(sk.PARENTS) if parent == j]
    if children:
        return joints[children[0]]
    digit = next(name for name, ids in sk.DIGIT_JOINTS.items() if j in ids)
    return tips[sk.TIP_ORDER.index(digit)]


def _effort(j: int) -> float:
    name = sk.JOINT_NAMES[j].split("_")[1]
    return JOINT_EFFORT_NM[name]


def build(side: Hand | str) -> tuple[str, dict[str, str]]:
    """The URDF text and the OBJ files (name -> text) of one side's receiver hand."""
    side = Hand(side)
    joints, tips, pieces = _mesh_pieces(side)
    axes = _axes_for_side(side)
    skel = sk.build_skeleton()
    radii = {}
    for d in skel.digits.values():
        for jid, r in zip(d.joint_ids, d.radii_m):
            radii[jid] = r
    meshes: dict[str, str] = {}
    prefix = f"receiver_{side.value}"
    lines = [
        '<?xml version="1.0"?>',
        f"<!-- Generated by `python -m handover.modelgen` from handover.hand; do not edit. The {side.value} hand",
        "     of the simulated receiver: palm root, a link per phalanx, capsules for contact. -->",
        f'<robot name="{prefix}" xmlns:drake="http://drake.mit.edu">',
    ]
    # Palm: a box around the palm's piece of the mesh (rest frame = palm link frame).
    palm_v, palm_f = pieces[0]
    lo, hi = palm_v.min(axis=0), palm_v.max(axis=0)
    center, size = (lo + hi) / 2, (hi - lo) * np.array([0.95, 0.92, 0.8])
    meshes[f"{prefix}_palm.obj"] = obj_text(palm_v, palm_f, ["generated by handover.modelgen (receiver hand)"])
    # Contact on the palm's own surface: the convex hull of its mesh piece (a box around
    # it stood up to a centimetre proud of the skin at its corners, where the robot, which
    # plans against the skin, then met it).
    hull = trimesh.Trimesh(palm_v, palm_f, process=False).convex_hull
    meshes[f"{prefix}_palm_hull.obj"] = obj_text(np.asarray(hull.vertices), np.asarray(hull.faces),
                                                ["generated by handover.modelgen (receiver hand): convex hull of the palm"])
    palm_mass = TISSUE_DENSITY_KG_M3 * float(np.prod(size)) * 0.8
    lines += [
        '  <link name="palm">',
        f'    <inertial><origin xyz="{_fmt(center)}"/><mass value="{palm_mass:.4g}"/>'
        f'<inertia ixx="{palm_mass * (size[1]**2 + size[2]**2) / 12:.4g}" ixy="0" ixz="0" '
        f'iyy="{palm_mass * (size[0]**2 + size[2]**2) / 12:.4g}" iyz="0" izz="{palm_mass * (size[0]**2 + size[1]**2) / 12:.4g}"/></inertial>',
        f'    <visual><geometry><mesh filename="package://handover_models/hand/meshes/{prefix}_palm.obj"/></geometry>'
        f'<material name="skin"><color rgba="{SKIN_COLOR}"/></material></visual>',
        f'    <collision name="palm"><geometry><mesh filename="package://handover_models/hand/meshes/{prefix}_palm_hull.obj">'
        '<drake:declare_convex/></mesh></geometry></collision>',
        "  </link>",
    ]
    for rj in receiver_joints():  # parents come before children in this order
        j = rj.hand_joint
        parent_j = sk.PARENTS[j]
        # Every link frame is parallel to the palm's rest frame and sits on its joint.
        link = f"seg_{sk.JOINT_NAMES[j]}"
        two_dof = j in TWO_DOF_JOINTS
        if rj.dof == 0:
            parent_link = "palm" if parent_j == 0 else f"seg_{sk.JOINT_NAMES[parent_j]}"
            offset = joints[j] - (joints[parent_j] if parent_j > 0 else 0.0)
            child = f"{link}_flexed" if two_dof else link
        else:
            parent_link, offset, child = f"{link}_flexed", np.zeros(3), link
        lower, upper = LIMITS_RAD[j, rj.dof]
        axis = axes[j][:, rj.dof]
        if child.endswith("_flexed"):
            # The body between flexion and abduction: tiny, so it adds nothing visible.
            lines += [
                f'  <link name="{child}"><inertial><mass value="1e-4"/>'
                '<inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"/></inertial></link>'
            ]
        else:
            end = _segment_end(j, joints, tips)
            bone = end - joints[j]
            length = float(np.linalg.norm(bone))
            r = radii[j] * 0.95
            mass = TISSUE_DENSITY_KG_M3 * math.pi * r * r * (length + 4.0 / 3.0 * r)
            i_t, i_a = _capsule_inertia(mass, r, length)
            mid = bone / 2
            seg_v, seg_f = pieces[j]
            meshes[f"{prefix}_{sk.JOINT_NAMES[j]}.obj"] = obj_text(seg_v - joints[j], seg_f, ["generated by handover.modelgen (receiver hand)"])
            rpy = _rpy_z_to(bone)
            lines += [
                f'  <link name="{link}">',
                f'    <inertial><origin xyz="{_fmt(mid)}" rpy="{_fmt(rpy)}"/><mass value="{mass:.4g}"/>'
                f'<inertia ixx="{i_t:.4g}" ixy="0" ixz="0" iyy="{i_t:.4g}" iyz="0" izz="{i_a:.4g}"/></inertial>',
                f'    <visual><geometry><mesh filename="package://handover_models/hand/meshes/{prefix}_{sk.JOINT_NAMES[j]}.obj"/>'
                f'</geometry><material name="skin"><color rgba="{SKIN_COLOR}"/></material></visual>',
                f'    <collision name="{sk.JOINT_NAMES[j]}"><origin xyz="{_fmt(mid)}" rpy="{_fmt(rpy)}"/>'
                f'<geometry><capsule radius="{r:.5g}" length="{max(length - 2 * r, 1e-3):.5g}"/></geometry>'
                "<drake:proximity_properties><drake:mu_dynamic value=\"0.9\"/><drake:mu_static value=\"1.0\"/>"
                "</drake:proximity_properties></collision>",
                "  </link>",
            ]
        lines += [
            f'  <joint name="{rj.name}" type="revolute">',
            f'    <parent link="{parent_link}"/><child link="{child}"/>',
            f'    <origin xyz="{_fmt(offset)}" rpy="0 0 0"/><axis xyz="{_fmt(axis)}"/>',
            f'    <limit lower="{lower:.6g}" upper="{upper:.6g}" effort="{_effort(j)}" velocity="6.0"/>',
            '    <dynamics damping="0.01"/>',
            "  </joint>",
            f'  <transmission name="{rj.name}_transmission"><type>transmission_interface/SimpleTransmission</type>'
            f'<joint name="{rj.name}"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>'
            f'<actuator name="{rj.name}_muscle"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>',
        ]
    lines += [
        # The whole hand is one body of the receiver: its segments may touch each other.
        '  <drake:collision_filter_group name="hand">',
        '    <drake:member link="palm"/>',
        *[f'    <drake:member link="seg_{sk.JOINT_NAMES[j]}"/>' for j in range(1, sk.NUM_JOINTS)],
        '    <drake:ignored_collision_filter_group name="hand"/>',
        "  </drake:collision_filter_group>",
        "</robot>",
        "",
    ]
    return "\n".join(lines), meshes


def write(models_dir: Path) -> list[Path]:
    out = models_dir / "hand"
    (out / "meshes").mkdir(parents=True, exist_ok=True)
    written = []
    for side in Hand:
        urdf, meshes = build(side)
        for name, text in meshes.items():
            path = out / "meshes" / name
            path.write_text(text)
            written.append(path)
        path = urdf_path(models_dir, side)
        path.write_text(urdf)
        written.append(path)
    return written
