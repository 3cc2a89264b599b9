"""Stage answers cross the diagram as shared values: Drake's copies of abstract state and
outputs (taken at every update) hand back the answer itself, not a duplicate of its
arrays and trajectories."""

import copy

import numpy as np
from pydrake.common.value import AbstractValue

from handover.types import GraspSelection, HandoverStatus, MotionPlanResult, SharedValue, Stage


def test_drakes_copies_of_a_stage_answer_are_the_answer_itself():
    answer = GraspSelection(True, q_handover_rad=np.zeros(6), timings_s={"total_s": 0.1})
    value = AbstractValue.Make(answer)
    assert value.Clone().get_value() is answer
    assert copy.deepcopy(answer) is answer and copy.copy(answer) is answer


def test_every_stage_answer_is_a_frozen_shared_value():
    import dataclasses

    for kind in (GraspSelection, HandoverStatus, MotionPlanResult):
        assert issubclass(kind, SharedValue) and kind.__dataclass_params__.frozen
    status = HandoverStatus()
    later = dataclasses.replace(status, stage=Stage.DONE)  # a new answer is a new object
    assert later is not status and status.stage == Stage.LISTENING
