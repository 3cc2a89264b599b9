"""The motion planner as a LeafSystem: a thin adapter over
``handover.planning.handover_motion``.

Inputs: ``request`` (1: planning reruns only when it changes), ``object_id`` (str),
``object_pose_on_table`` (RigidTransform X_WO), ``grasp_selection`` (GraspSelection),
``X_WG`` (RigidTransform: the matched handover pose of the TCP), ``real_hand``
(HandObservation: the hand and forearm to avoid), ``ur5e.state_estimated`` (12: the
start). Outputs, from state: ``motion_plan`` (MotionPlanResult) and ``answered``.

Where the selected grasp's motion cannot be planned, the selection's fallback grasps are
planned in turn (``handover_motion.plan_over_grasps``; ``MotionPlanResult.fallback`` says
which one the plan carries out).
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from handover.objects import load_object
from handover.planning.handover_grasp import observed_hand_obstacles
from handover.planning.handover_motion import HandoverMotionConfig, plan_over_grasps
from handover.planning.trajectory import PlanningError
from handover.systems.requests import RequestGate
from handover.types import FingerMounting, GraspSelection, HandObservation, MotionPlanResult


class MotionPlanningSystem(LeafSystem):
    def __init__(self, mounting: FingerMounting | str, q_home, *, table_size_m=(1.4, 1.2, 0.05),
                 table_center_xy_m=(0.35, 0.0), config: HandoverMotionConfig = HandoverMotionConfig(), period_s: float = 0.05):
        super().__init__()
        self._gate = RequestGate(self, self._update, period_s)
        self._mounting = FingerMounting(mounting)
        self._q_home = np.asarray(q_home, float)
        self._table = (tuple(table_size_m), tuple(table_center_xy_m))
        self._config = config
        self._object_id = self.DeclareAbstractInputPort("object_id", AbstractValue.Make(""))
        self._X_WO = self.DeclareAbstractInputPort("object_pose_on_table", AbstractValue.Make(RigidTransform()))
        self._selection = self.DeclareAbstractInputPort("grasp_selection", AbstractValue.Make(GraspSelection(False)))
        self._X_WG = self.DeclareAbstractInputPort("X_WG", AbstractValue.Make(RigidTransform()))
        self._real = self.DeclareAbstractInputPort("real_hand", AbstractValue.Make(HandObservation(found=False)))
        self._state = self.DeclareVectorInputPort("ur5e.state_estimated", 12)
        self._result = self.DeclareAbstractState(AbstractValue.Make(MotionPlanResult(False, reason="no request yet")))
        self.DeclareStateOutputPort("motion_plan", self._result)

    def _update(self, context, state, seq):
        t0 = time.perf_counter()
        selection: GraspSelection = self._selection.Eval(context)
        real: HandObservation = self._real.Eval(context)
        if not selection.feasible or not real.found:
            result = MotionPlanResult(False, segment="inputs", reason="no feasible grasp or no receiving hand to plan for")
        else:
            hand_vertices, forearm = observed_hand_obstacles(real, making_way=True)
            try:
                plan, fallback = plan_over_grasps(
                    selection, self._X_WG.Eval(context).GetAsMatrix4(), load_object(self._object_id.Eval(context)),
                    mounting=self._mounting, q_start=self._state.Eval(context)[:6], q_home=self._q_home,
                    X_WO_table=self._X_WO.Eval(context).GetAsMatrix4(), hand_vertices_W=hand_vertices, forearm_W=forearm,
                    hand_center_W=real.frame.center_m, palm_normal_W=real.frame.palm_normal, table_size_m=self._table[0],
                    table_center_xy_m=self._table[1], config=self._config,
                )
                options = (selection, *selection.fallbacks)
                result = MotionPlanResult(True, plan, planning_s=time.perf_counter() - t0, grasp=options[fallback].grasp,
                                          fallback=fallback)
            except PlanningError as e:
                result = MotionPlanResult(False, segment=e.segment, reason=e.reason, planning_s=time.perf_counter() - t0)
        state.get_mutable_abstract_state(self._result).set_value(result)
