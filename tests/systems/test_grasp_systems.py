"""The selection and matching LeafSystems, with fixed inputs (no simulator)."""

import numpy as np
from pydrake.math import RigidTransform

from handover.hand import sample_receiving_hand
from handover.imagery.prior import prior_imagined_hand
from handover.objects import load_object
from handover.systems.grasp_systems import GraspSelectionSystem, HandMatchingSystem
from handover.types import HandObservation


def test_selection_runs_on_a_new_request_and_matching_places_the_gripper():
    obj = load_object("hammer")
    imagined = prior_imagined_hand(obj, "right")
    real = sample_receiving_hand(3, side="right", beta=np.zeros(10))
    observation = HandObservation(found=True, side=real.side, frame=real.frame, keypoints_W_m=real.keypoints_W_m, pose=real.pose)
    selection = GraspSelectionSystem("inward")
    context = selection.CreateDefaultContext()
    selection.GetInputPort("object_id").FixValue(context, "hammer")
    selection.GetInputPort("imagined_hand").FixValue(context, imagined)
    selection.GetInputPort("real_hand").FixValue(context, observation)
    selection.GetInputPort("object_pose_on_table").FixValue(context, RigidTransform([0.45, -0.15, 0.0]))
    selection.GetInputPort("request").FixValue(context, [1.0])
    assert not selection.GetOutputPort("grasp_selection").Eval(context).feasible  # no event yet
    selection.ExecuteForcedEvents(context)
    result = selection.GetOutputPort("grasp_selection").Eval(context)
    assert result.feasible, result.reason
    assert result.terms.clearance_to_hand_m >= 0.02

    matching = HandMatchingSystem()
    mctx = matching.CreateDefaultContext()
    matching.GetInputPort("imagined_hand").FixValue(mctx, imagined)
    matching.GetInputPort("real_hand").FixValue(mctx, observation)
    matching.GetInputPort("grasp_selection").FixValue(mctx, result)
    X_WG = matching.GetOutputPort("X_WG").Eval(mctx).GetAsMatrix4()
    H = matching.GetOutputPort("H").Eval(mctx).reshape(4, 4)
    assert np.allclose(X_WG, H @ result.grasp.X_OG)
    # The imagined hand's centre lands on the real one's.
    c1 = np.append(imagined.frame_O.center_m, 1.0)
    assert np.allclose((H @ c1)[:3], real.frame.center_m, atol=1e-9)


def test_no_hand_seen_is_no_feasible_grasp_with_the_reason():
    selection = GraspSelectionSystem("inward", check_reach=False)
    context = selection.CreateDefaultContext()
    selection.GetInputPort("object_id").FixValue(context, "knife")
    selection.GetInputPort("imagined_hand").FixValue(context, prior_imagined_hand(load_object("knife"), "left"))
    selection.GetInputPort("real_hand").FixValue(context, HandObservation(found=False, reason="no hand in view"))
    selection.GetInputPort("object_pose_on_table").FixValue(context, RigidTransform())
    selection.GetInputPort("request").FixValue(context, [1.0])
    selection.ExecuteForcedEvents(context)
    result = selection.GetOutputPort("grasp_selection").Eval(context)
    assert not result.feasible and "no receiving hand" in result.reason


def test_the_selection_tries_the_imagined_hands_in_order_and_reports_the_one_it_used():
    import dataclasses

    from handover.types import Imagination

    obj = load_object("hammer")
    usable = prior_imagined_hand(obj, "right")
    # A hand "all over" the object: no gripper keeps 2 cm from it.
    smothering = dataclasses.replace(usable, vertices_O_m=obj.sample_point_cloud(512, 0).points_O_m, source="smothering")
    real = sample_receiving_hand(3, side="right", beta=np.zeros(10))
    observation = HandObservation(found=True, side=real.side, frame=real.frame, keypoints_W_m=real.keypoints_W_m, pose=real.pose)
    selection = GraspSelectionSystem("inward")
    context = selection.CreateDefaultContext()
    selection.GetInputPort("object_id").FixValue(context, "hammer")
    selection.GetInputPort("imagination").FixValue(context, Imagination(True, "task", hands=(smothering, usable)))
    selection.GetInputPort("real_hand").FixValue(context, observation)
    selection.GetInputPort("object_pose_on_table").FixValue(context, RigidTransform([0.45, -0.15, 0.0]))
    selection.GetInputPort("request").FixValue(context, [1.0])
    selection.ExecuteForcedEvents(context)
    result = selection.GetOutputPort("grasp_selection").Eval(context)
    assert result.feasible, result.reason
    assert result.timings_s["hands_tried"] == 2
    assert selection.GetOutputPort("imagined_hand").Eval(context).source == usable.source
