"""Small MultibodyPlant queries the project asks in several places."""

from __future__ import annotations


def instance_collision_geometries(plant, *instances) -> list:
    """The collision geometry ids of every body of the given model instances."""
    return [g for instance in instances for b in plant.GetBodyIndices(instance)
            for g in plant.GetCollisionGeometriesForBody(plant.get_body(b))]
