"""The object's pose on the table as the simulator knows it, for simulation runs.

Object pose estimation is not one of this system's stages: on hardware the scenario's
pose is used (or a user's estimator wired to the same ``object_pose_on_table`` inputs).
In simulation the object settles where the physics puts it (a screwdriver rolls a few
millimetres, a knife slides 6 mm), and a grasp planned on the nominal pose then misses a
6 mm shaft; the simulator's pose stands in for an estimator, as simulation benchmarks
of handovers commonly give it.
"""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem


class SimulatedObjectPose(LeafSystem):
    """In: ``body_poses`` (the plant's); out: ``X_WO`` (RigidTransform of one body)."""

    def __init__(self, body_index: int):
        super().__init__()
        self._body_index = int(body_index)
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareAbstractOutputPort("X_WO", lambda: AbstractValue.Make(RigidTransform()), self._calc)

    def _calc(self, context, output):
        output.set_value(self._poses.Eval(context)[self._body_index])
