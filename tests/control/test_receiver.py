"""The simulated receiver's plain core: when the object is within reach, and how the hand
moves to meet it."""

import numpy as np

from handover.control.receiver import MEET_PRESS_M, gap_to_object, meet_offset

HAND = np.array([[0.0, 0.0, 0.0], [0.08, 0.0, 0.0], [0.04, 0.02, 0.0]])


def test_the_gap_runs_from_the_nearest_hand_point_to_the_nearest_object_point():
    obj = np.array([[0.08, 0.0, 0.010], [0.08, 0.0, 0.03]])
    assert np.allclose(gap_to_object(HAND, obj, reach_m=0.015), [0.0, 0.0, 0.010])


def test_an_object_beyond_reach_has_no_gap():
    assert gap_to_object(HAND, np.array([[0.08, 0.0, 0.03]]), reach_m=0.015) is None
    assert gap_to_object(HAND, np.array([[0.5, 0.5, 0.5]]), reach_m=0.015) is None  # outside the hand's box


def test_the_hand_crosses_the_gap_and_presses_on():
    gap = np.array([0.0, 0.0, 0.010])
    assert np.allclose(meet_offset(gap, np.array([1.0, 0.0, 0.0])), [0.0, 0.0, 0.010 + MEET_PRESS_M])
    # On a touch (no gap to measure) it presses along the palm's normal.
    assert np.allclose(meet_offset(None, np.array([0.0, 1.0, 0.0])), [0.0, MEET_PRESS_M, 0.0])


def test_the_hand_opens_to_let_the_object_in_then_closes_from_there():
    from handover.control.receiver import ReceiverGrip, closed_joint_positions, opened_joint_positions
    from handover.modelgen.receiver_hand import receiver_joints

    flexion = np.array([j.dof == 0 for j in receiver_joints()])
    q_receive = np.where(flexion, 0.9, 0.1)
    q_open = opened_joint_positions(q_receive)
    assert np.all(q_open[flexion] < q_receive[flexion]) and np.allclose(q_open[~flexion], q_receive[~flexion])
    grip = ReceiverGrip(q_receive, closed_joint_positions(q_receive), q_open, close_duration_s=0.8, open_duration_s=0.3)
    assert np.allclose(grip.target(1.0, None, None), q_receive)  # nothing near: the receiving shape
    assert np.allclose(grip.target(1.5, None, 1.0), q_open)  # the object came near at 1.0 s
    # Touched at 1.5 s: the closure starts from the opened hand, not from the receiving shape.
    assert np.allclose(grip.target(1.5, 1.5, 1.0), q_open)
    assert np.allclose(grip.target(2.3, 1.5, 1.0), grip.q_closed)


def test_a_touching_finger_stops_where_it_is_and_presses_but_its_abduction_springs_back():
    from handover.control.receiver import digit_of_joint, settle_on_contact
    from handover.modelgen.receiver_hand import receiver_joints

    joints = receiver_joints()
    targets = np.full(len(joints), 1.2)
    q_now = np.full(len(joints), 0.5)  # abduction pushed aside by the contact too
    # The index fingertip (the segment hand joint 3, the DIP, moves) touches.
    _, frozen = settle_on_contact(targets, q_now, {3}, np.full(len(joints), np.nan), squeeze_rad=0.1)
    for k, j in enumerate(joints):
        if digit_of_joint(j.hand_joint) != "index" or j.dof == 1:
            assert np.isnan(frozen[k])
        else:
            assert np.isclose(frozen[k], 0.6)


def test_a_finger_met_by_its_proximal_segment_wraps_the_rest_of_the_way():
    from handover.control.receiver import settle_on_contact
    from handover.modelgen.receiver_hand import receiver_joints

    joints = receiver_joints()
    targets = np.full(len(joints), 1.2)
    q_now = np.full(len(joints), 0.5)
    flex = {j.hand_joint: k for k, j in enumerate(joints) if j.dof == 0}
    # A handle against the index's proximal phalanx (moved by the MCP, hand joint 1):
    # the MCP stops, the PIP and DIP close on.
    commanded, frozen = settle_on_contact(targets, q_now, {1}, np.full(len(joints), np.nan), squeeze_rad=0.1)
    assert np.isclose(commanded[flex[1]], 0.6)
    assert np.isnan(frozen[flex[2]]) and np.isnan(frozen[flex[3]])
    assert np.isclose(commanded[flex[2]], 1.2) and np.isclose(commanded[flex[3]], 1.2)
    # Then the middle phalanx meets it: the PIP stops too, where it has got to.
    q_now[flex[2]] = 0.9
    commanded, frozen = settle_on_contact(targets, q_now, {1, 2}, frozen, squeeze_rad=0.1)
    assert np.isclose(commanded[flex[1]], 0.6) and np.isclose(commanded[flex[2]], 1.0)
    assert np.isnan(frozen[flex[3]])


def test_a_hold_needs_opposition_not_fingertips_in_a_row():
    from handover.control.receiver import is_holding

    assert is_holding(True, {"index"})  # against the palm
    assert is_holding(False, {"thumb", "middle"})  # a pinch
    assert not is_holding(False, {"index", "middle", "ring"})  # all on one side: it tips off
    assert not is_holding(True, set())


def test_once_holding_the_arm_stops_pushing_and_presses_on_only_lightly():
    from handover.control.receiver import HOLD_PRESS_M, arm_offset, hold_offset

    meet = np.array([0.0, 0.0, 0.010 + MEET_PRESS_M])  # crossing a 1 cm gap and pressing on
    arm_now = np.array([0.0, 0.0, 0.011])  # the object stopped the hand 1.1 cm in
    hold = hold_offset(arm_now, meet)
    assert np.allclose(hold, [0.0, 0.0, 0.011 + HOLD_PRESS_M])
    take = np.array([0.01, 0.0, 0.015])
    # Touched at 1.0 s, holding from 1.2 s; the meeting done at 1.3 s, when the hold is set.
    args = dict(touched_at_s=1.0, meet_W=meet, meet_s=0.3, held_since_s=1.2, take_W=take, take_after_s=0.5,
                take_duration_s=0.6, hold_W=hold, hold_since_s=1.3, ease_s=0.15)
    assert np.allclose(arm_offset(1.3, **args), meet)  # pressing while the fingers close
    assert np.allclose(arm_offset(1.5, **args), hold)  # held: eased off to the light press
    assert np.allclose(arm_offset(3.0, **args), hold + take)  # then taken
    # Without a hold target (a hand that never held), the meeting press stays.
    assert np.allclose(arm_offset(1.5, **{**args, "hold_W": None, "hold_since_s": None}), meet)


def test_an_object_held_still_nearby_is_timed_from_when_it_stopped_there():
    from handover.control.receiver import still_nearby_since

    assert still_nearby_since(True, None, 2.0) == 2.0  # it stopped a little way off
    assert still_nearby_since(True, 2.0, 2.4) == 2.0  # and stays there
    assert still_nearby_since(False, 2.0, 2.5) is None  # moved on, or away: the wait starts again


def test_one_search_at_the_widest_reach_answers_every_nearer_one():
    # The simulated receiver looks for the object once a tick, out to its widest reach,
    # and derives the nearer ones: that must be what a search at each reach finds.
    from handover.control.receiver import within_reach

    rng = np.random.default_rng(3)
    hand = rng.uniform(-0.05, 0.05, (60, 3))
    for trial in range(40):
        obj = rng.uniform(-0.2, 0.2, (80, 3)) + rng.uniform(-0.1, 0.1, 3)
        wide = gap_to_object(hand, obj, 0.10)
        for reach in (0.015, 0.04, 0.10):
            direct = gap_to_object(hand, obj, reach)
            derived = within_reach(wide, reach)
            assert (direct is None) == (derived is None), (trial, reach)
            if direct is not None:
                assert np.array_equal(direct, derived)


def test_smoothstep_scalar_path_matches_the_array_path():
    from handover.control.receiver import smoothstep

    s = np.linspace(-0.5, 1.5, 41)
    scalar = np.array([smoothstep(float(v)) for v in s])
    np.testing.assert_array_equal(scalar, smoothstep(s))
    assert smoothstep(-1.0) == 0.0 and smoothstep(2.0) == 1.0 and smoothstep(0.5) == 0.5


def _pose(p=(0.0, 0.0, 0.0), yaw_rad=0.0) -> np.ndarray:
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    X = np.eye(4)
    X[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    X[:3, 3] = p
    return X


def test_the_grip_pulls_the_object_back_to_where_it_was_held_within_a_persons_strength():
    from handover.control.receiver import HoldModel, hold_gains, hold_wrench

    model = HoldModel()
    gains = hold_gains(0.5, 1e-3, 0.002, model)
    k, d, k_rot, d_rot = gains
    X_WP, X_PO = _pose((0.5, 0.0, 0.3)), _pose((0.0, 0.0, 0.04))
    still = np.zeros(6)
    com = np.array([0.0, 0.0, 0.01])
    held = X_WP @ X_PO
    force, torque, given = hold_wrench(X_WP, still, held, still, com, X_PO, gains, model)
    assert np.allclose(force, 0.0) and np.allclose(torque, 0.0) and not given
    # Sagged 3 mm: pulled back up by the spring.
    force, _, given = hold_wrench(X_WP, still, held @ _pose((0.0, 0.0, -0.003)), still, com, X_PO, gains, model)
    assert np.allclose(force, [0.0, 0.0, k * 0.003]) and not given
    # Turned 0.1 rad about z: turned back.
    _, torque, _ = hold_wrench(X_WP, still, held @ _pose(yaw_rad=0.1), still, com, X_PO, gains, model)
    assert np.allclose(torque, [0.0, 0.0, -k_rot * 0.1], atol=1e-9)
    # Dragged 1.5 cm: the grip resists with three quarters of a person's grip force, and
    # holds on; dragged fast, no more than all of it.
    force, _, given = hold_wrench(X_WP, still, held @ _pose((0.015, 0.0, 0.0)), still, com, X_PO, gains, model)
    assert np.allclose(force, [-0.75 * model.max_force_n, 0.0, 0.0]) and not given
    dragged = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    force, _, _ = hold_wrench(X_WP, still, held @ _pose((0.015, 0.0, 0.0)), dragged, com, X_PO, gains, model)
    assert np.isclose(np.linalg.norm(force), model.max_force_n) and force[0] < 0
    # Dragged past max_slip_m, it gives.
    assert hold_wrench(X_WP, still, held @ _pose((0.025, 0.0, 0.0)), still, com, X_PO, gains, model)[2]


def test_the_grips_gains_stay_within_what_the_plant_step_integrates():
    from handover.control.receiver import HoldModel, hold_gains

    model = HoldModel()
    k, d, _, _ = hold_gains(0.5, 1e-3, 0.002, model)
    assert np.isclose(k, model.max_force_n / model.max_slip_m) and np.isclose(d, 2 * np.sqrt(k * 0.5))
    # A 20 g toothbrush (and its small inertia) is held as stiffly as the step allows.
    k, d, k_rot, d_rot = hold_gains(0.02, 2e-6, 0.002, model)
    assert np.isclose(k * 0.002**2 / 0.02, 0.25) and d * 0.002 / 0.02 <= 0.5 + 1e-12
    assert np.isclose(k_rot * 0.002**2 / 2e-6, 0.25) and d_rot * 0.002 / 2e-6 <= 0.5 + 1e-12
