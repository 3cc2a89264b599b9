"""The whole handover's motion plan: the pick's approach into the object is checked."""

import numpy as np
import pytest

from handover.diagrams.scenario import HOME_JOINT_POSITIONS_RAD
from handover.grasping.matching import place_handover
from handover.hand import sample_receiving_hand
from handover.imagery.prior import prior_imagined_hand
from handover.objects import load_object
from handover.planning.handover_grasp import carry_tilt, select_handover_grasp
from handover.planning.handover_motion import plan_handover_motion
from handover.planning.trajectory import PlanningError

X_WO_TABLE = np.array([[1, 0, 0, 0.45], [0, 1, 0, -0.15], [0, 0, 1, 0], [0, 0, 0, 1.0]])


@pytest.fixture(scope="module")
def handover():
    obj = load_object("hammer")
    imagined = prior_imagined_hand(obj, "right")
    real = sample_receiving_hand(3, side="right", beta=np.zeros(10))
    sel = select_handover_grasp(obj, imagined, real.frame, "inward", X_WO_TABLE, real_hand_vertices_W=real.vertices_W_m).selection
    assert sel.feasible, sel.reason
    return obj, imagined, real, sel


def _plan(obj, imagined, real, sel, X_OG):
    q_home = np.asarray(HOME_JOINT_POSITIONS_RAD)
    return plan_handover_motion(
        mounting="inward", q_start=q_home, q_home=q_home, object_model=obj, X_WO_table=X_WO_TABLE, X_OG=X_OG,
        X_WG_handover=place_handover(imagined.frame_O, real.frame, X_OG).X_WG, hand_vertices_W=real.vertices_W_m,
        forearm_W=(real.pose.translation_m, real.elbow_W_m), hand_center_W=real.frame.center_m,
        palm_normal_W=real.frame.palm_normal, carry_tilt=carry_tilt(sel.grasp, obj),
        q_handover_seed=sel.q_handover_rad, q_pick_seed=sel.q_pick_rad)


def test_a_pick_whose_approach_runs_the_gripper_into_the_object_is_refused_before_the_arm_moves(handover):
    obj, imagined, real, sel = handover
    plan = _plan(obj, imagined, real, sel, sel.grasp.X_OG)  # the selected grasp: planned
    assert plan.delivery_s > 0 and np.isfinite(plan.min_clearance_m) and plan.min_clearance_m > 0.0
    # The same grasp 3 cm further in along its approach: the gripper ends inside the object.
    X_deep = np.array(sel.grasp.X_OG, float)
    X_deep[:3, 3] += X_deep[:3, 2] * 0.03
    with pytest.raises(PlanningError) as e:
        _plan(obj, imagined, real, sel, X_deep)
    assert e.value.segment == "approach the object" and "mm into the world" in e.value.reason
