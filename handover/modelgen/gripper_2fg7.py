"""Writes models/onrobot_2fg7/: the OnRobot 2FG7 parallel gripper, one URDF per mounting.

Facts from OnRobot's 2FG7 datasheet and user manual (they carry over; the files are
our own): 38 mm total stroke (19 mm a finger), external grip about 35-73 mm with the
fingertips mounted facing outward and about 1-39 mm facing inward, body about
90 x 71 x 117 mm, fingertips about 19 x 32 x 45 mm, flange to fingertip about 162 mm,
grip force 20-140 N, mass about 1.1-1.3 kg.

Frames: `gripper_base` is bolted to the UR5e's `tool0` (z out of the flange).
x is the closing axis (the left finger sits at +x and moves towards -x).
`tcp` lies midway between the fingertips, at half the fingertip length.
Both fingers have actuators (transmissions); the station's controller drives them
symmetrically, as the 2FG7's single motor does through its linkage.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from handover.types import FingerMounting

BODY_SIZE_M = (0.090, 0.071, 0.117)
FINGERTIP_SIZE_M = (0.019, 0.032, 0.045)
FLANGE_TO_FINGERTIP_M = BODY_SIZE_M[2] + FINGERTIP_SIZE_M[2]  # 0.162
FINGER_STROKE_M = 0.019  # per finger; 38 mm total
BODY_MASS_KG = 1.0
FINGER_MASS_KG = 0.1
GRIP_FORCE_RANGE_N = (20.0, 140.0)
TCP_OFFSET_M = BODY_SIZE_M[2] + FINGERTIP_SIZE_M[2] / 2  # flange to the middle of the fingertips
# Rubber-faced aluminium fingertips; compliant hydroelastic pads so that a grip is a
# contact patch that resists twisting, as a real fingertip does.
PAD_FRICTION = 1.0
# The finger drive (motor, gearing, lead screw) reflects ~2 kg onto each finger's travel:
# rotor inertia x gear ratio^2. Assumed order of magnitude for a small geared drive.
ROTOR_INERTIA_KG_M2 = 2.0e-6
GEAR_RATIO_RAD_PER_M = 1000.0
PAD_HYDROELASTIC_MODULUS_PA = 5.0e7  # a thin rubber face on aluminium: stiff overall


@dataclass(frozen=True)
class MountingGeometry:
    min_width_m: float
    max_width_m: float


MOUNTINGS = {
    FingerMounting.OUTWARD: MountingGeometry(0.035, 0.073),
    FingerMounting.INWARD: MountingGeometry(0.001, 0.039),
}


def mounting_geometry(mounting: FingerMounting | str) -> MountingGeometry:
    try:
        return MOUNTINGS[FingerMounting(mounting)]
    except ValueError:
        valid = ", ".join(m.value for m in FingerMounting)
        raise ValueError(f"unknown 2FG7 finger mounting {mounting!r}; valid mountings: {valid}") from None


def urdf_path(models_dir: Path, mounting: FingerMounting | str) -> Path:
    return models_dir / "onrobot_2fg7" / f"onrobot_2fg7_{FingerMounting(mounting).value}.urdf"


def _box_inertia(m: float, size) -> tuple[float, float, float]:
    x, y, z = size
    return (m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12)


def urdf_text(mounting: FingerMounting | str) -> str:
    geometry = mounting_geometry(mounting)
    mounting = FingerMounting(mounting)
    bx, by, bz = BODY_SIZE_M
    fx, fy, fz = FINGERTIP_SIZE_M
    ib = _box_inertia(BODY_MASS_KG, BODY_SIZE_M)
    iff = _box_inertia(FINGER_MASS_KG, FINGERTIP_SIZE_M)
    # At zero joint travel the fingers are fully open: inner faces max_width apart.
    tip_x = geometry.max_width_m / 2 + fx / 2
    tip_z = bz + fz / 2

    def finger(side: str, sign: int) -> str:
        return f"""  <link name="{side}_finger">
    <inertial>
      <origin xyz="{sign * tip_x:.6g} 0 {tip_z:.6g}" rpy="0 0 0"/>
      <mass value="{FINGER_MASS_KG}"/>
      <inertia ixx="{iff[0]:.6g}" ixy="0" ixz="0" iyy="{iff[1]:.6g}" iyz="0" izz="{iff[2]:.6g}"/>
    </inertial>
    <visual>
      <origin xyz="{sign * tip_x:.6g} 0 {tip_z:.6g}" rpy="0 0 0"/>
      <geometry><box size="{fx} {fy} {fz}"/></geometry>
      <material name="fingertip"><color rgba="0.15 0.15 0.15 1"/></material>
    </visual>
    <collision name="{side}_fingertip">
      <origin xyz="{sign * tip_x:.6g} 0 {tip_z:.6g}" rpy="0 0 0"/>
      <geometry><box size="{fx} {fy} {fz}"/></geometry>
      <drake:proximity_properties>
        <drake:compliant_hydroelastic/>
        <drake:hydroelastic_modulus value="{PAD_HYDROELASTIC_MODULUS_PA:g}"/>
        <drake:mesh_resolution_hint value="0.002"/>
        <drake:hunt_crossley_dissipation value="3.0"/>
        <drake:relaxation_time value="0.01"/>
        <drake:mu_dynamic value="{PAD_FRICTION}"/>
        <drake:mu_static value="{PAD_FRICTION}"/>
      </drake:proximity_properties>
    </collision>
  </link>
  <joint name="{side}_finger_joint" type="prismatic">
    <parent link="gripper_base"/><child link="{side}_finger"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="{-sign} 0 0"/>
    <limit lower="0" upper="{FINGER_STROKE_M}" effort="{GRIP_FORCE_RANGE_N[1]}" velocity="0.45"/>
    <dynamics damping="2.0"/>
  </joint>
  <transmission name="{side}_finger_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="{side}_finger_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="{side}_finger_motor">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:rotor_inertia value="{ROTOR_INERTIA_KG_M2:g}"/>
      <drake:gear_ratio value="{GEAR_RATIO_RAD_PER_M:g}"/>
    </actuator>
  </transmission>
"""

    return f"""<?xml version="1.0"?>
<!-- Generated by `python -m handover.modelgen`; do not edit. OnRobot 2FG7 with the
     fingertips mounted {mounting.value}: external grip {geometry.min_width_m * 1000:.0f}-{geometry.max_width_m * 1000:.0f} mm. -->
<robot name="onrobot_2fg7_{mounting.value}" xmlns:drake="http://drake.mit.edu">
  <link name="gripper_base">
    <inertial>
      <origin xyz="0 0 {bz / 2:.6g}" rpy="0 0 0"/>
      <mass value="{BODY_MASS_KG}"/>
      <inertia ixx="{ib[0]:.6g}" ixy="0" ixz="0" iyy="{ib[1]:.6g}" iyz="0" izz="{ib[2]:.6g}"/>
    </inertial>
    <visual>
      <origin xyz="0 0 {bz / 2:.6g}" rpy="0 0 0"/>
      <geometry><box size="{bx} {by} {bz}"/></geometry>
      <material name="body"><color rgba="0.85 0.85 0.87 1"/></material>
    </visual>
    <collision name="body">
      <origin xyz="0 0 {bz / 2:.6g}" rpy="0 0 0"/>
      <geometry><box size="{bx} {by} {bz}"/></geometry>
    </collision>
  </link>
{finger("left", 1)}{finger("right", -1)}  <link name="tcp"/>
  <joint name="tcp_joint" type="fixed">
    <parent link="gripper_base"/><child link="tcp"/>
    <origin xyz="0 0 {TCP_OFFSET_M:.6g}" rpy="0 0 0"/>
  </joint>
</robot>
"""


def write(models_dir: Path) -> list[Path]:
    (models_dir / "onrobot_2fg7").mkdir(parents=True, exist_ok=True)
    written = []
    for mounting in FingerMounting:
        path = urdf_path(models_dir, mounting)
        path.write_text(urdf_text(mounting))
        written.append(path)
    return written
