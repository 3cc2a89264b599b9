"""LeafSystems for grasp selection and hand matching: thin adapters over
handover.planning.handover_grasp and handover.grasping.matching."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from handover.hand import receiving_point
from handover.grasping.matching import place_handover
from handover.grasping.selection import SelectionConfig
from handover.objects import load_object
from handover.planning.handover_grasp import observed_hand_obstacles, prepare_grasp_stage, select_over_imagined_hands
from handover.systems.requests import RequestGate
from handover.types import Failure, FingerMounting, GraspSelection, HandObservation, ImaginedHand


class GraspSelectionSystem(LeafSystem):
    """Selects the handover grasp when a new request arrives.

    Inputs: `request` (1: a sequence number; selection reruns only when it changes),
    `object_id` (str), `imagination` (Imagination: its hands are tried best first, and
    the first with a feasible grasp is kept) or, when that is not connected,
    `imagined_hand` (ImaginedHand, object frame); `real_hand` (HandObservation, world),
    `object_pose_on_table` (RigidTransform X_WO).
    Outputs, from state: `grasp_selection` (GraspSelection) and `imagined_hand` (the hand
    it was selected against, which matching must carry onto the real one)."""

    def __init__(self, mounting: FingerMounting | str, *, check_reach: bool = True, period_s: float = 0.05, seed: int = 0,
                 selection: SelectionConfig = SelectionConfig(), avoid_usage_region: bool = True):
        super().__init__()
        self._gate = RequestGate(self, self._update, period_s)
        self._selection = selection
        self._avoid_usage_region = avoid_usage_region
        self._mounting = FingerMounting(mounting)
        self._check_reach = check_reach
        self._seed = seed
        prepare_grasp_stage(self._mounting, check_reach)
        self._object_id = self.DeclareAbstractInputPort("object_id", AbstractValue.Make(""))
        from handover.types import Imagination

        self._imagination = self.DeclareAbstractInputPort("imagination", AbstractValue.Make(Imagination(False, "")))
        self._imagined = self.DeclareAbstractInputPort("imagined_hand", AbstractValue.Make(_placeholder_hand()))
        self._real = self.DeclareAbstractInputPort("real_hand", AbstractValue.Make(HandObservation(found=False)))
        self._X_WO = self.DeclareAbstractInputPort("object_pose_on_table", AbstractValue.Make(RigidTransform()))
        self._result = self.DeclareAbstractState(AbstractValue.Make(GraspSelection(False, reason="no request yet")))
        self._used_hand = self.DeclareAbstractState(AbstractValue.Make(_placeholder_hand()))
        self.DeclareStateOutputPort("grasp_selection", self._result)
        self.DeclareStateOutputPort("imagined_hand", self._used_hand)

    def _hands(self, context) -> list[ImaginedHand]:
        if self._imagination.HasValue(context):
            imagination = self._imagination.Eval(context)
            if imagination.ok and imagination.hands:
                return list(imagination.hands)
        if self._imagined.HasValue(context):
            return [self._imagined.Eval(context)]
        return []

    def _update(self, context, state, seq):
        real: HandObservation = self._real.Eval(context)
        if not real.found or real.frame is None:
            result = GraspSelection(False, reason=f"no feasible grasp: no receiving hand seen ({real.reason or 'no observation'})",
                                    failure=Failure.NO_SELECTION_INPUT)
        else:
            obj = load_object(self._object_id.Eval(context))
            hands = self._hands(context)
            if not hands:
                result = GraspSelection(False, reason="no feasible grasp: no imagined hand to select against",
                                        failure=Failure.NO_SELECTION_INPUT)
            else:
                # The reach checks keep the gripper off the hand as the planner will: as seen
                # and as it opens to make way (a grasp whose handover pose only the hand as
                # seen leaves room for fails the plan, and its fallbacks are tried instead).
                hand_surface, forearm = observed_hand_obstacles(real, making_way=True)
                found, used = select_over_imagined_hands(
                    obj, hands, real.frame, self._mounting, self._X_WO.Eval(context).GetAsMatrix4(),
                    real_hand_vertices_W=hand_surface, forearm_W=forearm,
                    receiving_point_W=None if real.keypoints_W_m is None else receiving_point(real.keypoints_W_m,
                                                                                              real.frame.palm_normal),
                    real_hand_pose=real.pose, check_reach=self._check_reach, seed=self._seed, selection=self._selection,
                    avoid_usage_region=self._avoid_usage_region,
                )
                result = found.selection
                state.get_mutable_abstract_state(self._used_hand).set_value(used)
        state.get_mutable_abstract_state(self._result).set_value(result)


class HandMatchingSystem(LeafSystem):
    """Matching: inputs `imagined_hand` (ImaginedHand), `real_hand` (HandObservation) and
    `grasp_selection` (GraspSelection); outputs `X_WG` (the gripper's TCP at the handover)
    and `X_WO` (the object there), as RigidTransforms, and `H` (4x4 flattened, 16).
    Closed-form and cheap, so it is computed in the output."""

    def __init__(self):
        super().__init__()
        self._imagined = self.DeclareAbstractInputPort("imagined_hand", AbstractValue.Make(_placeholder_hand()))
        self._real = self.DeclareAbstractInputPort("real_hand", AbstractValue.Make(HandObservation(found=False)))
        self._grasp = self.DeclareAbstractInputPort("grasp_selection", AbstractValue.Make(GraspSelection(False)))
        self.DeclareAbstractOutputPort("X_WG", lambda: AbstractValue.Make(RigidTransform()), self._calc_X_WG)
        self.DeclareAbstractOutputPort("X_WO", lambda: AbstractValue.Make(RigidTransform()), self._calc_X_WO)
        self.DeclareVectorOutputPort("H", 16, self._calc_H)

    def _placement(self, context):
        selection: GraspSelection = self._grasp.Eval(context)
        real: HandObservation = self._real.Eval(context)
        if not selection.feasible or not real.found:
            return None
        return place_handover(self._imagined.Eval(context).frame_O, real.frame, selection.grasp.X_OG)

    def _calc_X_WG(self, context, output):
        p = self._placement(context)
        output.set_value(RigidTransform(p.X_WG) if p is not None else RigidTransform())

    def _calc_X_WO(self, context, output):
        p = self._placement(context)
        output.set_value(RigidTransform(p.X_WO) if p is not None else RigidTransform())

    def _calc_H(self, context, output):
        p = self._placement(context)
        output.SetFromVector((p.H if p is not None else np.full((4, 4), np.nan)).ravel())


def _placeholder_hand() -> ImaginedHand:
    from handover.types import Hand, HandFrame, HandPose

    frame = HandFrame(np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 0, 1.0]), np.eye(3))
    pose = HandPose(Hand.RIGHT, np.zeros((16, 3)), np.zeros(3))
    return ImaginedHand(Hand.RIGHT, pose, np.zeros((0, 3)), np.zeros((21, 3)), frame, source="none")
