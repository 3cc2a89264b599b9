"""MakeStation: the UR5e + 2FG7 + two D435i cameras, simulated or real, with one set of ports.

Exported ports, identical in both modes (names are `instance.port`):
  inputs   ur5e.position            commanded joint positions (6, rad)
           gripper.position         commanded width between the fingertips (1, m)
           gripper.force_limit      grip force limit (1, N; the 2FG7 takes 20-140 N)
  outputs  ur5e.state_estimated     [q (6, rad), v (6, rad/s)]
           ur5e.tcp_wrench_measured [F (3, N), T (3, N m)] the tool exerts on the flange, world frame
           gripper.state_measured   [width (m), width rate (m/s)]
           <camera>.color_image     ImageRgba8U, 640x480
           <camera>.depth_image     ImageDepth32F (m), aligned to the colour image
           <camera>.point_cloud     PointCloud (xyz + rgb) in the world frame
Sim-only outputs are prefixed `sim.` (query object, body poses, contact results, plant
state, label images); nothing in the handover diagram may depend on them.

Built as a short list of `_apply_*` steps, each a function of one part of the Scenario,
after Drake's examples/hardware_sim.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from pydrake.geometry import (
    Box,
    Capsule,
    CollisionFilterDeclaration,
    ClippingRange,
    DepthRange,
    GeometrySet,
    MakeRenderEngineVtk,
    Meshcat,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    ProximityProperties,
    RenderCameraCore,
    RenderEngineVtkParams,
    Role,
)
from pydrake.geometry import AddCompliantHydroelasticProperties, AddContactMaterial
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    ExternallyAppliedSpatialForceMultiplexer,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import PdControllerGains, SpatialInertia, UnitInertia
from pydrake.perception import BaseField, DepthImageToPointCloud
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import SharedPointerSystem, StateInterpolatorWithDiscreteDerivative
from pydrake.geometry import ColorRenderCamera, DepthRenderCamera
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from handover.diagrams.scenario import CameraConfig, Scenario
from handover.modelgen import gripper_2fg7
from handover.multibody import instance_collision_geometries
from handover.modelgen.ur5e import JOINT_NAMES
from handover.paths import make_parser, models_dir
from handover.planning.handover_grasp import FOREARM_RADIUS_M
from handover.systems.sim_gripper import TwoFG7SimController

ARM = "ur5e"
GRIPPER = "gripper"
RENDERER = "vtk"
STATION_PORTS_IN = ("ur5e.position", "gripper.position", "gripper.force_limit")
STATION_PORTS_OUT = ("ur5e.state_estimated", "ur5e.tcp_wrench_measured", "gripper.state_measured")
CAMERA_PORTS = ("color_image", "depth_image", "point_cloud")


def station_port_names(scenario: Scenario) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The (inputs, outputs) that every station of this scenario exports, sim or hardware."""
    outs = list(STATION_PORTS_OUT)
    for camera in scenario.cameras:
        outs += [f"{camera.name}.{p}" for p in CAMERA_PORTS]
    return STATION_PORTS_IN, tuple(outs)


@dataclass
class HardwareClients:
    """Factories for the hardware clients; None uses the real libraries (ur_rtde,
    XML-RPC, pyrealsense2). Tests pass fakes with the same method names."""

    rtde_factory: Callable | None = None
    xmlrpc_proxy_factory: Callable | None = None
    realsense_module: Any = None
    # Check each address answers before connecting; None: only for the real libraries.
    probe_connections: bool | None = None

    def probes(self, factory) -> bool:
        return factory is None if self.probe_connections is None else self.probe_connections


def MakeStation(
    scenario: Scenario,
    meshcat: Meshcat | None = None,
    hardware: bool = False,
    hardware_clients: HardwareClients | None = None,
) -> Diagram:
    """The station Diagram for `scenario`; `hardware=True` talks to the real robot."""
    scenario.validate()
    if hardware:
        from handover.diagrams.hardware_station import make_hardware_station

        return make_hardware_station(scenario, hardware_clients or HardwareClients())
    return _make_sim_station(scenario, meshcat)


# ----------------------------------------------------------------------------- simulation


def _make_sim_station(scenario: Scenario, meshcat: Meshcat | None) -> Diagram:
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(
            time_step=scenario.time_step_s,
            discrete_contact_approximation="sap",
            contact_model="hydroelastic_with_fallback",
        ),
        builder,
    )
    plant.set_name("plant")
    _apply_table(plant, scenario)
    arm, gripper = _apply_robot(plant, scenario)
    object_body = _apply_object(plant, scenario)
    receiver = _apply_receiver(plant, scenario) if scenario.receiver.enabled else None
    plant.Finalize()
    _apply_arm_driver(builder, plant, arm, scenario)
    _apply_gripper_driver(builder, plant, gripper, scenario)
    forces = [_apply_spin_guard(builder, plant, object_body)]
    if receiver is not None:
        forces.append(_apply_receiver_controller(builder, plant, scene_graph, scenario, *receiver))
    mux = builder.AddNamedSystem("applied_forces", ExternallyAppliedSpatialForceMultiplexer(len(forces)))
    for k, port in enumerate(forces):
        builder.Connect(port, mux.get_input_port(k))
    builder.Connect(mux.get_output_port(), plant.get_applied_spatial_force_input_port())
    _apply_cameras(builder, scene_graph, scenario)
    _apply_sim_only_ports(builder, plant, scene_graph)
    if meshcat is not None:
        params = MeshcatVisualizerParams(role=Role.kIllustration, prefix="illustration")
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params).set_name("meshcat_visualizer")
    diagram = builder.Build()
    diagram.set_name(f"station_sim[{scenario.name}]")
    return diagram


TABLE_HYDROELASTIC_MODULUS_PA = 5.0e7  # a laminated top: objects sink hundredths of a millimetre


def _apply_table(plant: MultibodyPlant, scenario: Scenario) -> None:
    sx, sy, sz = scenario.table.size_m
    cx, cy = scenario.table.center_xy_m
    X_WT = RigidTransform([cx, cy, -sz / 2])
    world = plant.world_body()
    props = ProximityProperties()
    AddContactMaterial(dissipation=3.0, friction=CoulombFriction(scenario.table.friction, scenario.table.friction),
                       properties=props)
    # Compliant, so that an object lies on it on a pressure patch. Rigid on rigid falls back
    # to one contact point per pair: flat objects rocked on a corner (a knife at up to
    # 4 rad/s) and sank 4-6 mm into the top before the pick, moving where they lay.
    AddCompliantHydroelasticProperties(resolution_hint=0.05, hydroelastic_modulus=TABLE_HYDROELASTIC_MODULUS_PA,
                                       properties=props)
    plant.RegisterCollisionGeometry(world, X_WT, Box(sx, sy, sz), "table", props)
    plant.RegisterVisualGeometry(world, X_WT, Box(sx, sy, sz), "table", np.array([0.62, 0.5, 0.38, 1.0]))


def _apply_robot(plant: MultibodyPlant, scenario: Scenario):
    parser = make_parser(plant)
    arm = parser.AddModels(str(models_dir() / "ur5e" / "ur5e.urdf"))[0]
    plant.RenameModelInstance(arm, ARM)
    gripper = parser.AddModels(str(gripper_2fg7.urdf_path(models_dir(), scenario.mounting)))[0]
    plant.RenameModelInstance(gripper, GRIPPER)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link", arm))
    plant.WeldFrames(plant.GetFrameByName("tool0", arm), plant.GetFrameByName("gripper_base", gripper))
    # One motor drives both 2FG7 fingers through a linkage: they always move together.
    plant.AddCouplerConstraint(
        plant.GetJointByName("left_finger_joint", gripper), plant.GetJointByName("right_finger_joint", gripper), 1.0, 0.0
    )
    gains = scenario.arm_tracking
    for i, name in enumerate(JOINT_NAMES):
        # Actuators made from the URDF's transmissions; SAP integrates their PD implicitly.
        plant.GetJointActuatorByName(f"{name}_motor", arm).set_controller_gains(
            PdControllerGains(p=gains.kp[i], d=gains.kd[i])
        )
        plant.GetJointByName(name, arm).set_default_angle(scenario.initial_joint_positions_rad[i])
    return arm, gripper


def _apply_object(plant: MultibodyPlant, scenario: Scenario):
    """Adds the object (model instance "object") resting on the table; its body."""
    from handover.objects import load_object

    obj = load_object(scenario.object.id)
    instance = make_parser(plant).AddModels(str(obj.sdf_path))[0]
    plant.RenameModelInstance(instance, "object")
    body = plant.GetBodyByName(f"{obj.id}_body", instance)
    plant.SetDefaultFloatingBaseBodyPose(body, object_pose_on_table(scenario))
    return body


def sample_receiver_hand(scenario: Scenario):
    """The receiving hand the scenario's simulated person holds out (seeded)."""
    from handover.hand import sample_receiving_hand

    r = scenario.receiver
    # The simulated person has the hand model's average shape (beta = 0), the shape its
    # Drake model is generated with.
    return sample_receiving_hand(
        np.random.default_rng(r.seed), side=r.side or None, grasp_type=r.grasp_type or None, beta=np.zeros(10)
    )


def _apply_receiver(plant: MultibodyPlant, scenario: Scenario):
    from handover.control.receiver import receiver_joint_positions
    from handover.hand.rotations import axis_angle_to_matrix_np
    from handover.modelgen import receiver_hand

    hand = sample_receiver_hand(scenario)
    instance = make_parser(plant).AddModels(str(receiver_hand.urdf_path(models_dir(), hand.side)))[0]
    plant.RenameModelInstance(instance, "receiver")
    X_W_palm = RigidTransform(RotationMatrix(axis_angle_to_matrix_np(hand.pose.theta_rad[0])), hand.pose.translation_m)
    _add_receiver_arm(plant, instance, X_W_palm, scenario)
    q_receive = receiver_joint_positions(hand.pose.theta_rad, hand.side)
    gains = PdControllerGains(p=scenario.receiver.joint_stiffness_nm_per_rad, d=scenario.receiver.joint_damping_nms_per_rad)
    for joint, q in zip(receiver_hand.receiver_joints(), q_receive):
        plant.GetJointByName(joint.name, instance).set_default_angle(q)
        plant.GetJointActuatorByName(f"{joint.name}_muscle", instance).set_controller_gains(gains)
    # The forearm, from the wrist to the elbow: part of the person the robot must avoid.
    wrist, elbow = hand.pose.translation_m, hand.elbow_W_m
    axis = (elbow - wrist) / np.linalg.norm(elbow - wrist)
    length = float(np.linalg.norm(elbow - wrist)) - 0.04  # starts 4 cm behind the wrist joint
    X_W_forearm = RigidTransform(RotationMatrix.MakeFromOneVector(axis, 2), wrist + axis * (0.04 + length / 2))
    forearm = Capsule(FOREARM_RADIUS_M, length)
    forearm_id = plant.RegisterCollisionGeometry(plant.world_body(), X_W_forearm, forearm, "receiver_forearm", ProximityProperties())
    plant.RegisterVisualGeometry(plant.world_body(), X_W_forearm, forearm, "receiver_forearm", np.array([0.25, 0.35, 0.55, 1.0]))
    return instance, hand, q_receive, forearm_id


RECEIVER_ARM_JOINTS = ("receiver_arm_x", "receiver_arm_y", "receiver_arm_z")


def _add_receiver_arm(plant: MultibodyPlant, instance, X_W_palm: RigidTransform, scenario: Scenario) -> None:
    """The palm on three PD-held world translations (x, y, z) instead of a weld: the
    person's arm, stiff but not rigid, which can take the object from the gripper."""
    from pydrake.multibody.tree import FixedOffsetFrame, PrismaticJoint

    mount = plant.AddFrame(FixedOffsetFrame("receiver_mount", plant.world_frame(), RigidTransform(X_W_palm.translation())))
    links = [plant.AddRigidBody(f"{name}_link", instance, SpatialInertia.SolidSphereWithMass(0.3, 0.02)).body_frame()
             for name in RECEIVER_ARM_JOINTS[:2]]
    # The palm's own frame is turned; the last joint's child frame is world-aligned on it.
    palm = plant.AddFrame(FixedOffsetFrame("palm_arm_frame", plant.GetFrameByName("palm", instance),
                                           RigidTransform(X_W_palm.rotation().inverse())))
    frames = [mount, *links, palm]
    gains = PdControllerGains(p=scenario.receiver.arm_stiffness_n_per_m, d=scenario.receiver.arm_damping_ns_per_m)
    for name, axis, parent, child in zip(RECEIVER_ARM_JOINTS, np.eye(3), frames[:-1], frames[1:]):
        joint = plant.AddJoint(PrismaticJoint(name, parent, child, axis))
        plant.AddJointActuator(f"{name}_actuator", joint).set_controller_gains(gains)


def _hold_of(receiver, obj_body, plant: MultibodyPlant):
    """The ``SimulatedReceiverController``'s ``hold``: the person's grip model with the
    object's mass, centre of mass and smallest principal moment of inertia (the axis the
    explicit step limits the twist's gains by: a toothbrush turns easiest about its
    length); None when the scenario's receiver holds with the fingers' contacts alone."""
    from handover.control.receiver import HoldModel

    if receiver.grip_model == "fingers":
        return None
    M = obj_body.default_spatial_inertia()
    com = M.get_com()
    inertia = float(np.min(M.Shift(com).CalcRotationalInertia().CalcPrincipalMomentsOfInertia()))
    return HoldModel(), float(obj_body.default_mass()), np.asarray(com, float), inertia, float(plant.time_step())


def _apply_receiver_controller(builder, plant: MultibodyPlant, scene_graph, scenario: Scenario, instance, hand, q_receive, forearm_id):
    from pydrake.systems.primitives import ConstantValueSource

    from handover.control.receiver import ReceiverGrip, closed_joint_positions, opened_joint_positions
    from handover.hand import get_hand_model
    from handover.hand.rotations import axis_angle_to_matrix_np
    from handover.hand.skeleton import JOINT_NAMES
    from handover.modelgen import receiver_hand
    from handover.objects import load_object
    from handover.systems.sim_receiver import SimulatedReceiverController

    hand_geometries, palm_geometries, segment_of = [], [], {}
    for body_index in plant.GetBodyIndices(instance):
        body = plant.get_body(body_index)
        name = body.name()
        # The hand joint that moves this segment (0: the palm; None: the tiny link between
        # a joint's flexion and abduction, which has no geometry).
        segment = 0 if name == "palm" else JOINT_NAMES.index(name[len("seg_"):]) if name.startswith("seg_") and not name.endswith("_flexed") else None
        for g in plant.GetCollisionGeometriesForBody(body):
            hand_geometries.append(g)
            segment_of[g] = segment
            if name == "palm":
                palm_geometries.append(g)
    # The palm and the forearm it sits on are one person: they do not push on each other.
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeBetween(GeometrySet(palm_geometries), GeometrySet([forearm_id])))
    object_instance = plant.GetModelInstanceByName("object")
    object_geometries = instance_collision_geometries(plant, object_instance)
    grip = ReceiverGrip(q_receive=q_receive, q_closed=closed_joint_positions(q_receive), q_open=opened_joint_positions(q_receive))
    # What the person sees coming into the hand: the hand's surface (the true pose, in the
    # palm frame: the fingers hold still until the grip starts) and the object's.
    R_WP = axis_angle_to_matrix_np(hand.pose.theta_rad[0])
    hand_P = (hand.vertices_W_m[::4] - hand.pose.translation_m) @ R_WP
    palm_P = hand_P[np.asarray(get_hand_model(hand.side).part_ids)[::4] == 0]
    obj_model = load_object(scenario.object.id)
    obj_body = plant.GetBodyByName(f"{obj_model.id}_body", object_instance)
    proximity = (int(plant.GetBodyByName("palm", instance).index()), hand_P, int(obj_body.index()), obj_model.mesh_vertices_O())
    # The instance's positions come in the tree's order (the arm's translations first);
    # the controller's targets in the actuators' (the fingers, then the arm).
    starts = sorted(plant.get_joint(j).position_start() for j in plant.GetJointIndices(instance) if plant.get_joint(j).num_positions())
    finger_positions = [starts.index(plant.GetJointByName(j.name, instance).position_start()) for j in receiver_hand.receiver_joints()]
    # Taking the object: up, and towards the person (who stands across the table, +x).
    r = scenario.receiver
    controller = builder.AddNamedSystem(
        "receiver.controller", SimulatedReceiverController(grip, hand_geometries, palm_geometries, object_geometries,
                                                           take_W=(r.take_pull_m, 0.0, r.take_lift_m),
                                                           arm_joints=len(RECEIVER_ARM_JOINTS), proximity=proximity,
                                                           palm_normal_W=hand.frame.palm_normal,
                                                           finger_position_indices=finger_positions, palm_points_P=palm_P,
                                                           geometry_segments=segment_of, hold=_hold_of(r, obj_body, plant))
    )
    builder.Connect(plant.get_body_poses_output_port(), controller.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(), controller.GetInputPort("body_spatial_velocities"))
    builder.Connect(scene_graph.get_query_output_port(), controller.GetInputPort("query_object"))
    builder.Connect(plant.get_state_output_port(instance), controller.GetInputPort("hand_state"))
    builder.Connect(controller.GetOutputPort("desired_state"), plant.get_desired_state_input_port(instance))
    builder.ExportOutput(controller.GetOutputPort("holding"), "sim.receiver.holding")
    truth = builder.AddNamedSystem("receiver.true_hand", ConstantValueSource(AbstractValue.Make(hand)))
    builder.ExportOutput(truth.get_output_port(), "sim.receiver.true_hand")
    return controller.GetOutputPort("hold_force")


def _apply_spin_guard(builder, plant: MultibodyPlant, body):
    """The object's brake against spins no handled object makes (``sim_spin_guard``: the
    discrete step's explicit gyroscopic terms feed them); its force output."""
    from handover.systems.sim_spin_guard import SpinGuard, spin_brake_gain

    M = body.default_spatial_inertia()
    smallest = float(np.min(M.Shift(M.get_com()).CalcRotationalInertia().CalcPrincipalMomentsOfInertia()))
    guard = builder.AddNamedSystem("object.spin_guard", SpinGuard(int(body.index()), M.get_com(),
                                                                  spin_brake_gain(smallest, plant.time_step())))
    builder.Connect(plant.get_body_spatial_velocities_output_port(), guard.GetInputPort("body_spatial_velocities"))
    return guard.GetOutputPort("spin_brake")


def object_pose_on_table(scenario: Scenario) -> RigidTransform:
    """X_WO of the object resting on the table (canonical frame: footprint centre, z up)."""
    p = scenario.object
    return RigidTransform(RollPitchYaw(0, 0, p.yaw_rad), [p.x_m, p.y_m, 0.0])


def _make_arm_controller_plant() -> MultibodyPlant:
    """The arm with the gripper as one lumped body: the model gravity compensation uses,
    as the UR controller compensates for its configured payload."""
    plant = MultibodyPlant(0.0)
    arm = make_parser(plant).AddModels(str(models_dir() / "ur5e" / "ur5e.urdf"))[0]
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link", arm))
    mass = gripper_2fg7.BODY_MASS_KG + 2 * gripper_2fg7.FINGER_MASS_KG
    com = [0.0, 0.0, gripper_2fg7.BODY_SIZE_M[2] * 0.55]
    payload = plant.AddRigidBody(
        "gripper_payload", arm, SpatialInertia(mass, com, UnitInertia.SolidBox(0.09, 0.071, 0.16).ShiftFromCenterOfMass(np.negative(com)))
    )
    plant.WeldFrames(plant.GetFrameByName("tool0", arm), payload.body_frame())
    plant.Finalize()
    return plant


def _apply_arm_driver(builder: DiagramBuilder, plant: MultibodyPlant, arm, scenario: Scenario) -> None:
    interpolator = builder.AddNamedSystem(
        "ur5e.desired_state_from_position",
        StateInterpolatorWithDiscreteDerivative(6, scenario.time_step_s, suppress_initial_transient=True),
    )
    builder.Connect(interpolator.get_output_port(), plant.get_desired_state_input_port(arm))
    # The diagram must own the controller plant: InverseDynamics keeps only a pointer.
    controller_plant = SharedPointerSystem.AddToBuilder(builder, _make_arm_controller_plant())
    gravity = builder.AddNamedSystem(
        "ur5e.gravity_compensation",
        InverseDynamics(controller_plant, InverseDynamics.InverseDynamicsMode.kGravityCompensation),
    )
    builder.Connect(plant.get_state_output_port(arm), gravity.get_input_port_estimated_state())
    builder.Connect(gravity.get_output_port_generalized_force(), plant.get_actuation_input_port(arm))
    builder.ExportInput(interpolator.get_input_port(), "ur5e.position")
    builder.ExportOutput(plant.get_state_output_port(arm), "ur5e.state_estimated")
    from handover.systems.sim_wrench import FlangeWrenchSensor

    weld = next(plant.get_joint(j) for j in plant.GetJointIndices(plant.GetModelInstanceByName(GRIPPER))
                if plant.get_joint(j).child_body().name() == "gripper_base")
    sensor = builder.AddNamedSystem("ur5e.wrench_sensor", FlangeWrenchSensor(plant, weld))
    builder.Connect(plant.get_reaction_forces_output_port(), sensor.GetInputPort("reaction_forces"))
    builder.Connect(plant.get_body_poses_output_port(), sensor.GetInputPort("body_poses"))
    builder.ExportOutput(sensor.get_output_port(), "ur5e.tcp_wrench_measured")


def _apply_gripper_driver(builder: DiagramBuilder, plant: MultibodyPlant, gripper, scenario: Scenario) -> None:
    controller = builder.AddNamedSystem(
        "gripper.controller", TwoFG7SimController(gripper_2fg7.mounting_geometry(scenario.mounting), period_s=scenario.time_step_s)
    )
    builder.Connect(plant.get_state_output_port(gripper), controller.GetInputPort("finger_state"))
    builder.Connect(controller.GetOutputPort("generalized_force"), plant.get_actuation_input_port(gripper))
    builder.ExportInput(controller.GetInputPort("position"), "gripper.position")
    builder.ExportInput(controller.GetInputPort("force_limit"), "gripper.force_limit")
    builder.ExportOutput(controller.GetOutputPort("state_measured"), "gripper.state_measured")


def camera_info(camera: CameraConfig) -> CameraInfo:
    return CameraInfo(camera.width_px, camera.height_px, camera.fov_y_rad)


def _apply_cameras(builder: DiagramBuilder, scene_graph, scenario: Scenario) -> None:
    if not scenario.cameras:
        return
    if not scene_graph.HasRenderer(RENDERER):
        scene_graph.AddRenderer(RENDERER, MakeRenderEngineVtk(RenderEngineVtkParams()))
    for camera in scenario.cameras:
        info = camera_info(camera)
        core = RenderCameraCore(RENDERER, info, ClippingRange(0.01, 10.0), RigidTransform())
        near, far = camera.depth_range_m
        sensor = builder.AddNamedSystem(
            f"{camera.name}.rgbd_sensor",
            RgbdSensor(
                scene_graph.world_frame_id(),
                camera.X_WC.GetDeterministicValue(),
                ColorRenderCamera(core, False),
                DepthRenderCamera(core, DepthRange(near, far)),
            ),
        )
        builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
        to_cloud = builder.AddNamedSystem(
            f"{camera.name}.depth_to_point_cloud",
            DepthImageToPointCloud(info, fields=BaseField.kXYZs | BaseField.kRGBs),
        )
        builder.Connect(sensor.depth_image_32F_output_port(), to_cloud.depth_image_input_port())
        builder.Connect(sensor.color_image_output_port(), to_cloud.color_image_input_port())
        builder.Connect(sensor.body_pose_in_world_output_port(), to_cloud.camera_pose_input_port())
        builder.ExportOutput(sensor.color_image_output_port(), f"{camera.name}.color_image")
        builder.ExportOutput(sensor.depth_image_32F_output_port(), f"{camera.name}.depth_image")
        builder.ExportOutput(to_cloud.point_cloud_output_port(), f"{camera.name}.point_cloud")
        builder.ExportOutput(sensor.label_image_output_port(), f"sim.{camera.name}.label_image")


def _apply_sim_only_ports(builder: DiagramBuilder, plant: MultibodyPlant, scene_graph) -> None:
    builder.ExportOutput(scene_graph.get_query_output_port(), "sim.query_object")
    builder.ExportOutput(plant.get_body_poses_output_port(), "sim.body_poses")
    builder.ExportOutput(plant.get_contact_results_output_port(), "sim.contact_results")
    builder.ExportOutput(plant.get_state_output_port(), "sim.plant_state")


def hold_station_still(station: Diagram, context, scenario: Scenario) -> None:
    """Fixes the station's inputs to the arm at its initial joints and the gripper open,
    for looking at a scene (cameras, the receiver) without a controller attached."""
    station.GetInputPort("ur5e.position").FixValue(context, scenario.initial_joint_positions_rad)
    station.GetInputPort("gripper.position").FixValue(context, [gripper_2fg7.mounting_geometry(scenario.mounting).max_width_m])
    station.GetInputPort("gripper.force_limit").FixValue(context, [gripper_2fg7.GRIP_FORCE_RANGE_N[0]])


def sim_plant(station: Diagram) -> MultibodyPlant:
    """The simulated station's plant (for benchmarks and tests; not for handover logic)."""
    return station.GetSubsystemByName("plant")


def exported_port_names(diagram: Diagram) -> tuple[set[str], set[str]]:
    ins = {diagram.get_input_port(i).get_name() for i in range(diagram.num_input_ports())}
    outs = {diagram.get_output_port(i).get_name() for i in range(diagram.num_output_ports())}
    return ins, outs


def hardware_port_names(names: set[str]) -> set[str]:
    """The ports that both modes share (all but the sim-only ones)."""
    return {n for n in names if not n.startswith("sim.")}


__all__ = [
    "MakeStation",
    "HardwareClients",
    "station_port_names",
    "object_pose_on_table",
    "sim_plant",
    "hold_station_still",
    "exported_port_names",
    "hardware_port_names",
    "camera_info",
]
