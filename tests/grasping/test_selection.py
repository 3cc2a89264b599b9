"""Grasp selection against the imagined hand: the paper's objective, the hard constraints,
and "no feasible grasp" with its reason."""

import numpy as np
import pytest

from handover.grasping.antipodal import GripperGeometry
from handover.grasping.selection import SelectionConfig, gripper_hand_clearance, select_grasp
from handover.hand import sample_receiving_hand
from handover.imagery.prior import prior_imagined_hand
from handover.objects import load_object
from handover.types import Failure
from handover.planning.handover_grasp import (
    PREGRASP_CLEARANCE_M, _robot_with_object, approach_clearance_m, reach_check, select_handover_grasp,
)
from handover.types import FingerMounting, GraspCandidate

X_WO_TABLE = np.array([[1, 0, 0, 0.45], [0, 1, 0, -0.15], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _grasp_with_approach(approach, centre):
    z = np.asarray(approach, float) / np.linalg.norm(approach)
    x = np.cross(z, [0.0, 0.0, 1.0]) if abs(z[2]) < 0.9 else np.array([1.0, 0, 0])
    x /= np.linalg.norm(x)
    X = np.eye(4)
    X[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    X[:3, 3] = centre
    return GraspCandidate(X_OG=X, width_m=0.02, quality=1.0)


def test_objective_prefers_the_approach_opposite_the_hand_not_perpendicular():
    obj = load_object("knife")
    hand = prior_imagined_hand(obj, "right")
    v_h = hand.frame_O.direction
    far = hand.frame_O.center_m + np.array([0.5, 0.5, 0.5])  # far from the hand: clearance is no issue
    opposite = _grasp_with_approach(-v_h, far)
    perpendicular = _grasp_with_approach(np.cross(v_h, [0.0, 0.0, 1.0]), far)
    result = select_grasp([perpendicular, opposite], hand, GripperGeometry.for_mounting("inward"), 0.2)
    assert result.feasible
    assert result.terms.cos_approach_hand == pytest.approx(-1.0, abs=1e-9)
    assert result.grasp is opposite


def test_hand_clearance_is_measured_to_every_hand_vertex():
    obj = load_object("knife")
    hand = prior_imagined_hand(obj, "right")
    on_hand = _grasp_with_approach([0, 0, -1.0], hand.frame_O.center_m)
    clearance = gripper_hand_clearance([on_hand], hand.vertices_O_m, GripperGeometry.for_mounting("inward"))
    assert clearance[0] < 0.0  # the gripper sits in the hand
    result = select_grasp([on_hand], hand, GripperGeometry.for_mounting("inward"), 0.2)
    assert not result.feasible and "clears the hand" in result.reason and result.failure == Failure.GRASP_NEAR_HAND


@pytest.mark.parametrize("object_id", ["screwdriver", "pincer", "hammer", "eyeglasses", "toothbrush"])
def test_selected_grasps_fit_clear_the_hand_and_avoid_the_usage_region(object_id):
    obj = load_object(object_id)
    for side in ("left", "right"):
        imagined = prior_imagined_hand(obj, side)
        real = sample_receiving_hand(3, side=side, beta=np.zeros(10))
        result = select_handover_grasp(obj, imagined, real.frame, "inward", X_WO_TABLE, real_hand_vertices_W=real.vertices_W_m)
        sel = result.selection
        assert sel.feasible, f"{object_id} {side}: {sel.reason}"
        assert 0.001 <= sel.grasp.width_m <= 0.039
        assert sel.terms.clearance_to_hand_m >= 0.02
        # Off the usage region: no contact point lies on it.
        assert not np.any(obj.is_usage_point(sel.grasp.contact_points_O_m, max_distance_m=0.003))
        assert sel.q_handover_rad is not None and sel.q_pick_rad is not None
        assert result.num_candidates >= 1
        # Its approach clears the object's collision model (the point cloud can miss a wall).
        arm = _robot_with_object(FingerMounting.INWARD, str(obj.sdf_path), np.ascontiguousarray(X_WO_TABLE, float).tobytes())
        clearance = approach_clearance_m(arm, X_WO_TABLE @ sel.grasp.X_OG, sel.q_pick_rad)
        assert clearance is not None and clearance >= 0.0
        # And its pre-grasp, where the planner goes first, keeps the planner's margin to it.
        pre = reach_check("inward", real.vertices_W_m, None).pre_grasp_ik(X_WO_TABLE @ sel.grasp.X_OG, sel.q_pick_rad)
        assert pre.success and arm.min_distance_m(pre.q) >= PREGRASP_CLEARANCE_M


def test_grasps_whose_approach_would_run_into_the_object_are_passed_over_with_the_reason(monkeypatch):
    from handover.planning import handover_grasp

    obj = load_object("hammer")
    imagined = prior_imagined_hand(obj, "right")
    real = sample_receiving_hand(3, side="right", beta=np.zeros(10))
    first = select_handover_grasp(obj, imagined, real.frame, "inward", X_WO_TABLE, real_hand_vertices_W=real.vertices_W_m).selection
    assert first.feasible
    struck = first.grasp.X_OG.tobytes()
    real_check = handover_grasp.approach_clearance_m

    def strikes_the_first_choice(arm, X_pick, q_pick):
        X_OG = np.linalg.inv(X_WO_TABLE) @ X_pick
        return -0.002 if np.allclose(X_OG, np.frombuffer(struck).reshape(4, 4), atol=1e-9) else real_check(arm, X_pick, q_pick)

    monkeypatch.setattr(handover_grasp, "approach_clearance_m", strikes_the_first_choice)
    second = select_handover_grasp(obj, imagined, real.frame, "inward", X_WO_TABLE, real_hand_vertices_W=real.vertices_W_m).selection
    assert second.feasible and not np.allclose(second.grasp.X_OG, first.grasp.X_OG)
    monkeypatch.setattr(handover_grasp, "approach_clearance_m", lambda arm, X_pick, q_pick: -0.002)
    none = select_handover_grasp(obj, imagined, real.frame, "inward", X_WO_TABLE, real_hand_vertices_W=real.vertices_W_m).selection
    assert not none.feasible and "run into the object" in none.reason and none.failure == Failure.GRASP_OUT_OF_REACH


def test_a_knife_lying_flat_is_not_held_by_its_blade_s_edges():
    # Its handle is the receiver's; the robot's grasps left are on the 2 mm blade's edges,
    # which the pads flip out of (grasp_kernel.judge_grasps): no grasp, and the count says why.
    obj = load_object("knife")
    imagined = prior_imagined_hand(obj, "right")
    real = sample_receiving_hand(3, side="right", beta=np.zeros(10))
    sel = select_handover_grasp(obj, imagined, real.frame, "inward", X_WO_TABLE, real_hand_vertices_W=real.vertices_W_m).selection
    assert not sel.feasible and sel.failure == Failure.NO_GRASP_HOLDS
    assert sel.rejected.get("contacts on an edge too thin to press on squarely", 0) >= 10


def test_no_fitting_grasp_says_width():
    obj = load_object("can")  # 66 mm: nothing fits the inward mounting's 1-39 mm
    imagined = prior_imagined_hand(obj, "right")
    real = sample_receiving_hand(0, side="right")
    result = select_handover_grasp(obj, imagined, real.frame, "inward", X_WO_TABLE, check_reach=False)
    assert not result.selection.feasible
    assert "no feasible grasp" in result.selection.reason and "width" in result.selection.reason
    assert result.selection.failure == Failure.NO_GRASP_HOLDS


def test_a_hand_no_grasp_can_clear_says_clearance():
    obj = load_object("screwdriver")
    imagined = prior_imagined_hand(obj, "right")
    config = SelectionConfig(min_clearance_m=0.5)  # nothing clears a hand by half a metre
    real = sample_receiving_hand(0, side="right")
    result = select_handover_grasp(obj, imagined, real.frame, "inward", X_WO_TABLE, check_reach=False, selection=config)
    assert not result.selection.feasible and "clears the hand" in result.selection.reason


def test_a_bottle_held_by_its_neck_holds_only_near_upright_at_the_table_and_the_handover():
    # The inward fingers (up to 39 mm) fit only the neck and cap, well above the bottle's
    # centre of mass: the pads hold it near upright but not on its side, so the chosen
    # grasp carries a tilt limit that both of its poses keep to (the carry keeps to it too).
    from handover.planning.handover_grasp import MIN_CARRY_TORQUE_MARGIN
    from handover.planning.pick import carry_tilt_limit, grip_force_for_mass_n

    obj = load_object("bottle")
    imagined = prior_imagined_hand(obj, "left")
    real = sample_receiving_hand(3, side="left", beta=np.zeros(10))
    result = select_handover_grasp(obj, imagined, real.frame, "inward", X_WO_TABLE, real_hand_vertices_W=real.vertices_W_m)
    assert result.selection.feasible, result.selection.reason
    g = result.selection.grasp
    limit = carry_tilt_limit(g, obj.com_O_m, obj.mass_kg, grip_force_for_mass_n(obj.mass_kg), MIN_CARRY_TORQUE_MARGIN)
    assert limit is not None  # not every orientation holds
    assert limit.allows((X_WO_TABLE @ g.X_OG)[:3, :3]) and limit.allows(result.placement.X_WG[:3, :3])
    turned = [limit.allows(R @ (X_WO_TABLE @ g.X_OG)[:3, :3]) for R in _quarter_turns()]
    assert not all(turned)


def _quarter_turns():
    """The bottle turned a quarter about the world's x and y axes, both ways."""
    c, s = 0.0, 1.0
    Rx = np.array([[1, 0, 0], [0, c, -s], [0, s, c]], float)
    Ry = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], float)
    return [Rx, Rx.T, Ry, Ry.T]


def test_grasps_command_reports_each_object_and_hand_and_the_stage_time(capsys):
    import json

    from handover.cli import main as cli_main

    assert cli_main(["grasps", "--object", "cup,can", "--hand", "both", "--imagery", "prior", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["summary"]["cases"] == 4 and [r["hand"] for r in out["results"]] == ["left", "right"] * 2
    # The can (66 mm) only fits the outward fingers; the cup's handle the inward ones.
    assert out["summary"]["mounting"] == {"cup": "inward", "can": "outward"}
    gripper = {m: GripperGeometry.for_mounting(m) for m in ("inward", "outward")}
    for r in out["results"]:
        assert r["timings_s"]["grasp_stage_s"] >= r["timings_s"]["total_s"] > 0.0
        if r["feasible"]:
            g = gripper[r["mounting"]]
            assert g.min_width_m <= r["grasp"]["width_m"] <= g.max_width_m and r["clearance_to_hand_m"] >= 0.02
        else:
            assert r["reason"].startswith("no feasible grasp")
    assert out["summary"]["feasible"] >= 1


def test_grasps_command_repeats_each_object_afresh_with_the_same_answer(capsys):
    import json

    from handover.cli import main as cli_main

    args = ["grasps", "--object", "cup", "--hand", "both", "--imagery", "prior", "--mounting", "inward", "--json"]
    assert cli_main(args) == 0
    once = json.loads(capsys.readouterr().out)
    assert cli_main(args + ["--repeat", "2"]) == 0
    twice = json.loads(capsys.readouterr().out)
    assert twice["summary"]["repeat"] == 2
    for a, b in zip(once["results"], twice["results"]):
        assert a["feasible"] == b["feasible"] and a.get("grasp") == b.get("grasp") and a["reason"] == b["reason"]
    with pytest.raises(SystemExit, match="--repeat must be at least 1"):
        cli_main(args + ["--repeat", "0"])
