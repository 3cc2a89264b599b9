"""From an object and an imagined hand to the selected handover grasp, placed in the world.

candidates (antipodal, off the usage region) -> pickable from the table (geometry) ->
objective and hand clearance (selection) -> matching onto the real hand -> collision-free
IK at the handover pose and at the pick from the table, best grasp first.
"""

from __future__ import annotations

import dataclasses
import time
from functools import cache, lru_cache
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RotationMatrix

from handover.grasping import grasp_kernel
from handover.grasping.antipodal import GraspSearchConfig, GripperGeometry, clears_support, sample_antipodal_grasps
from handover.grasping.matching import matching_transform, place_handover, turned_imagined_hand
from handover.grasping.selection import SelectionConfig, gripper_hand_clearance, select_grasp
from handover.hand.closing import closing_sweep_vertices
from handover.objects.symmetry import object_symmetries
from handover.planning.approach import capsule_clearance
from handover.planning.arm_model import ArmModel
from handover.planning.trajectory import MotionLimits
from handover.planning.pick import (
    CARRY_PATCH_RADIUS_CAP_M,
    TABLE_PICK_IK_CLEARANCE_M,
    CarryTiltLimit,
    carry_tilt_limit,
    grip_force_for_mass_n,
    gravity_torque_margin,
    gravity_torque_margins,
)
from handover.pointsets import farthest_point_cover

# After the release the fingers back off this far along the gripper's axis before the
# arm turns for home: past the pads' 45 mm length from a grasp at their middle, 3.75 cm
# clear of where they held the object.
WITHDRAW_DISTANCE_M = 0.06
MIN_OBJECT_HEIGHT_M = 0.02  # the handed-over object stays this far above the table
# The arm's links (the gripper aside) keep this far from the object where it is handed
# over: the receiver's hand moves it as it meets and takes it (MEET_PRESS_M past the touch,
# then lifting and drawing it), and an arm lying a centimetre off it (the planner's own
# margin) was pressed on by it, and knocked it out of the hand as it withdrew.
HANDOVER_ARM_CLEARANCE_M = 0.03
MIN_PATCH_RADIUS_M = 0.006  # below this the pads hold an edge, not a face
MIN_TORQUE_MARGIN = 3.0  # twice what a slow table pick needs: the carry accelerates the object
MIN_CARRY_TORQUE_MARGIN = 1.5  # along the carry, with the patch radius capped (pick.CARRY_PATCH_RADIUS_CAP_M)
from handover.types import (
    Failure,
    FingerMounting,
    GraspCandidate,
    GraspSelection,
    HandFrame,
    HandoverPlacement,
    HandPose,
    ImaginedHand,
)


@dataclass(frozen=True)
class HandoverGraspResult:
    selection: GraspSelection
    placement: HandoverPlacement | None
    num_candidates: int
    num_pickable: int
    timings_s: dict = field(default_factory=dict)


@lru_cache(maxsize=64)
def handover_grasp_candidates(object_model, mounting: FingerMounting, num_points: int = 1024, seed: int = 0,
                              avoid_usage_region: bool = True, table_pose_key: tuple | None = None):
    """The object's grasp candidates off its usage region. They do not depend on the hand,
    so they are computed once per object, mounting and seed and reused.
    ``table_pose_key`` (``_pose_key`` of the object lying on the table): the candidates
    that pick it from there, as the same grasp picks it and hands it over (no regrasp);
    grasps low on a flat object are raised until the fingertips clear the table, holding
    it with the lower end of the pads."""
    cloud = object_model.sample_point_cloud(num_points, seed)
    # About 10 000 candidates judged (at least 100 kept for most free objects that fit;
    # fewer on the table, which rules out those from below and the side).
    config = GraspSearchConfig(avoid_usage_region=avoid_usage_region, num_seed_points=400, num_approach_angles=8, seed=seed)
    X_SO = None if table_pose_key is None else _support_pose(table_pose_key)
    candidates, rejected = sample_antipodal_grasps(cloud, GripperGeometry.for_mounting(mounting), config, X_SO)
    return tuple(candidates), rejected


def carry_tilt(grasp: GraspCandidate, object_model) -> CarryTiltLimit | None:
    """The tilts the carry keeps a selected grasp's object to: those in which it holds
    with ``MIN_CARRY_TORQUE_MARGIN`` (selection required the table and handover poses to
    be among them); None when every orientation holds."""
    return carry_tilt_limit(grasp, object_model.com_O_m, object_model.mass_kg, grip_force_for_mass_n(object_model.mass_kg),
                            MIN_CARRY_TORQUE_MARGIN)


UNPICKABLE = "cannot be picked from the table"  # the gripper would meet the table, or come from below


def table_pickable(candidates, object_model, X_WO_table: np.ndarray, gripper: GripperGeometry) -> tuple[np.ndarray, dict]:
    """Which grasps pick the object from the table and hold it there (the same grasp picks
    it and hands it over: no regrasp), and why the others do not."""
    rejected: dict[str, int] = {}
    if not candidates:
        return np.zeros(0, dtype=bool), rejected
    force = grip_force_for_mass_n(object_model.mass_kg)
    com = np.asarray(object_model.com_O_m)
    X = np.stack([g.X_OG for g in candidates])
    up = (X_WO_table[None] @ X)[:, 2, 2]
    pickable = clears_support(X, X_WO_table, gripper, GraspSearchConfig.support_clearance_m) & (up <= 0.3)
    n_unpickable = int((~pickable).sum())
    if n_unpickable:
        rejected[UNPICKABLE] = n_unpickable
    # The grasp must also hold the object against gravity's twist while it is lifted.
    holds = gravity_torque_margins(candidates, X_WO_table, com, object_model.mass_kg, force) >= MIN_TORQUE_MARGIN
    # ... and while the carry turns it: the carry keeps to the tilts that hold
    # (pick.carry_tilt_limit), so they must include the table pose (and, per hand, the
    # handover pose). Patches counted at most pick.CARRY_PATCH_RADIUS_CAP_M, as measured.
    holds &= gravity_torque_margins(candidates, X_WO_table, com, object_model.mass_kg, force,
                                    patch_cap_m=CARRY_PATCH_RADIUS_CAP_M) >= MIN_CARRY_TORQUE_MARGIN
    # Pads resting on a sliver of the object (an edge, the rim of a cap) slide off.
    holds &= np.array([g.contact_patch_radius_m >= MIN_PATCH_RADIUS_M for g in candidates])
    n_twist = int((pickable & ~holds).sum())
    if n_twist:
        rejected["would twist, creep or slide out of the grip when lifted or carried (stability)"] = n_twist
    return pickable & holds, rejected


@lru_cache(maxsize=64)
def _pickable_candidates(object_model, mounting: FingerMounting, X_key: tuple, num_points: int = 1024, seed: int = 0,
                         avoid_usage_region: bool = True) -> tuple[np.ndarray, dict]:
    """``table_pickable`` of the object's candidates at one table pose: it depends on
    neither the hand nor the request, so every imagined hand and request reuses it."""
    candidates, _ = handover_grasp_candidates(object_model, mounting, num_points, seed, avoid_usage_region, X_key)
    mask, why_not = table_pickable(candidates, object_model, _support_pose(X_key), GripperGeometry.for_mounting(mounting))
    mask.setflags(write=False)
    return mask, why_not


def _pose_key(X_WO_table: np.ndarray) -> tuple:
    """The cache key of an object's pose on the table: the table's plane in the object's
    frame (the world's up axis in O, and O's height), rounded so the same pose computed
    twice hits it. Every table check (approach from below, fingertips clear of the
    table, gravity's twist) depends on nothing else: the object's yaw and where it lies
    on the table leave its candidates unchanged, so they are computed once per object."""
    X = np.asarray(X_WO_table, float)
    return tuple(np.round(np.concatenate([X[2, :3], X[2, 3:4]]), 6).tolist())


def _support_pose(key: tuple) -> np.ndarray:
    """A pose of the object on the table with the key's plane (one of the yaws and
    places that share it; the world's z row is all the table checks read)."""
    up_O, height = np.asarray(key[:3], float), float(key[3])
    X = np.eye(4)
    X[:3, :3] = RotationMatrix.MakeFromOneVector(up_O, 2).matrix().T  # row 2 = up_O
    X[2, 3] = height
    return X


@lru_cache(maxsize=64)
def _grasp_counts(object_id: str, mounting: FingerMounting, X_key: tuple) -> tuple[int, int]:
    """(grasps that pick the object from the table and hold it, grasps that fit it)."""
    from handover.objects import load_object

    obj = load_object(object_id)
    mask, _ = _pickable_candidates(obj, mounting, X_key)
    return int(mask.sum()), len(mask)


def best_mounting(object_id: str, X_WO_table: np.ndarray) -> FingerMounting:
    """The 2FG7 finger mounting with the most grasps that pick this object from the table,
    then the most that fit it (inward when neither has any). The fingers are turned by
    hand on the real gripper: this says which way to fit them for the object."""
    key = _pose_key(X_WO_table)
    counts = {m: _grasp_counts(object_id, m, key) for m in (FingerMounting.INWARD, FingerMounting.OUTWARD)}
    return max(counts, key=lambda m: (counts[m], m == FingerMounting.INWARD))


@lru_cache(maxsize=64)
def _hull_vertices_O(object_model) -> np.ndarray:
    """The vertices of the object mesh's convex hull (object frame)."""
    return np.asarray(object_model.mesh.convex_hull.vertices, float)


HAND_SPHERE_COVER_M = 0.002  # every hand vertex this near a sphere's surface (200 on a hand covered it to 1-1.5 mm)


def hand_surface_W(pose: HandPose, making_way: bool = False) -> np.ndarray:
    """A posed hand's surface vertices (V, 3); ``making_way``: also as the hand opens to let
    the object in (``hand.closing.opened_hand_pose``), stacked after them (2V, 3): the
    fingers straighten towards the approaching gripper, and the gripper's body struck an
    opened fingertip that the hand as seen kept clear of."""
    from handover.hand import get_hand_model
    from handover.hand.closing import opened_hand_pose

    model = get_hand_model(pose.side)
    vertices, _ = model.pose_hand(pose)
    if making_way:
        vertices = np.vstack([vertices, model.pose_hand(opened_hand_pose(pose))[0]])
    return vertices


def observed_hand_obstacles(observation, making_way: bool = False) -> tuple[np.ndarray | None, tuple[np.ndarray, np.ndarray] | None]:
    """From a perceived hand (HandObservation): its surface (``hand_surface_W`` of the
    fitted pose, ``making_way`` or not) and its forearm, a capsule back from the wrist
    along the forearm's seen axis (where it was not seen, opposite the hand's direction)."""
    vertices = None if observation.pose is None else hand_surface_W(observation.pose, making_way)
    forearm = None
    if observation.keypoints_W_m is not None and observation.frame is not None:
        wrist = observation.keypoints_W_m[0]
        axis = -observation.frame.direction if observation.forearm_axis_W is None else observation.forearm_axis_W
        forearm = (wrist + axis * 0.04, wrist + axis * 0.28)
    return vertices, forearm


def hand_obstacle_spheres(vertices_W: np.ndarray, radius_m: float = 0.008, cover_m: float = HAND_SPHERE_COVER_M) -> np.ndarray:
    """Spheres over the receiving hand's surface, for collision checks: centred on
    vertices picked by farthest-point sampling until every vertex lies within ``cover_m``
    of one's surface (120 vertices picked evenly by index left some 19 mm outside all of
    them, and the gripper brushed the receiver's fingertips). A hand as seen takes about
    185; as seen and opened (``observed_hand_obstacles(making_way=True)``), about 240.
    Each sphere costs the planner's robot model, built for every plan."""
    vertices_W = np.asarray(vertices_W, float)
    idx = farthest_point_cover(vertices_W, radius_m + cover_m)
    return np.column_stack([vertices_W[idx], np.full(len(idx), radius_m)])


FOREARM_RADIUS_M = 0.035  # a forearm near the wrist (the simulated receiver's capsule)
# The object goes into the hand and never onto the arm: at the handover pose and all along
# the final approach it keeps this far off the forearm (carried into it at the approach's
# speed, a hammer's head struck it at 117 N).
FOREARM_OBJECT_CLEARANCE_M = 0.01


def hand_obstacles(hand_vertices_W: np.ndarray | None, forearm_W) -> dict:
    """``ArmModel`` keyword arguments for the receiving hand (spheres over its surface) and
    forearm (a capsule from the wrist back), either of which may be unknown (None)."""
    return {
        "sphere_obstacles_W": None if hand_vertices_W is None else hand_obstacle_spheres(hand_vertices_W),
        "capsule_obstacles_W": () if forearm_W is None else ((forearm_W[0], forearm_W[1], FOREARM_RADIUS_M),),
    }


@lru_cache(maxsize=4)
def _robot_on_table(mounting: FingerMounting) -> ArmModel:
    """The UR5e, its gripper and the table, built once per mounting: the reach checks add
    the receiving hand as spheres checked in closed form, not as geometry to rebuild."""
    return ArmModel(mounting)


def capsule_spheres(a: np.ndarray, b: np.ndarray, radius_m: float, sagitta_m: float = 1e-4) -> np.ndarray:
    """Spheres (N, 4) along a capsule, close enough that their union's surface lies within
    ``sagitta_m`` of the capsule's."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    spacing = 2.0 * np.sqrt(radius_m**2 - (radius_m - sagitta_m) ** 2)
    n = int(np.ceil(np.linalg.norm(b - a) / spacing)) + 1
    s = np.linspace(0.0, 1.0, n)[:, None]
    return np.column_stack([a + s * (b - a), np.full(n, radius_m)])


def backed_off(X_WG: np.ndarray, distance_m: float) -> np.ndarray:
    """The gripper pose ``distance_m`` back along its approach axis z_G (a pre-grasp)."""
    X = np.array(X_WG, float)
    X[:3, 3] -= X[:3, 2] * distance_m
    return X


@dataclass(frozen=True)
class ReachCheck:
    """The arm model of the reach checks and the receiving hand's and forearm's spheres.
    ``pick_ik``: the table picks already judged with them (they depend on neither the
    imagined hand nor the handover pose, so every imagined hand tried reuses them); with
    ``pre_ik`` and ``approach_clear`` they are keyed by the pick's pose, so one ReachCheck
    serves one object (``select_over_imagined_hands`` makes one per selection)."""

    arm: ArmModel
    obstacle_spheres_W: np.ndarray  # (N, 4)
    pick_ik: dict = field(default_factory=dict)
    pre_ik: dict = field(default_factory=dict)
    # The pick's approach (approach_clearance_m) and the pre-grasp's clearance, with the object.
    approach_clear: dict = field(default_factory=dict)

    def pre_grasp_ik(self, X_pick: np.ndarray, q_pick: np.ndarray):
        """The pre-grasp (``PREGRASP_DISTANCE_M`` back along the approach) on the pick's
        arm branch and nearest it, as the planner goes there first (memoised)."""
        key = X_pick.tobytes()
        if key not in self.pre_ik:
            X_pre = backed_off(X_pick, PREGRASP_DISTANCE_M)
            branch = self.arm.branch(q_pick)
            self.pre_ik[key] = self.arm.solve_ik_nearest(X_pre, q_pick, min_distance_m=PREGRASP_CLEARANCE_M,
                                                         branches=None if branch is None else (branch,),
                                                         extra_spheres_W=self.obstacle_spheres_W)
        return self.pre_ik[key]


PREGRASP_DISTANCE_M = 0.08  # the pick's straight approach starts this far back from the grasp
PREGRASP_CLEARANCE_M = MotionLimits.min_clearance_m  # as the planner solves the pre-grasp
# Poses along the pick's approach (back from the grasp) checked against the object's own
# collision model; the planner checks the whole line densely, this rules out before it
# the grasps that would fail there.
APPROACH_CHECK_BACK_OFFS_M = (0.0, 0.01, 0.02, 0.04, 0.06)


@lru_cache(maxsize=8)
def _robot_with_object(mounting: FingerMounting, sdf_path: str, X_WO_key: bytes) -> ArmModel:
    """The UR5e on its table with the object where it lies, as the planner models the pick
    (built once per object and pose)."""
    return ArmModel(mounting, obstacles=((sdf_path, np.frombuffer(X_WO_key).reshape(4, 4)),))


def approach_clearance_m(arm: ArmModel, X_pick: np.ndarray, q_pick: np.ndarray) -> float | None:
    """The least clearance (m; negative: depth) between the robot and the world (the object
    among it) at the grasp and back along its approach (``APPROACH_CHECK_BACK_OFFS_M``), on
    the pick's arm branch: what the grasp evaluator judged on the point cloud, measured
    on the collision model. None where the arm cannot follow the line on that branch."""
    branch = arm.branch(q_pick)
    q_prev, least = np.asarray(q_pick, float), np.inf
    for back in APPROACH_CHECK_BACK_OFFS_M:
        r = arm.solve_ik_nearest(backed_off(X_pick, back), q_prev, min_distance_m=None, branches=None if branch is None else (branch,))
        if not r.success:
            return None
        least = min(least, arm.min_distance_m(r.q))
        q_prev = r.q
    return float(least)


DEFAULT_IK_SEED = np.array([0.0, -1.9, 1.9, -1.5708, -1.5708, 0.0])  # the arm over the table, elbow up
DEFAULT_IK_SEED.setflags(write=False)


def prepare_grasp_stage(mounting: FingerMounting | str | None, check_reach: bool = True) -> None:
    """What a process needs once before its first grasp search: the compiled candidate
    checks loaded and, for the reach checks, the robot-on-table model of the mounting
    (None: both mountings, for "auto"). Called when a grasp stage is built, so a
    handover's selection time is the selection's."""
    grasp_kernel.warm_up()
    if check_reach:
        for m in (FingerMounting.INWARD, FingerMounting.OUTWARD) if mounting is None else (FingerMounting(mounting),):
            arm = _robot_on_table(m)
            q = DEFAULT_IK_SEED
            arm.branch(q)  # the compiled IK and sphere distances load too
            arm.distance_to_spheres_m(q, np.array([[1.0, 0.0, 1.0, 0.01]]))


def clear_grasp_caches() -> None:
    """Forgets every object's candidates and table checks (not the robot models): the
    next grasp search of each object starts afresh, as a new process's would."""
    for cached in (handover_grasp_candidates, _pickable_candidates, _grasp_counts):
        cached.cache_clear()


def reach_check(mounting, real_hand_vertices_W: np.ndarray | None, forearm_W) -> ReachCheck:
    """The UR5e on its table with the receiving hand (``hand_obstacle_spheres``) and forearm
    (a capsule of spheres) as obstacles, for the IK checks at the handover and the pick."""
    spheres = [np.zeros((0, 4))]
    if real_hand_vertices_W is not None:
        spheres.append(hand_obstacle_spheres(real_hand_vertices_W))
    if forearm_W is not None:
        spheres.append(capsule_spheres(forearm_W[0], forearm_W[1], FOREARM_RADIUS_M))
    return ReachCheck(_robot_on_table(FingerMounting(mounting)), np.concatenate(spheres))


def select_handover_grasp(
    object_model,
    imagined: ImaginedHand,
    real_hand: HandFrame,
    mounting: FingerMounting | str,
    X_WO_table: np.ndarray,
    *,
    real_hand_vertices_W: np.ndarray | None = None,
    forearm_W: tuple[np.ndarray, np.ndarray] | None = None,
    q_seed: np.ndarray | None = None,
    check_reach: bool = True,
    num_points: int = 1024,
    seed: int = 0,
    selection: SelectionConfig = SelectionConfig(),
    avoid_usage_region: bool = True,
    reach: ReachCheck | None = None,
    real_hand_pose: HandPose | None = None,
) -> HandoverGraspResult:
    """``reach``: the reach checks' obstacles (``reach_check``), when the caller already
    has them for this hand; else they are made here. ``real_hand_pose``: the perceived
    hand's fitted pose (world); with it and ``check_reach`` (the checks at the handover
    pose), a grasp the receiver's fingers would close onto as they take the object
    (``closing_sweep_vertices``), or that the gripper would slide off into, is passed over."""
    t0 = time.perf_counter()
    gripper = GripperGeometry.for_mounting(mounting)
    table_key = _pose_key(X_WO_table)
    candidates, rejected = handover_grasp_candidates(object_model, FingerMounting(mounting), num_points, seed, avoid_usage_region,
                                                     table_key)
    rejected = dict(rejected)
    t_candidates = time.perf_counter() - t0
    force = grip_force_for_mass_n(object_model.mass_kg)
    com = np.asarray(object_model.com_O_m)
    pickable, why_not = _pickable_candidates(object_model, FingerMounting(mounting), table_key, num_points, seed,
                                             avoid_usage_region)
    rejected.update(why_not)
    pickable_candidates = [g for g, ok in zip(candidates, pickable) if ok]
    t_table = time.perf_counter() - t0 - t_candidates
    feasible = None
    if check_reach:
        reach = reach if reach is not None else reach_check(mounting, real_hand_vertices_W, forearm_W)
        arm, obstacles = reach.arm, reach.obstacle_spheres_W
        q_seed = np.asarray(q_seed if q_seed is not None else DEFAULT_IK_SEED)

        seed_branch = arm.branch(q_seed)
        if seed_branch is None:
            raise ValueError(f"the IK seed {np.round(q_seed, 3).tolist()} is at a singularity of the UR5e; give one off it")
        # The matching places the object the same way whichever grasp holds it: its pose at
        # the handover, and so its lowest point, are the imagined hand's, not the grasp's
        # (the lowest point of a mesh under a rigid motion is one of its hull's vertices).
        H = matching_transform(imagined.frame_O, real_hand)
        lowest = float((_hull_vertices_O(object_model) @ H[:3, :3].T + H[:3, 3])[:, 2].min())
        # Its surface there (sampled: the hull's vertices lie only on its rims and corners).
        object_surface_W = cache(lambda: _surface_points_O(object_model, num_points, seed) @ H[:3, :3].T + H[:3, 3])
        on_forearm = forearm_W is not None and capsule_clearance(
            object_model.mesh_vertices_O() @ H[:3, :3].T + H[:3, 3], (*forearm_W, FOREARM_RADIUS_M)) < FOREARM_OBJECT_CLEARANCE_M

        # The closing fingers, predicted when a grasp is first judged (none is, where the
        # object would lie on the forearm or no grasp clears the imagined hand). "quality":
        # the ablation that ignores the hand.
        check_closing = real_hand_pose is not None and selection.strategy != "quality"
        closing_fingers_O = cache(lambda: _closing_fingers_O(object_model, real_hand_pose, H, num_points, seed))

        def feasible(g: GraspCandidate):
            if check_closing and _clearance_to_closing_fingers_m(g, closing_fingers_O(), gripper) < CLOSING_FINGERS_CLEARANCE_M:
                return (False, "the receiver's fingers would close onto the gripper as they take the object (safe)",
                        {"failure": Failure.GRASP_NEAR_HAND})
            margin = gravity_torque_margin(g, H, com, object_model.mass_kg, force)
            capped = gravity_torque_margins([g], H, com, object_model.mass_kg, force, CARRY_PATCH_RADIUS_CAP_M)[0]
            if margin < MIN_TORQUE_MARGIN or capped < MIN_CARRY_TORQUE_MARGIN:
                return False, "would twist out of the grip at the handover pose (stability)", {"failure": Failure.NO_GRASP_HOLDS}
            if lowest < MIN_OBJECT_HEIGHT_M:
                return False, "the object would reach into the table at the handover pose (reach)", {}
            # Closed-form IK on the seed's arm branch, a few milliseconds a check (the
            # numerical solve takes tens, and fails slowly). The branch is the one a local
            # solver from the seed keeps to, and both poses on it let the carry between
            # them run without a swing through a singularity (a wrist flip folds wrist 1
            # onto the gripper).
            X_WG = H @ g.X_OG
            seed_h = arm.seed_towards(q_seed, X_WG[:3, 3])
            handover = arm.solve_ik_nearest(X_WG, seed_h, min_distance_m=0.005, branches=(seed_branch,),
                                            extra_spheres_W=obstacles)
            if not handover.success:
                return False, "no collision-free IK at the handover pose", {}
            if arm.arm_distance_to_points_m(handover.q, object_surface_W()) < HANDOVER_ARM_CLEARANCE_M:
                return False, "the arm would lie against the object where the receiver takes it", {}
            X_pick = X_WO_table @ g.X_OG
            key = (X_pick.tobytes(), q_seed.tobytes())
            if key not in reach.pick_ik:
                reach.pick_ik[key] = arm.solve_ik_nearest(X_pick, arm.seed_towards(q_seed, X_pick[:3, 3]),
                                                          min_distance_m=TABLE_PICK_IK_CLEARANCE_M,
                                                          branches=(seed_branch,), extra_spheres_W=obstacles)
            pick = reach.pick_ik[key]
            if not pick.success:
                return False, "pick from the table unreachable", {}
            pre = reach.pre_grasp_ik(X_pick, pick.q)
            if not pre.success:
                return False, "pre-grasp unreachable (backed off along the approach)", {}
            if key not in reach.approach_clear:
                # Built when a grasp first gets this far (once per object pose: about 0.1 s).
                with_object = _robot_with_object(FingerMounting(mounting), str(object_model.sdf_path),
                                                 np.ascontiguousarray(X_WO_table, float).tobytes())
                reach.approach_clear[key] = (approach_clearance_m(with_object, X_pick, pick.q),
                                             with_object.min_distance_m(pre.q))
            clearance, pre_clearance = reach.approach_clear[key]
            if clearance is None:
                return False, "the approach to the pick unreachable on the pick's arm branch", {}
            if clearance < 0.0:
                return False, "the gripper would run into the object on the approach (its collision model)", {}
            if pre_clearance < PREGRASP_CLEARANCE_M:
                # The planner solves the pre-grasp so, with the object among the obstacles.
                return False, "the pre-grasp comes too near the object (its collision model)", {}
            return True, "", {"q_handover_rad": handover.q, "q_pick_rad": pick.q}

    t1 = time.perf_counter()
    size = float(np.max(object_model.extents_m))
    if candidates and not pickable_candidates:
        # Out of reach of the table pick only if geometry ruled out every grasp; else the
        # ones that could be picked would not hold (stability).
        geometric = why_not.get(UNPICKABLE, 0)
        if geometric >= len(candidates):
            failure = Failure.GRASP_OUT_OF_REACH
            why = f"none of the {len(candidates)} grasps that fit can pick the object from the table (reach)"
        else:
            failure = Failure.NO_GRASP_HOLDS
            why = (f"of the {len(candidates)} grasps that fit, {len(candidates) - geometric} can pick the object from the "
                   "table but would twist, creep or slide out of the grip when lifted or carried (stability)")
        result = GraspSelection(False, num_candidates=0, rejected=rejected, reason=f"no feasible grasp: {why}", failure=failure)
    elif check_reach and on_forearm:
        # Where the matching puts the object, whichever grasp holds it: no grasp can help.
        result = GraspSelection(False, num_candidates=len(pickable_candidates), rejected=rejected, failure=Failure.GRASP_OUT_OF_REACH,
                                reason="no feasible grasp: the object would lie on the receiver's forearm at the handover pose "
                                       f"(within {FOREARM_OBJECT_CLEARANCE_M * 100:.0f} cm of it; reach)")
    else:
        result = select_grasp(list(pickable_candidates), imagined, gripper, size, selection, feasible, rejected)
    t_select = time.perf_counter() - t1
    placement = place_handover(imagined.frame_O, real_hand, result.grasp.X_OG) if result.feasible else None
    timings = {"candidates_s": t_candidates, "table_checks_s": t_table, "selection_s": t_select, **result.timings_s,
               "total_s": time.perf_counter() - t0}
    # The selection carries the whole stage's time, so whoever holds only it (the
    # selection system's output) still sees it.
    return HandoverGraspResult(
        selection=dataclasses.replace(result, timings_s=timings),
        placement=placement,
        num_candidates=len(candidates),
        num_pickable=len(pickable_candidates),
        timings_s=timings,
    )


# The gripper keeps this clear of where the receiver's fingers will close. The prediction
# is rough (the perceived pose's error, the person's own way of closing): of twelve
# handovers in which the simulated receiver's fingers met the gripper (nine of them cans),
# this margin kept six clear. Without the hand's move to meet the object in the
# prediction, neither it nor 5 mm kept any.
CLOSING_FINGERS_CLEARANCE_M = 0.015


@lru_cache(maxsize=64)
def _surface_points_O(object_model, num_points: int, seed: int) -> np.ndarray:
    return np.asarray(object_model.sample_point_cloud(num_points, seed).points_O_m, float)


def _clearance_to_closing_fingers_m(g: GraspCandidate, closing_O: np.ndarray, gripper: GripperGeometry) -> float:
    """The gripper's clearance from the closing hand at the grasp, and, opened (the
    sequencer opens the fingers before the arm moves), as it slides back off the object
    along its axis after the release (``WITHDRAW_DISTANCE_M``, in steps)."""
    opened = [dataclasses.replace(g, X_OG=backed_off(g.X_OG, d), width_m=gripper.max_width_m)
              for d in np.linspace(0.0, WITHDRAW_DISTANCE_M, 4)]
    return float(gripper_hand_clearance([g, *opened], closing_O, gripper).min())


def _closing_fingers_O(object_model, real_hand_pose: HandPose, H: np.ndarray, num_points: int, seed: int) -> np.ndarray:
    """The receiver's hand as it closes on the object that the matching placed at H
    (``closing_sweep_vertices``), in the object's frame."""
    points_O = _surface_points_O(object_model, num_points, seed)
    sweep_W = closing_sweep_vertices(real_hand_pose, points_O @ H[:3, :3].T + H[:3, 3])
    H_inv = np.linalg.inv(H)
    return sweep_W @ H_inv[:3, :3].T + H_inv[:3, 3]


# After the configuration chosen, this many more with a feasible grasp go with the
# selection as fallbacks for the planner, looked for among this many more tried.
OTHER_CONFIGURATIONS = 1
OTHER_CONFIGURATIONS_TRIED = 3


# An imagined configuration that would leave the object farther than this from the
# receiving point (``hand.receiving_point``: where the receiver takes it) is tried after
# those that do not; the margin under the benchmark's 10 cm is for the perceived hand's error.
NEAR_RECEIVING_POINT_M = 0.08


def object_distance_to_point_m(object_model, imagined: ImaginedHand, real_hand: HandFrame, point_W: np.ndarray) -> float:
    """How near the object comes to ``point_W`` where the matching puts it, the imagined
    hand on the real one (its mesh's nearest vertex: a bound from above)."""
    H = matching_transform(imagined.frame_O, real_hand)
    vertices_W = object_model.mesh_vertices_O() @ H[:3, :3].T + H[:3, 3]
    return float(np.min(np.linalg.norm(vertices_W - np.asarray(point_W, float), axis=1)))


def select_over_imagined_hands(object_model, hands, real_hand: HandFrame, mounting, X_WO_table: np.ndarray, *,
                               real_hand_vertices_W: np.ndarray | None = None, forearm_W=None, check_reach: bool = True,
                               receiving_point_W: np.ndarray | None = None, real_hand_pose: HandPose | None = None,
                               other_configurations: int = OTHER_CONFIGURATIONS, **selection_kwargs,
                               ) -> tuple[HandoverGraspResult, ImaginedHand]:
    """The imagined hands best first: the first for which a grasp is feasible is kept (the
    imagery proposes several configurations; the robot uses the first it can carry out).
    With the real hand's ``receiving_point_W`` (``hand.receiving_point``), those that put
    the object more than ``NEAR_RECEIVING_POINT_M`` from it go last (in their order): the
    receiver takes an object there, and one held far out at the fingertips was not.
    After them, the same hands holding the object turned by each of its symmetries
    (``object_symmetries``); for an S0 object with none feasible off its usage region,
    all of these again with grasps on it allowed.
    Returns that result and hand, or the first tried's result when none has one; the
    timings add up every hand tried. The next ``other_configurations`` hands with a
    feasible grasp (within ``OTHER_CONFIGURATIONS_TRIED`` more tried) follow the selection's
    own fallbacks in its ``fallbacks``, each with its handover pose (``other_configuration_X_WO``),
    from the same pass: where no grasp's motion can be planned for the configuration
    chosen, the planner turns to another. ``selection_kwargs`` go to ``select_handover_grasp``."""
    if not hands:
        raise ValueError("select_over_imagined_hands needs at least one imagined hand")
    if receiving_point_W is not None:
        far = [object_distance_to_point_m(object_model, h, real_hand, receiving_point_W) > NEAR_RECEIVING_POINT_M for h in hands]
        hands = [h for h, f in zip(hands, far) if not f] + [h for h, f in zip(hands, far) if f]
    t0 = time.perf_counter()
    reach = reach_check(mounting, real_hand_vertices_W, forearm_W) if check_reach else None  # one for every hand
    t_reach = time.perf_counter() - t0
    total, first, tried = t_reach, None, 0
    # Off the usage region first. An S0 object's usage region is where the receiver's hand
    # goes, not a part the gripper must never touch (the benchmark's affordance check is
    # for the S1 tools): when no grasp off it is feasible (a can's lid and foot hold none
    # that survives the carry), the rest of it is tried, the hand-avoiding selection
    # keeping the gripper clear of the hand.
    passes = [selection_kwargs]
    if selection_kwargs.get("avoid_usage_region", True) and object_model.object_set == "S0":
        passes.append({**selection_kwargs, "avoid_usage_region": False})
    # Then each hand as it holds the object turned by one of its symmetries (a can about
    # its axis, a screwdriver half a turn about its shaft): the same hold, met by the
    # table grasp from another side (a flat tool's grasp from above, say, that the turn in
    # the hand would otherwise present from below). Made only when reached.
    def candidates():
        for kwargs in passes:
            yield from ((kwargs, h) for h in hands)
            yield from ((kwargs, turned_imagined_hand(h, X)) for h in hands for X in object_symmetries(object_model))

    chosen, chosen_pass, others, tried_after = None, None, [], 0
    for kwargs, imagined in candidates():
        if chosen is not None and (len(others) >= other_configurations or tried_after >= OTHER_CONFIGURATIONS_TRIED
                                   or kwargs is not chosen_pass):
            break  # (the fallbacks keep to the chosen pass: on the usage region only where it is)
        result = select_handover_grasp(object_model, imagined, real_hand, mounting, X_WO_table,
                                       real_hand_vertices_W=real_hand_vertices_W, forearm_W=forearm_W,
                                       check_reach=check_reach, reach=reach, real_hand_pose=real_hand_pose, **kwargs)
        total += result.timings_s.get("total_s", 0.0)
        tried += 1
        first = first or (result, imagined)
        if chosen is not None:
            tried_after += 1
            if result.selection.feasible:
                others.append(result)
        elif result.selection.feasible:
            chosen, chosen_pass = (result, imagined), kwargs
    result, imagined = chosen or first
    selection = result.selection
    if chosen is not None and others:
        more = tuple(dataclasses.replace(option, fallbacks=(), other_configuration_X_WO=other.placement.X_WO)
                     for other in others for option in (other.selection, *other.selection.fallbacks))
        selection = dataclasses.replace(selection, fallbacks=selection.fallbacks + more)
    # (hands_tried: up to the one chosen; the others were tried for fallbacks.)
    timings = {"reach_model_s": t_reach, **result.timings_s, "total_s": total, "hands_tried": float(tried - tried_after),
               "fallback_hands_tried": float(tried_after)}
    return dataclasses.replace(result, selection=dataclasses.replace(selection, timings_s=timings), timings_s=timings), imagined
