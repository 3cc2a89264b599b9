"""The UR5e e-series' built-in force/torque sensing, simulated: the wrench the tool
(gripper and whatever it holds) exerts on the flange, from the plant's reaction force at
the tool0–gripper weld, in the world frame, laid out as ur_rtde's getActualTCPForce:
[Fx, Fy, Fz (N), Tx, Ty, Tz (N m)]. The real controller reports it with the payload
compensated; users of the port look at changes (a receiver taking the load), not at the
absolute value."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem


class FlangeWrenchSensor(LeafSystem):
    """In: ``reaction_forces`` (the plant's), ``body_poses``; out: ``wrench`` (6)."""

    def __init__(self, plant, weld_joint):
        super().__init__()
        self._joint_index = int(weld_joint.index())
        self._child_body_index = int(weld_joint.child_body().index())
        self._X_BJc = weld_joint.frame_on_child().GetFixedPoseInBodyFrame()
        self._reactions = self.DeclareAbstractInputPort("reaction_forces", plant.get_reaction_forces_output_port().Allocate())
        self._poses = self.DeclareAbstractInputPort("body_poses", plant.get_body_poses_output_port().Allocate())
        self.DeclareVectorOutputPort("wrench", 6, self._calc)

    def _calc(self, context, output):
        F_CJc_Jc = self._reactions.Eval(context)[self._joint_index]
        X_WB: RigidTransform = self._poses.Eval(context)[self._child_body_index]
        R_WJc = (X_WB @ self._X_BJc).rotation()
        # The flange pushes the tool with F; the tool pushes the flange with -F.
        force_W = -(R_WJc @ F_CJc_Jc.translational())
        torque_W = -(R_WJc @ F_CJc_Jc.rotational())
        output.SetFromVector(np.concatenate([force_W, torque_W]))
