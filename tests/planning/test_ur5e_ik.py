"""The UR5e's closed-form inverse kinematics against forward kinematics and Drake's model."""

import math

import numpy as np
import pytest

from handover.planning.arm_model import ArmModel
from handover.planning.ur5e_ik import forward_kinematics, inverse_kinematics

HOME = np.array([0.0, -1.9, 1.9, -1.5708, -1.5708, 0.0])


@pytest.fixture(scope="module")
def arm():
    return ArmModel("inward")


def test_every_configuration_is_among_the_solutions_of_its_own_pose():
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = rng.uniform(-math.pi, math.pi, 6)
        solutions = inverse_kinematics(forward_kinematics(q))
        assert any(np.allclose(np.cos(s - q), 1.0, atol=1e-7) for s in solutions.values())
        for s in solutions.values():  # and every answer reaches the pose
            assert np.allclose(forward_kinematics(s), forward_kinematics(q), atol=1e-7)


def test_a_pose_out_of_reach_has_no_solution():
    T = np.eye(4)
    T[:3, 3] = [1.2, 0.0, 0.3]  # beyond the UR5e's 850 mm
    assert inverse_kinematics(T) == {}


def test_the_closed_form_answers_drakes_model_at_the_tcp(arm):
    rng = np.random.default_rng(1)
    for _ in range(30):
        q = rng.uniform(-3.0, 3.0, 6)
        X = arm.tcp_pose(q)
        solutions = arm.ik_solutions(X)
        assert solutions
        for s in solutions.values():
            assert np.abs(arm.tcp_pose(s) - X).max() < 1e-8


def test_the_nearest_collision_free_solution_is_what_the_local_solver_finds_from_the_seed(arm):
    # Poses reached from home by a small motion: SNOPT's local answer and the closed
    # form's nearest agree, and the closed form says the branch.
    rng = np.random.default_rng(2)
    home_branch = arm.branch(HOME)
    assert home_branch is not None
    for _ in range(10):
        q_goal = HOME + rng.uniform(-0.3, 0.3, 6)
        X = arm.tcp_pose(q_goal)
        local = arm.solve_ik(X, HOME, min_distance_m=0.005)
        nearest = arm.solve_ik_nearest(X, HOME, min_distance_m=0.005, branches=(home_branch,))
        assert local.success and nearest.success
        assert np.abs(local.q - nearest.q).max() < 0.02
        assert nearest.branch == home_branch == arm.branch(local.q)


def test_a_pose_inside_the_table_is_refused_with_the_reason(arm):
    X = arm.tcp_pose(HOME)
    X[2, 3] = -0.05  # the TCP 5 cm into the table
    result = arm.solve_ik_nearest(X, HOME, min_distance_m=0.002)
    assert not result.success and ("within 2 mm" in result.reason or "no exact IK" in result.reason)
    assert not arm.solve_ik(X, HOME).success


def test_distances_to_spheres_in_closed_form_equal_drakes_with_the_spheres_in_the_model(arm):
    # The reach checks keep one model of the robot and table and check the receiving
    # hand's spheres in closed form: the same distances Drake gives with them welded in.
    from handover.hand import sample_receiving_hand
    from handover.planning.handover_grasp import capsule_spheres, hand_obstacle_spheres

    hand = sample_receiving_hand(np.random.default_rng(3))
    spheres = np.concatenate([hand_obstacle_spheres(hand.vertices_W_m),
                              capsule_spheres(hand.pose.translation_m, hand.elbow_W_m, 0.035)])
    with_spheres = ArmModel("inward", sphere_obstacles_W=spheres)
    rng = np.random.default_rng(4)
    compared = 0
    for _ in range(60):
        q = HOME + rng.uniform(-1.5, 1.5, 6)
        welded = with_spheres.min_distance_m(q)
        if welded < 0.4:  # Drake reports pairs within 0.5 m
            assert min(arm.min_distance_m(q), arm.distance_to_spheres_m(q, spheres)) == pytest.approx(welded, abs=1e-9)
            compared += 1
    assert compared > 20


def test_a_capsule_of_spheres_stays_within_its_sagitta_of_the_capsule():
    from handover.planning.handover_grasp import capsule_spheres

    a, b, r = np.zeros(3), np.array([0.3, 0.0, 0.0]), 0.035
    spheres = capsule_spheres(a, b, r)
    x = np.linspace(0.0, 0.3, 2001)
    surface = np.column_stack([x, np.full_like(x, r), np.zeros_like(x)])  # a line on the capsule's surface
    inside = np.min(np.linalg.norm(surface[:, None] - spheres[None, :, :3], axis=2) - spheres[None, :, 3], axis=1)
    assert inside.max() <= 1e-4 + 1e-12 and np.allclose(spheres[[0, -1], :3], [a, b])


def test_the_compiled_dh_link_transform_is_the_model_s():
    from handover.modelgen.ur5e import dh_link_transform
    from handover.planning.ur5e_ik import _A, _ALPHA, _D, _dh_nb

    for i in range(6):
        for q in (-2.5, 0.0, 0.7, 3.1):
            assert np.allclose(_dh_nb(i, q, _A, _D, _ALPHA), dh_link_transform(i, q), atol=1e-15)


def test_the_tcp_from_the_joints_alone_is_where_the_robot_model_puts_it(arm):
    from handover.planning.ur5e_ik import tcp_position_W

    rng = np.random.default_rng(3)
    for q in rng.uniform(-math.pi, math.pi, size=(10, 6)):
        assert np.allclose(tcp_position_W(q), arm.tcp_pose(q)[:3, 3], atol=1e-9)


def test_a_joint_offset_for_a_tcp_shift_moves_the_tcp_by_it_and_keeps_its_orientation():
    from handover.planning.ur5e_ik import joint_offset_for_tcp_shift, tcp_pose_W

    q = np.array([0.3, -1.2, 1.5, -1.8, -1.57, 0.4])
    for shift in ([0.02, 0.0, 0.0], [0.0, -0.03, 0.01], [0.0, 0.0, 0.04]):
        X0, X = tcp_pose_W(q), tcp_pose_W(q + joint_offset_for_tcp_shift(q, shift))
        assert np.allclose(X[:3, 3] - X0[:3, 3], shift, atol=3e-4)
        assert np.allclose(X[:3, :3], X0[:3, :3], atol=1e-4)
    # The arm stretched straight (a singular elbow): along the arm it cannot move, and the
    # damped inverse gives a bounded offset, not a lurch.
    stretched = np.array([0.0, -1.5707963, 0.0, -1.5707963, 0.0, 0.0])
    dq = joint_offset_for_tcp_shift(stretched, [0.0, 0.0, 0.01], damping=0.03)
    assert np.all(np.isfinite(dq)) and np.max(np.abs(dq)) < 0.5
