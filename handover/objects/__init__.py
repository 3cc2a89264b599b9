"""The object catalogue: 16 household objects generated from convex primitives.

``load_object(id)`` reads the generated model files (``models/objects/<id>/``) into an
:class:`ObjectModel` (mass properties, union mesh, parts with usage flags, analytic
signed distance, seeded surface point clouds). ``python -m handover.objects.generate``
regenerates those files from :mod:`handover.objects.designs`.
"""

from handover.objects.catalogue import (
    OBJECT_IDS,
    S0_IDS,
    S1_IDS,
    ObjectModel,
    ObjectPart,
    UnknownObjectError,
    load_object,
    models_dir,
    objects_dir,
)
from handover.objects.primitives import Box, Capsule, Cylinder, Ellipsoid, Primitive, Sphere

__all__ = [
    "OBJECT_IDS",
    "S0_IDS",
    "S1_IDS",
    "ObjectModel",
    "ObjectPart",
    "UnknownObjectError",
    "load_object",
    "models_dir",
    "objects_dir",
    "Primitive",
    "Box",
    "Cylinder",
    "Capsule",
    "Sphere",
    "Ellipsoid",
]
