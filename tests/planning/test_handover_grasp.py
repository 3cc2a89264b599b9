"""Which finger mounting an object needs, and the carry's grip check."""

import numpy as np

from handover.objects import load_object
from handover.planning.handover_grasp import best_mounting, handover_grasp_candidates
from handover.planning.pick import carry_torque_margin, grip_force_for_mass_n
from handover.types import FingerMounting

X_TABLE = np.eye(4)
X_TABLE[:3, 3] = [0.15, -0.45, 0.0]


def test_auto_mounting_picks_the_fingers_that_fit_the_object():
    assert best_mounting("can", X_TABLE) == FingerMounting.OUTWARD  # Ø66 mm: wider than the inward 39 mm
    assert best_mounting("knife", X_TABLE) == FingerMounting.INWARD  # a 2 mm blade: narrower than the outward 35 mm


def test_the_carry_check_allows_for_any_orientation_and_favours_grasps_near_the_centre_of_mass():
    obj = load_object("hammer")
    candidates, _ = handover_grasp_candidates(obj, FingerMounting.INWARD)
    force = grip_force_for_mass_n(obj.mass_kg)
    com = np.asarray(obj.com_O_m)
    margins = np.array([carry_torque_margin(g, com, obj.mass_kg, force) for g in candidates])
    # At least the margin at the table pose (a particular orientation), with the patch capped.
    from handover.planning.pick import CARRY_PATCH_RADIUS_CAP_M, gravity_torque_margin
    import dataclasses

    for g, m in zip(candidates[:50], margins[:50]):
        capped = dataclasses.replace(g, contact_patch_radius_m=min(g.contact_patch_radius_m, CARRY_PATCH_RADIUS_CAP_M))
        assert m <= gravity_torque_margin(capped, X_TABLE, com, obj.mass_kg, force) + 1e-9
    levers = np.array([np.linalg.norm(np.cross(g.X_OG[:3, 0], com - g.X_OG[:3, 3])) for g in candidates])
    assert levers[margins >= 2.0].max() < levers[margins < 2.0].max()


def test_candidates_for_an_object_on_the_table_all_clear_the_table():
    from handover.grasping.antipodal import GraspSearchConfig, GripperGeometry, clears_support
    from handover.planning.handover_grasp import _pose_key

    obj = load_object("screwdriver")
    free, _ = handover_grasp_candidates(obj, FingerMounting.INWARD)
    on_table, _ = handover_grasp_candidates(obj, FingerMounting.INWARD, table_pose_key=_pose_key(X_TABLE))
    gripper = GripperGeometry.for_mounting(FingerMounting.INWARD)
    clear = lambda cs: clears_support(np.stack([g.X_OG for g in cs]), X_TABLE, gripper, GraspSearchConfig.support_clearance_m)
    assert on_table and clear(on_table).all()
    # Grasps low on the handle are raised until the fingertips clear the table, not lost.
    assert len(on_table) > clear(free).sum()


def test_a_grasp_whose_approach_runs_the_gripper_into_the_object_is_found_on_its_collision_model():
    # The point cloud the grasps are judged on can miss a thin wall between its points;
    # the selection measures the approach on the object's collision model, as the planner does.
    from handover.diagrams.scenario import load_scenario, scenario_path
    from handover.diagrams.station import object_pose_on_table
    from handover.planning.handover_grasp import (
        DEFAULT_IK_SEED,
        _pickable_candidates,
        _pose_key,
        _robot_with_object,
        approach_clearance_m,
    )

    scenario = load_scenario(scenario_path("handover"))
    scenario.object.id = "cup"
    obj = load_object("cup")
    mounting = FingerMounting.INWARD
    X_WO = object_pose_on_table(scenario).GetAsMatrix4()
    key = _pose_key(X_WO)
    candidates, _ = handover_grasp_candidates(obj, mounting, table_pose_key=key)
    pickable, _ = _pickable_candidates(obj, mounting, key)
    arm = _robot_with_object(mounting, str(obj.sdf_path), np.ascontiguousarray(X_WO, float).tobytes())
    checked = 0
    for g, ok in zip(candidates, pickable):
        if not ok:
            continue
        X_pick = X_WO @ g.X_OG
        pick = arm.solve_ik_nearest(X_pick, arm.seed_towards(DEFAULT_IK_SEED, X_pick[:3, 3]), min_distance_m=None)
        if not pick.success:
            continue
        clear = approach_clearance_m(arm, X_pick, pick.q)
        # The same grasp pushed 3 cm further in along its approach drives the gripper into the cup.
        X_deep = X_pick.copy()
        X_deep[:3, 3] += X_deep[:3, 2] * 0.03
        deep = arm.solve_ik_nearest(X_deep, pick.q, min_distance_m=None)
        if clear is None or clear < 0.0 or not deep.success:
            continue
        deep_clearance = approach_clearance_m(arm, X_deep, deep.q)
        assert deep_clearance is not None and deep_clearance < 0.0
        checked += 1
        if checked == 3:
            break
    assert checked == 3


def _can_on_the_table_and_a_right_hand():
    """The can where the handover scenario lays it, a receiving right hand (seed 34) and
    the prior's imagined hand for its grasp type."""
    from handover.diagrams.scenario import load_scenario, scenario_path
    from handover.diagrams.station import object_pose_on_table
    from handover.hand import sample_receiving_hand
    from handover.imagery.prior import prior_imagined_hand

    scenario = load_scenario(scenario_path("handover"))
    scenario.object.id = "can"
    obj = load_object("can")
    real = sample_receiving_hand(np.random.default_rng(34), side="right", beta=np.zeros(10))
    return obj, object_pose_on_table(scenario).GetAsMatrix4(), real, prior_imagined_hand(obj, "right", real.grasp_type)


def test_an_everyday_object_is_held_on_its_usage_region_only_when_nothing_off_it_is_feasible():
    # A can's lid and foot (off its usage region, the body) hold no grasp that survives
    # the carry; the selection then grips the body, away from the receiving hand.
    from handover.planning.handover_grasp import select_over_imagined_hands

    obj, X_WO, real, imagined = _can_on_the_table_and_a_right_hand()
    forearm = (real.pose.translation_m + real.forearm_axis_W * 0.04, real.elbow_W_m)
    result, _ = select_over_imagined_hands(obj, [imagined], real.frame, FingerMounting.OUTWARD, X_WO,
                                           real_hand_vertices_W=real.vertices_W_m, forearm_W=forearm, seed=34)
    assert result.selection.feasible, result.selection.reason
    assert obj.part_usage[obj.part_labels(result.selection.grasp.contact_points_O_m)].any()  # on the body
    assert result.selection.terms.clearance_to_hand_m >= 0.02


def test_a_handover_pose_that_would_lay_the_object_on_the_forearm_is_refused():
    # The object goes into the hand, never onto the arm: with the forearm run through
    # where the matching puts the object, no grasp is feasible, and the reason says why.
    from handover.grasping.matching import matching_transform
    from handover.planning.handover_grasp import select_handover_grasp

    obj, X_WO, real, imagined = _can_on_the_table_and_a_right_hand()
    H = matching_transform(imagined.frame_O, real.frame)
    centre_W = H[:3, :3] @ np.asarray(obj.com_O_m) + H[:3, 3]
    across = np.cross(real.frame.direction, [0.0, 0.0, 1.0])
    forearm = (centre_W - 0.12 * across, centre_W + 0.12 * across)
    # (On the can's body: off it, on its lid and foot, no grasp survives the carry.)
    result = select_handover_grasp(obj, imagined, real.frame, FingerMounting.OUTWARD, X_WO, real_hand_vertices_W=real.vertices_W_m,
                                   forearm_W=forearm, seed=34, avoid_usage_region=False)
    assert not result.selection.feasible
    assert "lie on the receiver's forearm" in result.selection.reason, result.selection.reason


def test_a_grasp_the_receivers_closing_fingers_would_meet_is_refused():
    # The can held across its body by the gripper, the receiver's fingers wrapping it as
    # they take it sweep round onto the gripper's fingertips: with the perceived hand's
    # pose, the selection predicts that (hand.closing) and refuses those grasps, as unsafe.
    from handover.grasping.antipodal import GripperGeometry
    from handover.grasping.matching import matching_transform
    from handover.planning.handover_grasp import (
        CLOSING_FINGERS_CLEARANCE_M,
        _clearance_to_closing_fingers_m,
        _closing_fingers_O,
        select_handover_grasp,
    )
    from handover.types import Failure

    obj, X_WO, real, imagined = _can_on_the_table_and_a_right_hand()
    forearm = (real.pose.translation_m + real.forearm_axis_W * 0.04, real.elbow_W_m)
    kwargs = dict(real_hand_vertices_W=real.vertices_W_m, forearm_W=forearm, seed=34, avoid_usage_region=False)
    unaware = select_handover_grasp(obj, imagined, real.frame, FingerMounting.OUTWARD, X_WO, **kwargs).selection
    assert unaware.feasible, unaware.reason
    closing_O = _closing_fingers_O(obj, real.pose, matching_transform(imagined.frame_O, real.frame), 1024, 34)
    gripper = GripperGeometry.for_mounting(FingerMounting.OUTWARD)
    assert _clearance_to_closing_fingers_m(unaware.grasp, closing_O, gripper) < CLOSING_FINGERS_CLEARANCE_M
    aware = select_handover_grasp(obj, imagined, real.frame, FingerMounting.OUTWARD, X_WO, real_hand_pose=real.pose,
                                  **kwargs).selection
    if aware.feasible:
        assert _clearance_to_closing_fingers_m(aware.grasp, closing_O, gripper) >= CLOSING_FINGERS_CLEARANCE_M
    else:
        assert aware.failure == Failure.GRASP_NEAR_HAND, aware.reason
        assert "close onto the gripper" in aware.reason and "(safe)" in aware.reason


def test_a_handover_pose_with_the_arm_against_the_object_is_passed_over(monkeypatch):
    # Where the receiver takes the object, the arm's links keep clear of it (the hand
    # moves it as it meets and takes it). Demanding more clearance than any pose of the
    # arm leaves, every grasp is refused for that reason; the default leaves a grasp whose
    # arm keeps it.
    from handover.grasping.matching import matching_transform
    from handover.planning import handover_grasp
    from handover.planning.handover_grasp import HANDOVER_ARM_CLEARANCE_M, reach_check, select_handover_grasp

    obj, X_WO, real, imagined = _can_on_the_table_and_a_right_hand()
    forearm = (real.pose.translation_m + real.forearm_axis_W * 0.04, real.elbow_W_m)
    kwargs = dict(real_hand_vertices_W=real.vertices_W_m, forearm_W=forearm, seed=34, avoid_usage_region=False)
    chosen = select_handover_grasp(obj, imagined, real.frame, FingerMounting.OUTWARD, X_WO, **kwargs).selection
    assert chosen.feasible, chosen.reason
    H = matching_transform(imagined.frame_O, real.frame)
    surface_W = np.asarray(obj.sample_point_cloud(1024, 34).points_O_m) @ H[:3, :3].T + H[:3, 3]
    arm = reach_check(FingerMounting.OUTWARD, real.vertices_W_m, forearm).arm
    assert arm.arm_distance_to_points_m(chosen.q_handover_rad, surface_W) >= HANDOVER_ARM_CLEARANCE_M
    monkeypatch.setattr(handover_grasp, "HANDOVER_ARM_CLEARANCE_M", 1.0)
    refused = select_handover_grasp(obj, imagined, real.frame, FingerMounting.OUTWARD, X_WO, **kwargs).selection
    assert not refused.feasible
    assert "the arm would lie against the object where the receiver takes it" in str(refused.rejected)


def test_closed_scissors_lying_flat_are_picked_by_their_5_mm_blades_off_the_finger_loops():
    # The blades stand 5 mm off the table: the fingertips, 1 mm over it, hold them with the
    # pads' lowest 4 mm (with 2 mm, and a contact 2 mm in from the pads' end, none held).
    from handover.planning.handover_grasp import _pickable_candidates, _pose_key

    obj = load_object("scissors")
    key = _pose_key(X_TABLE)
    candidates, _ = handover_grasp_candidates(obj, FingerMounting.INWARD, table_pose_key=key)
    pickable, _ = _pickable_candidates(obj, FingerMounting.INWARD, key)
    held = [g for g, ok in zip(candidates, pickable) if ok]
    assert len(held) >= 10
    contacts = np.concatenate([g.contact_points_O_m for g in held])
    assert not obj.is_usage_point(contacts, 0.003).any()
    parts = {obj.part_names[i] for i in obj.part_labels(contacts)}
    assert parts <= {"blades", "pivot", "shanks"} and "blades" in parts
