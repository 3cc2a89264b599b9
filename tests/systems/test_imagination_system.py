"""The imagery LeafSystem: fixed inputs, a forced event, the imagined hand out."""

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from handover.hand import sample_receiving_hand
from handover.imagery.prior import PriorImaginer
from handover.objects import load_object
from handover.systems.imagination_system import ImaginationSystem
from handover.types import Hand, HandObservation, ObjectPointCloud, ReceivingGraspType


def _run(system, task, cloud, real=HandObservation(found=False), seq=1.0):
    context = system.CreateDefaultContext()
    system.GetInputPort("request").FixValue(context, [seq])
    system.GetInputPort("task").FixValue(context, task)
    system.GetInputPort("object_cloud").FixValue(context, cloud)
    system.GetInputPort("real_hand").FixValue(context, real)
    system.ExecuteForcedEvents(context)
    return system.GetOutputPort("imagination").Eval(context), system.GetOutputPort("imagined_hand").Eval(context)


def test_diffusion_system_imagines_the_hand_named_in_the_task():
    system = ImaginationSystem(samples=2)
    cloud = load_object("bottle").sample_point_cloud(512, 0)
    result, best = _run(system, "Pass the bottle to the right hand of human", cloud)
    assert result.ok and best.side == Hand.RIGHT and best.source == "diffusion"
    assert best.vertices_O_m.shape == (778, 3) and best.keypoints_O_m.shape == (21, 3)


def test_perceived_hand_gives_the_side_and_the_receiving_type():
    real_hand = sample_receiving_hand(0, side=Hand.LEFT, grasp_type=ReceivingGraspType.OPEN_PALM)
    real = HandObservation(found=True, side=Hand.LEFT, frame=real_hand.frame, keypoints_W_m=real_hand.keypoints_W_m, pose=real_hand.pose)
    system = ImaginationSystem(PriorImaginer())
    result, best = _run(system, "I need the hammer", load_object("hammer").sample_point_cloud(512, 0), real)
    assert result.ok and result.side == Hand.LEFT and result.side_source == "perceived"
    assert result.grasp_type == ReceivingGraspType.OPEN_PALM


def test_bad_input_is_reported_not_raised():
    system = ImaginationSystem(PriorImaginer())
    empty = ObjectPointCloud("cup", np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, dtype=int), ("a",), np.zeros(0, dtype=bool))
    result, best = _run(system, "Pass the cup to the left hand of human", empty)
    assert not result.ok and "empty" in result.reason and best.source == "none"


def test_system_wires_into_a_diagram_by_port_name():
    builder = DiagramBuilder()
    system = builder.AddSystem(ImaginationSystem(PriorImaginer()))
    builder.ExportInput(system.GetInputPort("task"), "task")
    builder.ExportOutput(system.GetOutputPort("imagined_hand"), "imagined_hand")
    diagram = builder.Build()
    assert diagram.HasOutputPort("imagined_hand")


def test_an_oversample_the_imaginer_cannot_take_is_refused():
    # The receiving-pose prior generates no extra samples to choose from: asked to, the
    # stage says so rather than dropping the request.
    with pytest.raises(ValueError, match="takes no oversample"):
        ImaginationSystem(PriorImaginer(), oversample=1.0)
