"""A kinematic model of the UR5e + 2FG7 on its table, for inverse kinematics and checks.

Plain planning code over Drake's MultibodyPlant (no systems are wired here): it
answers "where is the TCP at q", "which q puts the TCP at X_WG without touching the
table", and "how close is the robot to the world" at a configuration.
"""

from __future__ import annotations

import copy
import functools
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
from numba import njit
from pydrake.geometry import Box, Capsule, CollisionFilterDeclaration, Cylinder, GeometrySet, ProximityProperties, Role, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.tree import FixedOffsetFrame
from pydrake.planning import RobotDiagramBuilder
from pydrake.solvers import SnoptSolver, Solve

from handover.modelgen import gripper_2fg7
from handover.modelgen.ur5e import X_BASE_LINK_DH
from handover.multibody import instance_collision_geometries
from handover.paths import make_parser, models_dir
from handover.planning.ur5e_ik import inverse_kinematics
from handover.types import FingerMounting


# The shoulder joint's centre and the farthest a TCP can be from it: the UR5e's 850 mm
# reach plus the 2FG7's flange-to-TCP offset, with a little margin.
SHOULDER_W_M = np.array([0.0, 0.0, 0.1625])
MAX_TCP_REACH_M = 0.85 + gripper_2fg7.TCP_OFFSET_M + 0.02


IK_POSITION_TOLERANCE_M = 5e-4  # solve_ik's default
# solve_ik meets the pose to 0.5 mm and 0.5 degrees: a solution that far from an exact one
# may clear the world by this much more.
IK_DISTANCE_SLACK_M = 0.002
# solve_ik's pull towards its seed, per joint: the wrist joints move more freely.
IK_SEED_WEIGHTS = np.array([1.0, 1.0, 1.0, 0.5, 0.5, 0.2])


def _every_solution_too_close(min_distance_m: float) -> str:
    # (:g, so that a clearance under a millimetre does not read "0 mm")
    return f"every exact IK solution comes within {min_distance_m * 1000:g} mm of the table, the robot itself or an obstacle"


def _nearest_turn(q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """The same joint angles as q, each on its turn nearest q_ref's."""
    return q_ref + (np.asarray(q) - q_ref + np.pi) % (2 * np.pi) - np.pi


DISTANCE_QUERY_RANGE_M = 0.10  # distances beyond this are reported as this (see ArmModel._min_distance)


@dataclass(frozen=True)
class IkResult:
    q: np.ndarray | None
    success: bool
    position_error_m: float = math.inf
    reason: str = ""
    branch: int | None = None  # the ur5e_ik branch, where the closed form gave the answer


@njit(cache=True)
def _shapes_to_spheres_min_distance(R, t, dims, is_box, spheres):
    """The smallest signed distance between boxes / cylinders (pose R, t; box half-extents,
    or radius and half-length along z) and spheres (N, 4: centre, radius)."""
    best = np.inf
    for s in range(R.shape[0]):
        for n in range(spheres.shape[0]):
            dx, dy, dz = spheres[n, 0] - t[s, 0], spheres[n, 1] - t[s, 1], spheres[n, 2] - t[s, 2]
            px = R[s, 0, 0] * dx + R[s, 1, 0] * dy + R[s, 2, 0] * dz  # the centre in the shape's frame
            py = R[s, 0, 1] * dx + R[s, 1, 1] * dy + R[s, 2, 1] * dz
            pz = R[s, 0, 2] * dx + R[s, 1, 2] * dy + R[s, 2, 2] * dz
            if is_box[s]:
                qx, qy, qz = abs(px) - dims[s, 0], abs(py) - dims[s, 1], abs(pz) - dims[s, 2]
                inside = max(qx, qy, qz)
                outside = math.sqrt(max(qx, 0.0) ** 2 + max(qy, 0.0) ** 2 + max(qz, 0.0) ** 2)
            else:
                qr, qz = math.hypot(px, py) - dims[s, 0], abs(pz) - dims[s, 1]
                inside = max(qr, qz)
                outside = math.sqrt(max(qr, 0.0) ** 2 + max(qz, 0.0) ** 2)
            d = (outside if inside > 0.0 else inside) - spheres[n, 3]
            if d < best:
                best = d
    return best


DRAKE_XMLNS = "http://drake.mit.edu"


@functools.lru_cache(maxsize=64)
def planning_sdf_text(path: str) -> str:
    """An object's SDF as the planner needs it: its collision shapes, without their contact
    properties and without visuals. Distance queries use neither, and SceneGraph would
    mesh every shape marked hydroelastic when it is registered (60 ms for the hammer's
    four shapes, for each planning model built)."""
    ET.register_namespace("drake", DRAKE_XMLNS)
    root = ET.parse(path).getroot()
    for parent in root.iter():
        for child in list(parent):
            if child.tag == "visual" or child.tag == f"{{{DRAKE_XMLNS}}}proximity_properties":
                parent.remove(child)
    return ET.tostring(root, encoding="unicode")


@functools.lru_cache(maxsize=64)
def _collision_shapes_of(path: str) -> tuple[tuple[str, object, RigidTransform], ...]:
    """(name, shape, X_BG) of each collision geometry of an object's (single-body) SDF."""
    builder = RobotDiagramBuilder(time_step=0.0)
    plant = builder.plant()
    instance = make_parser(plant).AddModelsFromString(planning_sdf_text(path), "sdf")[0]
    body = plant.get_body(plant.GetBodyIndices(instance)[0])
    plant.Finalize()
    inspector = builder.scene_graph().model_inspector()
    return tuple((inspector.GetName(g), inspector.GetShape(g).Clone(), inspector.GetPoseInFrame(g))
                 for g in plant.GetCollisionGeometriesForBody(body))


def _register_in_world(plant, name: str, path, X_WM) -> list:
    """An object's collision shapes fixed in the world at X_WM, registered on the world body
    itself, as the table and the hand's spheres are: SceneGraph never measures fixed
    geometry against fixed geometry, where shapes on a body welded to the world are
    measured against every sphere round them and then filtered out (an object at the
    hand among 300 spheres: ten times the cost of each distance query). Their ids."""
    X_WM = RigidTransform(np.asarray(X_WM, float))
    return [plant.RegisterCollisionGeometry(plant.world_body(), X_WM @ X_BG, shape.Clone(), f"{name}/{shape_name}",
                                            ProximityProperties())
            for shape_name, shape, X_BG in _collision_shapes_of(str(path))]


class ArmModel:
    """UR5e with a 2FG7 on a table whose top is the world plane z = 0."""

    def __init__(
        self,
        mounting: FingerMounting | str = FingerMounting.INWARD,
        table_size_m=(1.4, 1.2, 0.05),
        table_center_xy_m=(0.35, 0.0),
        obstacles: tuple[tuple[str, np.ndarray], ...] = (),
        sphere_obstacles_W: np.ndarray | None = None,
        capsule_obstacles_W: tuple[tuple[np.ndarray, np.ndarray, float], ...] = (),
        attached_object: tuple[str, np.ndarray] | None = None,
        switchable_obstacles: tuple[tuple[str, str, np.ndarray], ...] = (),
    ):
        """`obstacles`: (SDF path, X_W_model) pairs fixed in the world, e.g. the object
        still lying on the table, which the arm must not sweep through.
        `sphere_obstacles_W` (N, 4): centres and radii, e.g. the receiving hand's surface;
        `capsule_obstacles_W`: (end A, end B, radius), e.g. the receiver's forearm;
        `attached_object`: (SDF path, X_GO), an object held at the TCP: it moves with the
        gripper and must clear the world too (its contact with the fingers is filtered).
        X_GO None: held only in a ``view`` that says where (``holding``), absent from this
        model's own context.
        `switchable_obstacles`: (name, SDF path, X_W_model) objects in the world only in a
        ``view`` that names them. This model's own context has none of them; each view is
        the same plant with its own context, so one model serves the robot in several
        worlds (the object on the table, handed over, lifted by the receiver, carried)
        where building one each costs tens of milliseconds, most of it registering the
        hand's obstacle spheres."""
        builder = RobotDiagramBuilder(time_step=0.0)
        plant = builder.plant()
        parser = make_parser(plant)
        self.arm = parser.AddModels(str(models_dir() / "ur5e" / "ur5e.urdf"))[0]
        self.gripper = parser.AddModels(str(gripper_2fg7.urdf_path(models_dir(), mounting)))[0]
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link", self.arm))
        plant.WeldFrames(plant.GetFrameByName("tool0", self.arm), plant.GetFrameByName("gripper_base", self.gripper))
        sx, sy, sz = table_size_m
        X_WT = RigidTransform([table_center_xy_m[0], table_center_xy_m[1], -sz / 2])
        plant.RegisterCollisionGeometry(plant.world_body(), X_WT, Box(sx, sy, sz), "table", ProximityProperties())
        world = plant.world_body()
        for k, (x, y, z, r) in enumerate(np.zeros((0, 4)) if sphere_obstacles_W is None else sphere_obstacles_W):
            plant.RegisterCollisionGeometry(world, RigidTransform([x, y, z]), Sphere(r), f"sphere_obstacle_{k}", ProximityProperties())
        for k, (a, b, r) in enumerate(capsule_obstacles_W):
            a, b = np.asarray(a, float), np.asarray(b, float)
            X = RigidTransform(RotationMatrix.MakeFromOneVector(b - a, 2), (a + b) / 2)
            plant.RegisterCollisionGeometry(world, X, Capsule(r, float(np.linalg.norm(b - a))), f"capsule_obstacle_{k}", ProximityProperties())
        for k, (path, X_WM) in enumerate(obstacles):
            _register_in_world(plant, f"obstacle_{k}", path, X_WM)
        switchable: dict[str, list] = {}
        for name, path, X_WM in switchable_obstacles:
            if name in switchable:
                raise ValueError(f"two switchable obstacles are both named {name!r}")
            switchable[name] = _register_in_world(plant, f"switchable_{name}", path, X_WM)
        held_body, self._held_frame, X_GO = None, None, None
        if attached_object is not None:
            path, X_GO = attached_object
            instance = parser.AddModelsFromString(planning_sdf_text(str(path)), "sdf")[0]
            plant.RenameModelInstance(instance, "attached_object")
            held_body = plant.get_body(plant.GetBodyIndices(instance)[0])
            # Welded to a frame whose offset from the TCP is a parameter: each view holds it
            # where its own grasp does.
            self._held_frame = plant.AddFrame(FixedOffsetFrame(
                "held_object", plant.GetFrameByName("tcp", self.gripper), RigidTransform(np.eye(4) if X_GO is None else np.asarray(X_GO))))
            plant.WeldFrames(self._held_frame, held_body.body_frame(), RigidTransform())
        plant.Finalize()
        scene_graph = builder.scene_graph()
        self._filter_neighbouring_links(plant, scene_graph)
        if held_body is not None:
            gripper_geometries = instance_collision_geometries(plant, self.gripper)
            scene_graph.collision_filter_manager().Apply(
                CollisionFilterDeclaration().ExcludeBetween(
                    GeometrySet(gripper_geometries), GeometrySet(plant.GetCollisionGeometriesForBody(held_body))))
        self._scene_graph = scene_graph
        self._switchable = switchable
        self._held_geometries = [] if held_body is None else list(plant.GetCollisionGeometriesForBody(held_body))
        self.plant = plant
        self._robot_shapes = self._collision_shapes(plant, scene_graph)
        self._branches: dict[bytes, int | None] = {}
        # Box half-extents, or (radius, half-length, unused) of a cylinder, per shape.
        self._shape_dims = np.array([np.resize(dims, 3) for _, _, dims in self._robot_shapes])
        self._shape_is_box = np.array([kind == "box" for _, kind, _ in self._robot_shapes])
        self._num_arm_shapes = len(instance_collision_geometries(plant, self.arm))  # (the gripper's follow)
        self.diagram = builder.Build()
        self._new_context((), None if X_GO is None else np.asarray(X_GO, float))
        self.tcp_frame = plant.GetFrameByName("tcp", self.gripper)
        self.tool0_frame = plant.GetFrameByName("tool0", self.arm)
        self.num_arm_positions = 6
        lower = plant.GetPositionLowerLimits().copy()
        upper = plant.GetPositionUpperLimits().copy()
        self.q_lower, self.q_upper = lower, upper
        self.finger_open = np.zeros(2)
        # The TCP on the flange (fixed): for the closed-form IK, which solves for the flange.
        self.plant.SetPositions(self.plant_context, self.full_q(np.zeros(6)))
        X_W_tool0 = self.tool0_frame.CalcPoseInWorld(self.plant_context).GetAsMatrix4()
        self._X_tcp_tool0 = np.linalg.inv(self.tcp_pose(np.zeros(6))) @ X_W_tool0

    def _new_context(self, active: tuple[str, ...], holding: np.ndarray | None) -> None:
        """A context of its own in which only the ``active`` switchable obstacles collide,
        and the attached object is held at X_GO ``holding`` (None: not held)."""
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        self.active_obstacles = tuple(active)
        inactive = [g for name, geometries in self._switchable.items() if name not in active for g in geometries]
        if holding is None:
            inactive += self._held_geometries
        else:
            self._held_frame.SetPoseInParentFrame(self.plant_context, RigidTransform(np.asarray(holding, float)))
        if inactive:
            scene_graph_context = self._scene_graph.GetMyMutableContextFromRoot(self.context)
            everything = self._scene_graph.model_inspector().GetAllGeometryIds(Role.kProximity)
            self._scene_graph.collision_filter_manager(scene_graph_context).Apply(
                CollisionFilterDeclaration().ExcludeBetween(GeometrySet(inactive), GeometrySet(everything)))

    def view(self, *active: str, holding: np.ndarray | None = None) -> "ArmModel":
        """This model in a world with only the named switchable obstacles, holding the
        attached object at X_GO ``holding`` (None: not holding it; see ``__init__``): the
        same plant, with its own context."""
        unknown = [name for name in active if name not in self._switchable]
        if unknown:
            raise ValueError(f"no switchable obstacle named {', '.join(map(repr, unknown))}; this model has "
                             f"{', '.join(map(repr, self._switchable)) or 'none'}")
        if holding is not None:
            holding = np.asarray(holding, float)
            if self._held_frame is None:
                raise ValueError("this model has no attached object to hold (ArmModel(attached_object=...))")
            if holding.shape != (4, 4) or not np.all(np.isfinite(holding)):
                raise ValueError(f"holding must be a finite 4x4 pose X_GO, got shape {holding.shape}")
        view = copy.copy(self)
        view._new_context(tuple(active), holding)
        return view

    def _collision_shapes(self, plant, scene_graph) -> list[tuple]:
        """(geometry id, "box" half-extents | "cylinder" (radius, half-length)) of the
        robot's collision geometry, for distances to obstacles checked outside Drake."""
        inspector = scene_graph.model_inspector()
        shapes = []
        for gid in instance_collision_geometries(plant, self.arm) + instance_collision_geometries(plant, self.gripper):
            shape = inspector.GetShape(gid)
            if isinstance(shape, Box):
                shapes.append((gid, "box", np.array([shape.width(), shape.depth(), shape.height()]) / 2))
            elif isinstance(shape, Cylinder):
                shapes.append((gid, "cylinder", np.array([shape.radius(), shape.length() / 2])))
            else:
                raise NotImplementedError(f"distance to spheres for a robot {type(shape).__name__} (boxes and cylinders only)")
        return shapes

    def distance_to_spheres_m(self, q_arm: np.ndarray, spheres_W: np.ndarray) -> float:
        """Smallest signed distance between the robot's geometry at q and spheres (N, 4):
        centres and radii, in closed form (no model to rebuild for each new obstacle)."""
        if spheres_W is None or not len(spheres_W):
            return np.inf
        self.plant.SetPositions(self.plant_context, self.full_q(q_arm))
        return self._distance_to_spheres(self.plant.get_geometry_query_input_port().Eval(self.plant_context), spheres_W)

    def arm_distance_to_points_m(self, q_arm: np.ndarray, points_W: np.ndarray) -> float:
        """Smallest signed distance from the arm's links (the gripper left out: it holds
        what the points may be of) at q to points (N, 3), in closed form."""
        points = np.asarray(points_W, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3:
            raise ValueError(f"points_W must be an (N, 3) array, got shape {points.shape}")
        if not len(points):
            return np.inf
        self.plant.SetPositions(self.plant_context, self.full_q(q_arm))
        query = self.plant.get_geometry_query_input_port().Eval(self.plant_context)
        return self._distance_to_spheres(query, np.column_stack([points, np.zeros(len(points))]),
                                         num_shapes=self._num_arm_shapes)

    def _clears(self, q_arm: np.ndarray, margin_m: float, spheres_W: np.ndarray | None) -> bool:
        """Whether q keeps ``margin_m`` from the spheres and from the table and the robot
        itself (``min_distance_m``), from one pose update; the spheres, cheaper, first."""
        self.plant.SetPositions(self.plant_context, self.full_q(q_arm))
        query = self.plant.get_geometry_query_input_port().Eval(self.plant_context)
        return self._distance_to_spheres(query, spheres_W) >= margin_m and self._min_distance(query) >= margin_m

    def _distance_to_spheres(self, query, spheres_W: np.ndarray, num_shapes: int | None = None) -> float:
        """The robot's shapes (the first ``num_shapes`` of them: the arm's come first, then
        the gripper's; None: all) against spheres (N, 4)."""
        if spheres_W is None or not len(spheres_W):
            return np.inf
        shapes = slice(None) if num_shapes is None else slice(0, num_shapes)
        poses = [query.GetPoseInWorld(gid) for gid, _, _ in self._robot_shapes[shapes]]
        R = np.stack([X.rotation().matrix() for X in poses])  # (S, 3, 3)
        t = np.stack([X.translation() for X in poses])
        return float(_shapes_to_spheres_min_distance(R, t, self._shape_dims[shapes], self._shape_is_box[shapes],
                                                     np.ascontiguousarray(spheres_W, dtype=float)))

    def _filter_neighbouring_links(self, plant, scene_graph) -> None:
        """Links two joints apart sit a centimetre from each other by design (the base
        and the upper arm, the wrists, the gripper's own parts); Drake filters only
        parent-child pairs, and these would pin every clearance constraint."""
        def geometries(names, instance):
            return [g for n in names for g in plant.GetCollisionGeometriesForBody(plant.GetBodyByName(n, instance))]

        groups = [
            geometries(("base_link", "shoulder_link", "upper_arm_link"), self.arm),
            geometries(("wrist_1_link", "wrist_2_link", "wrist_3_link"), self.arm)
            + instance_collision_geometries(plant, self.gripper),
        ]
        manager = scene_graph.collision_filter_manager()
        for group in groups:
            manager.Apply(CollisionFilterDeclaration().ExcludeWithin(GeometrySet(group)))
        # Wrist 1 can still fold onto the gripper (wrist 2 bent far; a planned carry did, at
        # 440 N in the simulation). Held a centimetre apart by the optimiser's clearance
        # constraint, the pair would rule out ordinary poses; it is checked on its own,
        # for contact, after solving (fold_clearance_m).
        gripper = instance_collision_geometries(plant, self.gripper)
        self._fold_pairs = [(a, b) for a in geometries(("wrist_1_link",), self.arm) for b in gripper]

    # Positions of the full plant are [arm (6), fingers (2)]; fingers stay open here.
    def full_q(self, q_arm: np.ndarray) -> np.ndarray:
        """The plant's positions (arm, then the open fingers) for arm joints q."""
        return np.concatenate([np.asarray(q_arm, float), self.finger_open])

    def tcp_pose(self, q_arm: np.ndarray) -> np.ndarray:
        """X_WG (4x4) of the gripper's tool-centre point at arm configuration q."""
        self.plant.SetPositions(self.plant_context, self.full_q(q_arm))
        return self.tcp_frame.CalcPoseInWorld(self.plant_context).GetAsMatrix4()

    def min_distance_m(self, q_arm: np.ndarray) -> float:
        """Smallest signed distance between robot geometry and the table or itself."""
        self.plant.SetPositions(self.plant_context, self.full_q(q_arm))
        return self._min_distance(self.plant.get_geometry_query_input_port().Eval(self.plant_context))

    @staticmethod
    def _min_distance(query) -> float:
        """The smallest signed distance, or ``DISTANCE_QUERY_RANGE_M`` when nothing is that
        close: every check compares it with a margin of a centimetre or two, and a query
        out to half a metre returned a thousand pairs (a carried object near the hand's
        spheres: 6 ms a configuration; out to 10 cm, a few and 0.05 ms)."""
        pairs = query.ComputeSignedDistancePairwiseClosestPoints(DISTANCE_QUERY_RANGE_M)
        return min((p.distance for p in pairs), default=DISTANCE_QUERY_RANGE_M)

    def path_min_distance_m(self, q_from: np.ndarray, q_to: np.ndarray, max_step_rad: float = 0.03) -> float:
        """Smallest robot-world distance along the straight joint-space segment."""
        q_from, q_to = np.asarray(q_from, float), np.asarray(q_to, float)
        n = max(2, int(np.ceil(np.max(np.abs(q_to - q_from)) / max_step_rad)) + 1)
        return min(self.min_distance_m(q_from + (q_to - q_from) * s) for s in np.linspace(0.0, 1.0, n))

    def solve_ik(
        self,
        X_WG: np.ndarray,
        q_seed: np.ndarray,
        *,
        position_tolerance_m: float = IK_POSITION_TOLERANCE_M,
        angle_tolerance_rad: float = math.radians(0.5),
        min_distance_m: float | None = 0.002,
    ) -> IkResult:
        """Arm joints that put the TCP at X_WG, near q_seed, clear of the table (by
        ``min_distance_m``; None: no collision check)."""
        X = RigidTransform(np.asarray(X_WG))
        if np.linalg.norm(X.translation() - SHOULDER_W_M) > MAX_TCP_REACH_M:
            return IkResult(None, False, reason="out of the UR5e's reach")
        # The exact solutions say at once when the numerical solve cannot succeed (which
        # would take it its whole iteration limit): none exists, or each one collides.
        exact = self.ik_solutions(X_WG)
        if not exact:
            return IkResult(None, False, reason="no exact IK solution (out of the UR5e's reach in that orientation)")
        # Nearest the seed first: that one usually clears, and the check stops there.
        nearest_first = sorted(exact.values(), key=lambda q: float(IK_SEED_WEIGHTS @ (_nearest_turn(q, q_seed) - q_seed) ** 2))
        if min_distance_m is not None and not any(self.min_distance_m(q) >= min_distance_m - IK_DISTANCE_SLACK_M
                                                  for q in nearest_first):
            return IkResult(None, False, reason=_every_solution_too_close(min_distance_m))
        # SNOPT from the seed, within the tolerances.
        ik = InverseKinematics(self.plant, self.plant_context)
        q = ik.q()
        tol = np.full(3, position_tolerance_m)
        ik.AddPositionConstraint(self.tcp_frame, np.zeros(3), self.plant.world_frame(), X.translation() - tol, X.translation() + tol)
        ik.AddOrientationConstraint(self.plant.world_frame(), X.rotation(), self.tcp_frame, RotationMatrix(), angle_tolerance_rad)
        if min_distance_m is not None:
            ik.AddMinimumDistanceLowerBoundConstraint(min_distance_m, 0.05)
        prog = ik.get_mutable_prog()
        # Fingers open and fixed; arm close to the seed (the shortest joint motion).
        prog.AddBoundingBoxConstraint(self.finger_open, self.finger_open, q[6:])
        seed = self.full_q(q_seed)
        prog.AddQuadraticErrorCost(np.diag(np.concatenate([IK_SEED_WEIGHTS, [0.0, 0.0]])), seed, q)
        # An infeasible solve gives up early: a good seed converges in a few dozen major
        # iterations.
        prog.SetSolverOption(SnoptSolver().solver_id(), "Major iterations limit", 150)
        result = Solve(prog, seed)
        if not result.is_success():
            return IkResult(None, False, reason=f"inverse kinematics found no solution ({result.get_solver_id().name()})")
        q_arm = result.GetSolution(q)[:6]
        err = float(np.linalg.norm(self.tcp_pose(q_arm)[:3, 3] - X.translation()))
        return IkResult(q_arm, True, err)

    def ik_solutions(self, X_WG: np.ndarray, branches=None) -> dict[int, np.ndarray]:
        """Every arm configuration (up to 8, closed form, by ``ur5e_ik`` branch; only
        ``branches`` when given) that puts the TCP exactly at X_WG, within the joint
        limits, whether or not it collides."""
        # base_link is the world; tool0 is the DH flange.
        T06 = X_BASE_LINK_DH.T @ np.asarray(X_WG, float) @ self._X_tcp_tool0
        lower, upper = self.q_lower[:6], self.q_upper[:6]
        return {b: q for b, q in inverse_kinematics(T06, branches=branches).items() if np.all(q >= lower) and np.all(q <= upper)}

    def branch(self, q_arm: np.ndarray) -> int | None:
        """The ``ur5e_ik`` branch of configuration q (None at a singularity)."""
        q_arm = np.asarray(q_arm, float)
        key = q_arm.tobytes()
        if key not in self._branches:  # the selection asks it of the same seed for every grasp search
            if len(self._branches) > 256:
                self._branches.clear()
            self._branches[key] = next((b for b, q in self.ik_solutions(self.tcp_pose(q_arm)).items()
                                        if np.allclose(np.cos(q - q_arm), 1.0, atol=1e-6)), None)
        return self._branches[key]

    def solve_ik_nearest(self, X_WG: np.ndarray, q_seed: np.ndarray, min_distance_m: float | None = 0.002,
                         branches=None, extra_spheres_W: np.ndarray | None = None) -> IkResult:
        """The closed-form IK nearest the seed (in ``solve_ik``'s weighted joint distance,
        each joint on its turn nearest the seed) of those that clear the world by
        ``min_distance_m``: the global answer to the question ``solve_ik`` answers locally,
        in a few milliseconds. ``branches``: only solutions on these ``ur5e_ik`` branches;
        ``extra_spheres_W`` (N, 4): obstacles besides the model's (``distance_to_spheres_m``)."""
        q_seed = np.asarray(q_seed, float)
        best, best_cost, nearest_colliding = None, np.inf, None
        for b, q in self.ik_solutions(X_WG, branches).items():
            q = _nearest_turn(q, q_seed)
            if np.any(q < self.q_lower[:6]) or np.any(q > self.q_upper[:6]):
                q = _nearest_turn(q, 0.0)
            cost = float(IK_SEED_WEIGHTS @ (q - q_seed) ** 2)
            if cost >= best_cost:
                continue
            if min_distance_m is not None and not self._clears(q, min_distance_m, extra_spheres_W):
                nearest_colliding = b
                continue
            best, best_cost, best_branch = q, cost, b
        if best is None:
            why = "no exact IK solution" if nearest_colliding is None else _every_solution_too_close(min_distance_m)
            return IkResult(None, False, reason=why + ("" if branches is None else " on the allowed arm branches"))
        return IkResult(best, True, 0.0, branch=best_branch)

    def fold_clearance_m(self, q_arm: np.ndarray) -> float:
        """The distance (m) between wrist 1 and the gripper at q (filtered from
        ``min_distance_m``; see ``_filter_neighbouring_links``)."""
        return self.clearances_m(q_arm)[1]

    def clearances_m(self, q_arm: np.ndarray) -> tuple[float, float]:
        """(``min_distance_m``, ``fold_clearance_m``) at q, from one geometry query."""
        self.plant.SetPositions(self.plant_context, self.full_q(q_arm))
        query = self.plant.get_geometry_query_input_port().Eval(self.plant_context)
        fold = min(query.ComputeSignedDistancePairClosestPoints(a, b).distance for a, b in self._fold_pairs)
        return self._min_distance(query), fold

    def clearances_and_tcp(self, q_arm: np.ndarray) -> tuple[float, float, np.ndarray]:
        """``clearances_m`` and ``tcp_pose`` at q, setting the arm's pose once."""
        distance, fold = self.clearances_m(q_arm)
        return distance, fold, self.tcp_frame.CalcPoseInWorld(self.plant_context).GetAsMatrix4()

    def closest_pairs(self, q_arm: np.ndarray, count: int = 3) -> list[tuple[str, str, float]]:
        """The ``count`` closest (geometry, geometry, distance) pairs at q: what a failed
        clearance check ran into."""
        self.plant.SetPositions(self.plant_context, self.full_q(q_arm))
        query = self.plant.get_geometry_query_input_port().Eval(self.plant_context)
        inspector = query.inspector()
        pairs = sorted(query.ComputeSignedDistancePairwiseClosestPoints(0.5), key=lambda p: p.distance)[:count]
        return [(inspector.GetName(p.id_A), inspector.GetName(p.id_B), float(p.distance)) for p in pairs]

    def nearest_turn(self, q_arm: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
        """The same configuration as ``q_arm`` with each joint on its turn nearest
        ``q_ref``'s, where that turn lies within the joint's limits (a UR5e joint turns
        two full turns, so one pose has up to two angles per joint, a whole turn apart)."""
        q = np.asarray(q_arm, float)
        near = _nearest_turn(q, np.asarray(q_ref, float))
        inside = (near >= self.q_lower[:6]) & (near <= self.q_upper[:6])
        return np.where(inside, near, q)

    def seed_towards(self, q_seed: np.ndarray, p_W: np.ndarray) -> np.ndarray:
        """``q_seed`` with the base joint turned so the TCP faces ``p_W``'s azimuth: an IK
        seed on the right side of the robot (SNOPT rarely swings the base by itself)."""
        q = np.array(q_seed, float)
        p_tcp = self.tcp_pose(q)[:3, 3]
        q[0] += math.atan2(p_W[1], p_W[0]) - math.atan2(p_tcp[1], p_tcp[0])
        q[0] = (q[0] + math.pi) % (2 * math.pi) - math.pi
        return q
