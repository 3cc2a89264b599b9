"""Trajectory optimisation for the UR5e: collision-free transits within the limits, straight
approaches, and the slow zone near the person."""

import numpy as np
import pytest
from pydrake.math import RotationMatrix

from handover.hand import sample_receiving_hand
from handover.planning.arm_model import ArmModel
from handover.planning.handover_grasp import hand_obstacle_spheres
from handover.planning.trajectory import (
    MotionLimits,
    PlanningError,
    dense_samples,
    limit_speed_near,
    max_tcp_speed,
    max_tcp_speed_near,
    plan_straight,
    plan_transit,
)

HOME = np.array([0.0, -1.9, 1.9, -1.5708, -1.5708, 0.0])


@pytest.fixture(scope="module")
def world():
    hand = sample_receiving_hand(0, side="right", beta=np.zeros(10))
    arm = ArmModel("inward", sphere_obstacles_W=hand_obstacle_spheres(hand.vertices_W_m),
                   capsule_obstacles_W=((hand.pose.translation_m, hand.elbow_W_m, 0.035),))
    X = np.eye(4)
    X[:3, :3] = np.diag([1.0, -1.0, -1.0])  # pointing down
    X[:3, 3] = [0.2, -0.45, 0.15]
    goal = arm.solve_ik(X, arm.seed_towards(HOME, X[:3, 3]))
    assert goal.success
    return arm, hand, X, goal.q


def test_transit_is_collision_free_and_within_the_limits(world):
    arm, _, _, q_goal = world
    limits = MotionLimits()
    seg = plan_transit(arm, "transit", HOME, q_goal, limits)
    ts, qs = dense_samples(seg.trajectory, 0.005)
    np.testing.assert_allclose(qs[:, 0], HOME, atol=1e-6)
    np.testing.assert_allclose(qs[:, -1], q_goal, atol=1e-4)
    v = np.diff(qs, axis=1) / np.diff(ts)
    assert np.all(np.abs(v) <= limits.velocity_rad_s[:, None] * 1.05)
    assert min(arm.min_distance_m(q) for q in qs.T[::4]) >= limits.check_clearance_m
    assert seg.duration_s < 4.0


def test_straight_approach_keeps_the_tcp_on_the_line(world):
    arm, _, X, q_goal = world
    X_low = X.copy()
    X_low[2, 3] -= 0.08
    seg = plan_straight(arm, "approach", q_goal, X_low)
    _, qs = dense_samples(seg.trajectory, 0.01)
    p = np.stack([arm.tcp_pose(q)[:3, 3] for q in qs.T])
    off_line = np.linalg.norm(p[:, :2] - X[:2, 3], axis=1)
    assert off_line.max() < 0.003 and abs(p[-1, 2] - X_low[2, 3]) < 1e-3


def test_a_gentle_stop_ends_the_line_slowly_within_its_peak_speed(world):
    # Down onto a surface: the last millimetres come in slowly, so the arm tracking the
    # profile does not run past the end (the cubic's abrupt stop drove fingertips into
    # the table in the simulation).
    arm, _, X, q_goal = world
    X_low = X.copy()
    X_low[2, 3] -= 0.10

    def speeds(seg):
        ts, qs = dense_samples(seg.trajectory, 0.002)
        p = np.stack([arm.tcp_pose(q)[:3, 3] for q in qs.T])
        v = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(ts)
        left = np.linalg.norm(p[1:] - p[-1], axis=1)  # distance still to go
        return v, left, p

    tail_speed = {}
    for gentle in (False, True):
        seg = plan_straight(arm, "approach", q_goal, X_low, tcp_speed_m_s=0.4, gentle_stop=gentle)
        v, left, p = speeds(seg)
        assert v.max() <= 0.4 * 1.15 and abs(p[-1, 2] - X_low[2, 3]) < 1e-3  # the spline overshoots its profile a little
        tail_speed[gentle] = v[left < 0.001].max()
    assert tail_speed[True] < 0.5 * tail_speed[False]  # under half the cubic's over the last millimetre


def test_the_tcp_slows_to_a_quarter_metre_per_second_near_the_hand(world):
    arm, hand, _, q_goal = world
    X = np.eye(4)
    X[:3, :3] = np.diag([1.0, -1.0, -1.0])
    X[:3, 3] = hand.frame.center_m + np.array([-0.12, 0.0, 0.10])
    near = arm.solve_ik(X, arm.seed_towards(HOME, X[:3, 3]), min_distance_m=0.01)
    assert near.success
    seg = plan_transit(arm, "to the hand", q_goal, near.q)
    slowed = limit_speed_near(arm, seg, hand.frame.center_m)
    assert max_tcp_speed_near(arm, slowed.trajectory, hand.frame.center_m) <= 0.25 * 1.05
    assert slowed.duration_s >= seg.duration_s


def test_the_tcp_keeps_under_the_overall_speed_limit_far_from_the_hand_too(world):
    arm, hand, _, q_goal = world
    fast = MotionLimits(velocity_share=1.0, acceleration_rad_s2=12.0)
    seg = plan_transit(arm, "transit", HOME, q_goal, fast)
    unlimited = max_tcp_speed(arm, seg.trajectory)
    cap = 0.6 * unlimited
    far_away = np.array([5.0, 5.0, 5.0])  # no hand zone along the way: only the overall cap binds
    slowed = limit_speed_near(arm, seg, far_away, MotionLimits(velocity_share=1.0, max_tcp_speed_m_s=cap))
    assert max_tcp_speed(arm, slowed.trajectory) <= cap * 1.05
    assert slowed.duration_s > seg.duration_s
    _, q0 = dense_samples(seg.trajectory, 0.05)
    _, q1 = dense_samples(slowed.trajectory, 0.05)
    np.testing.assert_allclose(q1[:, -1], q0[:, -1], atol=1e-6)  # the same path, to the same goal
    # Under the cap already: left as it was.
    same = limit_speed_near(arm, seg, far_away, MotionLimits(velocity_share=1.0, max_tcp_speed_m_s=2.0 * unlimited))
    assert same.trajectory is seg.trajectory


def test_a_goal_inside_an_obstacle_is_refused_with_the_reason(world):
    arm, hand, _, _ = world
    X = np.eye(4)
    X[:3, :3] = np.diag([1.0, -1.0, -1.0])
    X[:3, 3] = [0.45, 0.0, -0.05]  # below the table top
    bad = arm.solve_ik(X, HOME, min_distance_m=None)
    q = bad.q if bad.success else HOME + 0.3
    with pytest.raises(PlanningError) as e:
        plan_transit(arm, "into the table", HOME, q)
    assert "into the table" in str(e.value)


def test_a_straight_approach_that_would_run_the_gripper_into_the_world_is_refused_with_what_it_hits(world):
    import dataclasses

    arm, _, X, q_goal = world
    X_into = X.copy()
    X_into[2, 3] = 0.0  # the tool centre point at the table top: the fingertips go into it
    limits = dataclasses.replace(MotionLimits(), check_clearance_m=0.0)  # as the pick's approach checks
    with pytest.raises(PlanningError) as e:
        plan_straight(arm, "approach the object", q_goal, X_into, limits, min_distance_m=None)
    assert e.value.segment == "approach the object"
    assert "mm into the world" in e.value.reason and "table" in e.value.reason
    X_above = X.copy()
    X_above[2, 3] = 0.08
    plan_straight(arm, "approach the object", q_goal, X_above, limits, min_distance_m=None)  # clear: planned


def test_wrist_1_folding_onto_the_gripper_is_measured():
    """Wrist 1 is two joints from the gripper and can fold onto it (a planned carry did,
    at 440 N in the simulation): the dense check measures that pair on its own."""
    arm = ArmModel("inward")
    folded = np.array([0.0, -1.57, 1.57, 0.0, 1.0, 0.0])
    assert 0.0 < arm.fold_clearance_m(folded) < 0.1
    q_home = np.array([0.0, -1.9, 1.9, -1.5708, -1.5708, 0.0])
    assert arm.fold_clearance_m(q_home) > arm.fold_clearance_m(folded)


def test_the_arms_distance_to_points_leaves_out_the_gripper_that_holds_them():
    # The handover check measures the arm's links to the handed-over object's surface:
    # a point on the forearm's axis is inside it; a point between the gripper's fingers,
    # where the object is held, is not measured against the gripper.
    arm = ArmModel("inward")
    arm.plant.SetPositions(arm.plant_context, arm.full_q(HOME))
    p_forearm = arm.plant.GetBodyByName("forearm_link").EvalPoseInWorld(arm.plant_context).translation()
    p_tcp = arm.tcp_pose(HOME)[:3, 3]
    assert arm.arm_distance_to_points_m(HOME, p_forearm[None]) < 0.0
    between_fingers = arm.arm_distance_to_points_m(HOME, p_tcp[None])
    assert between_fingers > 0.05  # the wrist is farther off than that
    assert arm.distance_to_spheres_m(HOME, np.array([[*p_tcp, 0.0]])) < between_fingers  # (the whole robot's, nearer)
    assert arm.arm_distance_to_points_m(HOME, np.vstack([p_tcp, p_forearm])) < 0.0  # the nearest of them
    assert arm.arm_distance_to_points_m(HOME, np.zeros((0, 3))) == np.inf
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        arm.arm_distance_to_points_m(HOME, np.zeros(3))


def test_a_tilt_limit_keeps_the_carry_in_the_orientations_the_grip_holds(world):
    # From the tool pointing down to one turned 60 degrees about its x axis: unconstrained,
    # the transit tips the TCP's x axis 0.17 out of level on the way; with a limit of
    # 0.05 on it (pick.CarryTiltLimit, as a grasp's limit is given), it keeps level.
    from pydrake.math import RotationMatrix

    from handover.planning.pick import CarryTiltLimit

    arm, _, X, q_start = world
    X_goal = X.copy()
    X_goal[:3, :3] = X[:3, :3] @ RotationMatrix.MakeXRotation(np.radians(60.0)).matrix()
    X_goal[:3, 3] = [0.35, 0.1, 0.35]
    q_goal = arm.solve_ik(X_goal, arm.seed_towards(q_start, X_goal[:3, 3])).q

    def worst_tilt(seg):
        _, qs = dense_samples(seg.trajectory, 0.02)
        return max(abs(arm.tcp_pose(q)[2, 0]) for q in qs.T)

    assert worst_tilt(plan_transit(arm, "free", q_start, q_goal)) > 0.1
    limit = CarryTiltLimit(np.array([1.0, 0.0, 0.0]), 0.05)
    assert worst_tilt(plan_transit(arm, "level", q_start, q_goal, tilt=limit)) <= 0.05 + 0.02


def test_when_home_cannot_be_planned_from_the_hand_the_object_goes_back_the_way_it_came(world, monkeypatch):
    from handover.planning import handover_motion

    arm, _, _, q_goal = world
    limits = MotionLimits()
    q_lift = HOME + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])
    carried = plan_transit(arm, "carry to the person", q_lift, q_goal, limits)
    real = handover_motion.plan_transit

    def blocked_from_the_hand(arm_, name, q_from, q_to, limits_, **kw):
        if np.allclose(q_from, q_goal):
            raise PlanningError(name, "no collision-free trajectory: trajectory optimisation did not converge")
        return real(arm_, name, q_from, q_to, limits_, **kw)

    monkeypatch.setattr(handover_motion, "plan_transit", blocked_from_the_hand)
    back, home = handover_motion.plan_return_home(arm, q_goal, HOME, limits, None, carried, q_lift)
    assert back.name == "return home: the carry reversed" and home.name == "return home"
    _, q_back = dense_samples(back.trajectory, 0.01)
    _, q_carry = dense_samples(carried.trajectory, 0.01)
    np.testing.assert_allclose(q_back[:, 0], q_goal, atol=1e-6)
    np.testing.assert_allclose(q_back[:, -1], q_lift, atol=1e-6)
    np.testing.assert_allclose(q_back[:, ::-1], q_carry, atol=1e-6)  # the same path, backwards
    _, q_home = dense_samples(home.trajectory, 0.01)
    np.testing.assert_allclose(q_home[:, -1], HOME, atol=1e-4)

    # Nothing works: the error is the direct attempt's, from the hand.
    monkeypatch.setattr(handover_motion, "plan_transit",
                        lambda arm_, name, *a, **kw: (_ for _ in ()).throw(PlanningError(name, f"blocked ({name})")))
    with pytest.raises(PlanningError, match="return home"):
        handover_motion.plan_return_home(arm, q_goal, HOME, limits, None, carried, q_lift)


def test_a_clear_straight_joint_path_is_used_as_is_at_the_fastest_profile_the_limits_allow(world):
    from handover.planning.pick import CarryTiltLimit
    from handover.planning.trajectory import direct_transit

    arm, _, _, q_goal = world
    limits = MotionLimits()
    seg = direct_transit(arm, "transit", HOME, q_goal, limits)
    assert seg is not None and seg.notes["path"] == "direct"
    ts, qs = dense_samples(seg.trajectory, 0.002)
    np.testing.assert_allclose(qs[:, 0], HOME, atol=1e-9)
    np.testing.assert_allclose(qs[:, -1], q_goal, atol=1e-9)
    # On the line between its ends, everywhere.
    s = (qs - HOME[:, None]).T @ (q_goal - HOME) / np.sum((q_goal - HOME) ** 2)
    np.testing.assert_allclose(qs, HOME[:, None] + np.outer(q_goal - HOME, s), atol=1e-9)
    v = np.diff(qs, axis=1) / np.diff(ts)
    a = np.diff(v, axis=1) / np.diff(ts)[1:]
    share = np.max(np.abs(v) / limits.velocity_rad_s[:, None])
    assert share <= 1.001 and np.max(np.abs(a)) <= limits.acceleration_rad_s2 * 1.01
    # The fastest: the binding joint reaches its speed limit or accelerates all the way.
    assert share > 0.99 or np.isclose(seg.duration_s, 2 * np.sqrt(np.max(np.abs(q_goal - HOME)) / limits.acceleration_rad_s2), rtol=0.01)
    assert min(arm.min_distance_m(q) for q in qs.T[::10]) >= limits.min_clearance_m
    # A tilt limit the straight path breaks: the optimiser's problem, not this one's.
    tcp_z = arm.tcp_pose(HOME)[:3, :3].T @ np.array([0.0, 0.0, 1.0])
    assert direct_transit(arm, "transit", HOME, q_goal, limits, tilt=CarryTiltLimit(u_G=tcp_z, max_cos=0.5)) is None


def test_the_planning_model_of_an_object_keeps_its_collision_shapes_only():
    import xml.etree.ElementTree as ET

    from handover.objects import load_object
    from handover.planning.arm_model import DRAKE_XMLNS, planning_sdf_text

    obj = load_object("bowl")
    full, planning = ET.parse(obj.sdf_path).getroot(), ET.fromstring(planning_sdf_text(str(obj.sdf_path)))
    shapes = lambda root: [ET.tostring(c.find("geometry")) for c in root.iter("collision")]  # noqa: E731
    assert shapes(planning) == shapes(full) and len(shapes(full)) > 1
    assert not list(planning.iter("visual")) and not list(planning.iter(f"{{{DRAKE_XMLNS}}}proximity_properties"))
    # The planner still meets the object: the closed fingers at its centre are inside it.
    X_WO = np.eye(4)
    X_WO[:3, 3] = (0.45, -0.1, 0.0)
    arm = ArmModel("inward", obstacles=((obj.sdf_path, X_WO),))
    X_WG = np.diag([1.0, -1.0, -1.0, 1.0])  # pointing down
    X_WG[:3, 3] = (0.45, -0.1, 0.03)
    q = arm.solve_ik(X_WG, np.array([-0.4, -1.2, 1.8, -2.2, -1.57, 0.0]), min_distance_m=None)
    assert q.success
    assert arm.min_distance_m(q.q) < 0.0


def test_a_configuration_is_moved_onto_the_joint_turns_nearest_a_reference_within_the_limits():
    arm = ArmModel("inward")
    q = np.array([0.5, -1.0, 3.0, 3.0, -1.5, 6.0])
    ref = np.array([0.4, -1.0, -3.0, -2.5, -1.5, -0.5])
    near = arm.nearest_turn(q, ref)
    # Wrist 1 and wrist 3 a whole turn back (the same pose); the elbow, whose limits span
    # one turn, stays where it was (3.0 - 2 pi is beyond -pi).
    np.testing.assert_allclose(near, [0.5, -1.0, 3.0, 3.0 - 2 * np.pi, -1.5, 6.0 - 2 * np.pi])
    np.testing.assert_allclose(arm.tcp_pose(near), arm.tcp_pose(q), atol=1e-9)


def test_when_the_optimiser_fails_the_straight_paths_through_a_clear_waypoint_are_taken(world, monkeypatch):
    from handover.planning import trajectory
    from handover.planning.trajectory import via_transit

    arm, _, _, q_goal = world
    limits = MotionLimits()
    q_via = 0.5 * (HOME + q_goal) + np.array([0.0, -0.3, 0.0, 0.0, 0.0, 0.0])  # the upper arm raised on the way
    blocked = [None]

    def the_direct_path_is_blocked(arm_, name, q_from, q_to, *a, **kw):
        if np.allclose(q_from, HOME) and np.allclose(q_to, q_goal):
            return blocked[0]
        return real_direct(arm_, name, q_from, q_to, *a, **kw)

    def never_converges(*a, **kw):
        raise trajectory._SolveFailed("trajectory optimisation did not converge (kSolverSpecificError)")

    real_direct = trajectory.direct_transit
    monkeypatch.setattr(trajectory, "direct_transit", the_direct_path_is_blocked)
    monkeypatch.setattr(trajectory, "_solve_transit", never_converges)
    seg = plan_transit(arm, "carry to the person", HOME, q_goal, limits, via_candidates=(None, q_via))
    assert seg.notes["path"] == "direct through a waypoint"
    ts, qs = dense_samples(seg.trajectory, 0.002)
    np.testing.assert_allclose(qs[:, 0], HOME, atol=1e-9)
    np.testing.assert_allclose(qs[:, -1], q_goal, atol=1e-9)
    at_via = np.argmin(np.linalg.norm(qs - q_via[:, None], axis=0))
    np.testing.assert_allclose(qs[:, at_via], q_via, atol=1e-4)  # it passes through the waypoint, at rest
    assert np.max(np.abs(seg.trajectory.EvalDerivative(ts[at_via], 1))) < 0.05
    assert min(arm.min_distance_m(q) for q in qs.T[::10]) >= limits.min_clearance_m
    # A waypoint whose legs are blocked too: the failure says every way was tried.
    with pytest.raises(PlanningError, match="the straight paths through a waypoint are blocked"):
        plan_transit(arm, "carry to the person", HOME, q_goal, limits, via_candidates=(None, HOME + np.array([0, 0, 0, 0, 0, 0.0])))
    assert via_transit(arm, "carry", HOME, q_via, q_goal, limits) is not None


def test_a_view_of_the_planning_model_meets_only_the_obstacles_it_names():
    """One model, one context per world: each view measures what a model built with just
    those obstacles measures, and inverse kinematics sees only those."""
    from handover.objects import load_object

    obj = load_object("bowl")
    X_table, X_raised = np.eye(4), np.eye(4)
    X_table[:3, 3] = (0.45, -0.1, 0.0)
    X_raised[:3, 3] = (0.45, -0.1, 0.3)
    robot = ArmModel("inward", switchable_obstacles=(("on the table", obj.sdf_path, X_table),
                                                     ("raised", obj.sdf_path, X_raised)))
    views = (robot.view("on the table"), robot.view(), robot.view("on the table", "raised"))
    built = (ArmModel("inward", obstacles=((obj.sdf_path, X_table),)), ArmModel("inward"),
             ArmModel("inward", obstacles=((obj.sdf_path, X_table), (obj.sdf_path, X_raised))))
    rng = np.random.default_rng(3)
    for _ in range(40):
        q = np.array([rng.uniform(-1.0, 1.0), rng.uniform(-2.2, -0.8), rng.uniform(0.5, 2.2), -1.6, -1.57, 0.0])
        for view, model in zip(views, built):
            assert view.clearances_m(q) == pytest.approx(model.clearances_m(q), abs=1e-12)
    # The closed fingers at the bowl's centre: inside it on the table, clear without it.
    X_WG = np.diag([1.0, -1.0, -1.0, 1.0])
    X_WG[:3, 3] = (0.45, -0.1, 0.03)
    seed = np.array([-0.4, -1.2, 1.8, -2.2, -1.57, 0.0])
    assert not views[0].solve_ik(X_WG, seed, min_distance_m=0.005).success
    assert views[1].solve_ik(X_WG, seed, min_distance_m=0.005).success
    assert robot.active_obstacles == () and views[2].active_obstacles == ("on the table", "raised")
    with pytest.raises(ValueError, match="no switchable obstacle named 'lifted'.*'on the table', 'raised'"):
        robot.view("lifted")


def test_a_view_holding_the_attached_object_measures_what_a_model_built_holding_it_does():
    """The object a view holds (ArmModel(attached_object=(sdf, None)).view(holding=X_GO)):
    each grasp's view measures what a model built with the object welded there measures,
    a view holding nothing what a model without it measures, and bad poses are refused."""
    from handover.objects import load_object

    obj = load_object("bottle")
    X_table = np.eye(4)
    X_table[:3, 3] = (0.45, -0.1, 0.0)
    robot = ArmModel("inward", switchable_obstacles=(("on the table", obj.sdf_path, X_table),),
                     attached_object=(obj.sdf_path, None))
    grasps = []
    for angle in (0.0, 1.2):
        X_GO = np.eye(4)
        X_GO[:3, :3] = RotationMatrix.MakeXRotation(angle).matrix()
        X_GO[:3, 3] = (0.0, 0.01, 0.06)
        grasps.append(X_GO)
    views = [robot.view(holding=X_GO) for X_GO in grasps] + [robot.view("on the table")]
    built = [ArmModel("inward", attached_object=(obj.sdf_path, X_GO)) for X_GO in grasps] + [
        ArmModel("inward", obstacles=((obj.sdf_path, X_table),))]
    rng = np.random.default_rng(5)
    for _ in range(30):
        q = np.array([rng.uniform(-1.0, 1.0), rng.uniform(-2.2, -0.8), rng.uniform(0.5, 2.2), -1.6, -1.57, 0.0])
        for view, model in zip(views, built):
            assert view.clearances_m(q) == pytest.approx(model.clearances_m(q), abs=1e-12)
    # Held low under the gripper, the bottle reaches into the table where the empty gripper clears it.
    X_WG = np.diag([1.0, -1.0, -1.0, 1.0])  # pointing down, 5 cm over the table
    X_WG[:3, 3] = (0.5, 0.1, 0.05)
    q_low = robot.solve_ik(X_WG, np.array([0.0, -1.2, 1.8, -2.2, -1.57, 0.0])).q
    X_low = np.eye(4)
    X_low[:3, 3] = (0.0, 0.0, 0.08)  # 8 cm along the approach, below the TCP
    assert robot.min_distance_m(q_low) > 0.0 > robot.view(holding=X_low).min_distance_m(q_low)
    with pytest.raises(ValueError, match="finite 4x4 pose"):
        robot.view(holding=np.eye(3))
    with pytest.raises(ValueError, match="no attached object"):
        ArmModel("inward").view(holding=np.eye(4))


def test_an_obstacle_fixed_in_the_world_has_the_shapes_and_poses_of_its_model_welded_there():
    """Obstacles are registered on the world body (cheaper to measure against): each shape
    where Drake puts it when the object's model is parsed and welded at the same pose."""
    from pydrake.geometry import Role
    from pydrake.math import RigidTransform, RollPitchYaw
    from pydrake.planning import RobotDiagramBuilder

    from handover.objects import load_object
    from handover.paths import make_parser

    for object_id in ("bottle", "hammer"):  # ellipsoids and cylinders; boxes and capsules
        obj = load_object(object_id)
        X_WO = RigidTransform(RollPitchYaw(0.3, -0.2, 1.1), [0.4, -0.2, 0.1]).GetAsMatrix4()
        arm = ArmModel("inward", obstacles=((obj.sdf_path, X_WO),))
        builder = RobotDiagramBuilder(time_step=0.0)
        plant = builder.plant()
        body = plant.get_body(plant.GetBodyIndices(make_parser(plant).AddModels(str(obj.sdf_path))[0])[0])
        plant.WeldFrames(plant.world_frame(), body.body_frame(), RigidTransform(X_WO))
        plant.Finalize()
        diagram = builder.Build()
        context = diagram.CreateDefaultContext()
        query = plant.get_geometry_query_input_port().Eval(plant.GetMyContextFromRoot(context))
        welded = sorted(((type(query.inspector().GetShape(g)).__name__, query.GetPoseInWorld(g).GetAsMatrix4())
                         for g in plant.GetCollisionGeometriesForBody(body)), key=lambda item: tuple(item[1][:3, 3]))
        inspector = arm.plant.get_geometry_query_input_port().Eval(arm.plant_context).inspector()
        fixed = sorted(((type(inspector.GetShape(g)).__name__, inspector.GetPoseInFrame(g).GetAsMatrix4())
                        for g in inspector.GetAllGeometryIds(Role.kProximity) if inspector.GetName(g).startswith("obstacle_0/")),
                       key=lambda item: tuple(item[1][:3, 3]))
        assert [kind for kind, _ in fixed] == [kind for kind, _ in welded] and len(welded) >= 3
        for (_, X_fixed), (_, X_welded) in zip(fixed, welded):
            np.testing.assert_allclose(X_fixed, X_welded, atol=1e-12)
