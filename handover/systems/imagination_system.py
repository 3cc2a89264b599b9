"""The imagery stage as a LeafSystem: a thin adapter over ``handover.imagery``.

Inputs: ``request`` (1: a sequence number; imagination reruns only when it changes),
``task`` (str, the intent stage's sentence), ``object_cloud`` (ObjectPointCloud, object
frame), ``real_hand`` (HandObservation: its side is the fallback when the task names no
hand, and its finger pose says which receiving type to imagine).
Outputs, from state: ``imagination`` (Imagination: all samples, timings, or the reason it
failed) and ``imagined_hand`` (ImaginedHand: the best sample, in the object frame).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from handover.hand import nearest_receiving_type
from handover.imagery.imagine import ImageryInputError, takes_oversample
from handover.systems.requests import RequestGate
from handover.types import HandObservation, Imagination, ObjectPointCloud


def _empty_cloud() -> ObjectPointCloud:
    return ObjectPointCloud("", np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, dtype=np.int64), (), np.zeros(0, dtype=bool))


class ImaginationSystem(LeafSystem):
    def __init__(self, imaginer=None, *, samples: int = 8, oversample: float | None = None, seed: int = 0,
                 period_s: float = 0.05):
        """``imaginer``: anything with ``imagine(task, cloud, samples, seed, perceived_side,
        grasp_type) -> Imagination`` — the shipped diffusion model (default), the
        ``PriorImaginer`` baseline, or a user's own (e.g. Text2HOI with MANO).
        ``oversample``: passed on to an imaginer that takes one (``takes_oversample``; the
        shipped model generates ``samples * oversample`` and keeps the best); None: the
        imaginer's own. The handover diagram asks the shipped model for all 8 it
        generates, best first (``MakeHandoverDiagram``)."""
        super().__init__()
        self._gate = RequestGate(self, self._update, period_s)
        if imaginer is None:
            from handover.imagery.imagine import HandImaginer

            imaginer = HandImaginer.load()
        self._imaginer = imaginer
        self._samples = samples
        if oversample is not None and not takes_oversample(imaginer):
            raise ValueError(f"oversample={oversample} given, but {type(imaginer).__name__}.imagine takes no oversample; "
                             "pass None to let it generate as it does")
        self._imagine_kwargs = {} if oversample is None else {"oversample": oversample}
        self._seed = seed
        self._task = self.DeclareAbstractInputPort("task", AbstractValue.Make(""))
        self._cloud = self.DeclareAbstractInputPort("object_cloud", AbstractValue.Make(_empty_cloud()))
        self._real = self.DeclareAbstractInputPort("real_hand", AbstractValue.Make(HandObservation(found=False)))
        from handover.systems.grasp_systems import _placeholder_hand

        self._placeholder = _placeholder_hand()
        self._result = self.DeclareAbstractState(AbstractValue.Make(Imagination(False, "", reason="no request yet")))
        self._best = self.DeclareAbstractState(AbstractValue.Make(self._placeholder))
        self.DeclareStateOutputPort("imagination", self._result)
        self.DeclareStateOutputPort("imagined_hand", self._best)

    def _update(self, context, state, seq):
        task = self._task.Eval(context)
        real: HandObservation = self._real.Eval(context)
        perceived_side = real.side if real.found else None
        grasp_type = nearest_receiving_type(real.pose.theta_rad, real.pose.side) if real.found and real.pose is not None else None
        try:
            result = self._imaginer.imagine(task, self._cloud.Eval(context), samples=self._samples, **self._imagine_kwargs,
                                            seed=self._seed + int(seq), perceived_side=perceived_side, grasp_type=grasp_type)
        except ImageryInputError as e:
            result = Imagination(False, task, reason=str(e))
        state.get_mutable_abstract_state(self._result).set_value(result)
        state.get_mutable_abstract_state(self._best).set_value(result.hands[0] if result.ok and result.hands else self._placeholder)
