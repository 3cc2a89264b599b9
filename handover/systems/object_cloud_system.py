"""The object's point cloud for the imagery stage, from the catalogue: ``object_id`` (str)
in, ``object_cloud`` (ObjectPointCloud, object frame) out. The project knows its objects'
models (and the scenario where each lies); a perceived object cloud would plug in here."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from handover.objects import OBJECT_IDS, load_object
from handover.types import ObjectPointCloud


@lru_cache(maxsize=32)
def _cloud(object_id: str, num_points: int, seed: int) -> ObjectPointCloud:
    return load_object(object_id).sample_point_cloud(num_points, seed)


def _empty() -> ObjectPointCloud:
    return ObjectPointCloud("", np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, dtype=np.int64), (), np.zeros(0, dtype=bool))


class CatalogueCloudSystem(LeafSystem):
    def __init__(self, num_points: int = 1024, seed: int = 0):
        super().__init__()
        self._num_points, self._seed = num_points, seed
        self._object_id = self.DeclareAbstractInputPort("object_id", AbstractValue.Make(""))
        self.DeclareAbstractOutputPort("object_cloud", lambda: AbstractValue.Make(_empty()), self._calc)

    def _calc(self, context, output):
        object_id = self._object_id.Eval(context)
        # An id outside the catalogue (or none yet) gives an empty cloud, which the
        # imagery stage refuses with its reason.
        output.set_value(_cloud(object_id, self._num_points, self._seed) if object_id in OBJECT_IDS else _empty())
