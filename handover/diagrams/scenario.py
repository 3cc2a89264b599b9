"""The Scenario: everything a station and a handover run are configured by, from YAML.

Loaded with Drake's typed YAML loader, so every field has a type and a default and a
file names only what it changes. One scenario file per use lives in models/scenarios/.
"""



import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

from pydrake.common.schema import Transform
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RigidTransform, RollPitchYaw

from handover.types import FingerMounting

# A ready pose: elbow up, the tool pointing down 0.45 m over the table beside the robot,
# on the object's side (TCP at about x 0.15, y -0.30 m): more than the near-hand radius
# (0.3 m) from every hand centre the receiver samples (x 0.50-0.75 m), so the arm leaves
# it at full speed. Ready over the person's side of the table (the pose before, TCP at
# x 0.36, y 0.13 m), it started inside that radius for 40 % of hands, and the 0.25 m/s
# limit there doubled the move to the pick (1.1 s to 2.2 s).
HOME_JOINT_POSITIONS_RAD = [-1.5159, -1.9588, 1.6123, -1.2242, -1.57079632679, 0.0]
# Intel RealSense D435i colour stream at 640x480: fx = fy ~ 615 px (typical factory
# intrinsics), i.e. ~55 x 43 deg; the station aligns depth to colour as
# rs.align(rs.stream.color) does, so both images share these intrinsics.
D435I_FOCAL_LENGTH_PX = 615.0
# D435i depth: minimum range ~0.175 m at 640x480 (Intel datasheet); 3 m is plenty for a table.
D435I_DEPTH_RANGE_M = [0.175, 3.0]


class ScenarioError(ValueError):
    """A scenario file or field is wrong; the message names the field and what is valid."""


def _transform(xyz, rpy_deg) -> Transform:
    t = Transform()
    t.translation = list(map(float, xyz))
    t.rotation = Transform(RigidTransform(RollPitchYaw(*[math.radians(a) for a in rpy_deg]), [0, 0, 0])).rotation
    return t


def look_at(eye, target) -> Transform:
    """A camera pose (Drake's camera frame: +z forward, +x right, +y down) looking at target."""
    import numpy as np

    eye, target = np.asarray(eye, float), np.asarray(target, float)
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])  # image right = forward x world up
    if np.linalg.norm(x) < 1e-6:  # looking straight down: image "right" is world -y
        x = np.array([0.0, -1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    from pydrake.math import RotationMatrix

    X = RigidTransform(RotationMatrix(np.column_stack([x, y, z])), eye)
    return Transform(X)


@dataclass
class CameraConfig:
    """An RGB-D camera (a RealSense D435i on the robot) and where it is in the world."""

    name: str = "camera_top"
    X_WC: Transform = field(default_factory=lambda: look_at([0.45, 0.0, 1.25], [0.45, 0.0, 0.0]))
    width_px: int = 640
    height_px: int = 480
    focal_length_px: float = D435I_FOCAL_LENGTH_PX
    depth_range_m: list[float] = field(default_factory=lambda: list(D435I_DEPTH_RANGE_M))
    serial: str = ""  # hardware: the camera's serial number; empty = the only one attached
    fps: float = 30.0

    @property
    def fov_y_rad(self) -> float:
        return 2.0 * math.atan(self.height_px / 2.0 / self.focal_length_px)


def default_cameras() -> list[CameraConfig]:
    # The paper's two D435i views: one above the workspace, one from the side.
    return [
        CameraConfig(name="camera_top"),
        CameraConfig(name="camera_side", X_WC=look_at([0.45, -0.95, 0.55], [0.45, 0.0, 0.1])),
    ]


@dataclass
class ObjectPlacement:
    """The object to hand over and where it lies on the table (its canonical frame)."""

    id: str = "bottle"
    x_m: float = 0.45
    y_m: float = -0.15
    yaw_rad: float = 0.0


@dataclass
class TableConfig:
    """The table the robot stands on; its top is the plane z = 0 of the world."""

    size_m: list[float] = field(default_factory=lambda: [1.4, 1.2, 0.05])
    center_xy_m: list[float] = field(default_factory=lambda: [0.35, 0.0])
    friction: float = 0.6


@dataclass
class ArmTrackingConfig:
    """Joint-level PD tracking (SAP's implicit actuators) plus gravity compensation."""

    kp: list[float] = field(default_factory=lambda: [6000.0, 6000.0, 4000.0, 600.0, 600.0, 400.0])
    kd: list[float] = field(default_factory=lambda: [300.0, 300.0, 200.0, 25.0, 25.0, 15.0])


@dataclass
class ReceiverConfig:
    """The simulated person receiving the object (simulation only; on hardware a real
    person stands there). The hand's pose is sampled from `seed` as a person holds a
    hand out in front of the robot; `side` and `grasp_type` may be fixed or "" (sampled)."""

    enabled: bool = False
    side: str = ""  # "left", "right" or "" (sampled)
    grasp_type: str = ""  # "open_palm", "precision", "power" or "" (sampled)
    seed: int = 0
    joint_stiffness_nm_per_rad: float = 2.0
    joint_damping_nms_per_rad: float = 0.05
    # The person's arm holds the hand in place like a stiff spring (three PD-controlled
    # translations of the palm), and takes the object: once the hand holds it, the hand
    # lifts it a little and draws it towards the person, as people do.
    arm_stiffness_n_per_m: float = 3000.0
    arm_damping_ns_per_m: float = 120.0
    take_lift_m: float = 0.015
    take_pull_m: float = 0.010
    # How the hand keeps hold of what it has gripped: "grip" (a person's grip, force-
    # limited, once the fingers have closed on it in opposition: control.receiver.HoldModel)
    # or "fingers" (the fingers' rigid point contacts alone, which hold no twist).
    grip_model: str = "grip"


@dataclass
class HardwareConfig:
    """Addresses of the real robot's parts, used when the station is built for hardware."""

    robot_ip: str = "192.168.1.102"
    rtde_port: int = 30004
    gripper_ip: str = "192.168.1.1"
    gripper_port: int = 41414
    gripper_tool_index: int = 0
    connect_timeout_s: float = 3.0
    servo_rate_hz: float = 500.0


AUTO_MOUNTING = "auto"


@dataclass
class Scenario:
    name: str = "default"
    time_step_s: float = 0.002
    gripper_mounting: str = "inward"
    object: ObjectPlacement = field(default_factory=ObjectPlacement)
    table: TableConfig = field(default_factory=TableConfig)
    cameras: list[CameraConfig] = field(default_factory=default_cameras)
    initial_joint_positions_rad: list[float] = field(default_factory=lambda: list(HOME_JOINT_POSITIONS_RAD))
    arm_tracking: ArmTrackingConfig = field(default_factory=ArmTrackingConfig)
    receiver: ReceiverConfig = field(default_factory=ReceiverConfig)
    hardware: HardwareConfig = field(default_factory=HardwareConfig)
    seed: int = 0

    @property
    def mounting(self) -> FingerMounting:
        """The 2FG7 finger mounting; "auto" picks, for the scenario's object, the mounting
        with the most grasps that pick it from the table (fit the fingers that way)."""
        if self.gripper_mounting == AUTO_MOUNTING:
            from handover.diagrams.station import object_pose_on_table
            from handover.planning.handover_grasp import best_mounting

            return best_mounting(self.object.id, object_pose_on_table(self).GetAsMatrix4())
        return FingerMounting(self.gripper_mounting)

    def validate(self) -> "Scenario":
        from handover.objects import OBJECT_IDS

        def bad(field_name: str, value, valid: str):
            raise ScenarioError(f"scenario {self.name!r}: field '{field_name}' is {value!r}; {valid}")

        if self.gripper_mounting not in {m.value for m in FingerMounting} | {AUTO_MOUNTING}:
            bad("gripper_mounting", self.gripper_mounting,
                "valid: " + ", ".join([m.value for m in FingerMounting] + [AUTO_MOUNTING]))
        if self.object.id not in OBJECT_IDS:
            bad("object.id", self.object.id, "valid ids: " + ", ".join(OBJECT_IDS))
        if not (0.0 < self.time_step_s <= 0.01):
            bad("time_step_s", self.time_step_s, "valid: 0 < time_step_s <= 0.01")
        if len(self.initial_joint_positions_rad) != 6:
            bad("initial_joint_positions_rad", self.initial_joint_positions_rad, "it needs 6 joint angles")
        for name in ("kp", "kd"):
            gains = getattr(self.arm_tracking, name)
            if len(gains) != 6 or min(gains) <= 0:
                bad(f"arm_tracking.{name}", gains, "it needs 6 positive gains")
        names = [c.name for c in self.cameras]
        if len(set(names)) != len(names):
            bad("cameras", names, "camera names must be unique")
        for i, c in enumerate(self.cameras):
            if not c.name.isidentifier():
                bad(f"cameras[{i}].name", c.name, "use letters, digits and underscores")
            if c.width_px <= 0 or c.height_px <= 0 or c.focal_length_px <= 0:
                bad(f"cameras[{i}]", (c.width_px, c.height_px, c.focal_length_px), "sizes and focal length must be positive")
            if len(c.depth_range_m) != 2 or not (0 < c.depth_range_m[0] < c.depth_range_m[1]):
                bad(f"cameras[{i}].depth_range_m", c.depth_range_m, "valid: [near, far] with 0 < near < far")
        if self.receiver.side not in ("", "left", "right"):
            bad("receiver.side", self.receiver.side, 'valid: "left", "right" or "" (sampled)')
        if self.receiver.grasp_type not in ("", "open_palm", "precision", "power"):
            bad("receiver.grasp_type", self.receiver.grasp_type, 'valid: "open_palm", "precision", "power" or ""')
        if self.receiver.grip_model not in ("grip", "fingers"):
            bad("receiver.grip_model", self.receiver.grip_model, 'valid: "grip" (a person\'s grip) or "fingers" (contacts alone)')
        if len(self.table.size_m) != 3 or min(self.table.size_m) <= 0:
            bad("table.size_m", self.table.size_m, "it needs 3 positive sizes")
        return self


def _field_names(schema) -> str:
    return ", ".join(f.name for f in dataclasses.fields(schema))


def load_scenario(filename: str | Path | None = None, *, data: str | None = None) -> Scenario:
    """Loads and validates a Scenario from a YAML file (or a YAML string)."""
    if filename is not None and not Path(filename).is_file():
        raise ScenarioError(f"no scenario file at {filename}")
    try:
        scenario = yaml_load_typed(
            schema=Scenario,
            filename=str(filename) if filename is not None else None,
            data=data,
            defaults=Scenario(),
        )
    except RuntimeError as e:
        # Drake's loader says which key did not match; add what the schema expects.
        raise ScenarioError(
            f"scenario {filename or '<data>'} does not match the Scenario schema: {e}. "
            f"Top-level fields are: {_field_names(Scenario)}"
        ) from None
    return scenario.validate()


def scenario_path(name: str) -> Path:
    from handover.paths import models_dir

    return models_dir() / "scenarios" / f"{name}.yaml"
