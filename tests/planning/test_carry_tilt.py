"""The carry's tilt limit: the orientations in which a grasp holds the object against
gravity's twist, and the carry keeping to them."""

import dataclasses

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from pydrake.common.eigen_geometry import Quaternion

from handover.objects import load_object
from handover.planning.handover_grasp import MIN_CARRY_TORQUE_MARGIN, handover_grasp_candidates
from handover.planning.pick import CARRY_PATCH_RADIUS_CAP_M, carry_tilt_limit, gravity_torque_margin, grip_force_for_mass_n
from handover.types import FingerMounting


def _random_rotation(rng) -> np.ndarray:
    q = rng.normal(size=4)
    return RotationMatrix(Quaternion(q / np.linalg.norm(q))).matrix()


@pytest.mark.parametrize("object_id, limited_share", [("hammer", (0.5, 1.0)), ("screwdriver", (0.0, 0.5))])
def test_the_tilt_limit_allows_exactly_the_orientations_in_which_the_grip_holds(object_id, limited_share):
    obj = load_object(object_id)
    candidates, _ = handover_grasp_candidates(obj, FingerMounting.INWARD)
    force = grip_force_for_mass_n(obj.mass_kg)
    rng = np.random.default_rng(3)
    limited = 0
    for g in candidates[:40]:
        limit = carry_tilt_limit(g, obj.com_O_m, obj.mass_kg, force, MIN_CARRY_TORQUE_MARGIN)
        capped = dataclasses.replace(g, contact_patch_radius_m=min(g.contact_patch_radius_m, CARRY_PATCH_RADIUS_CAP_M))
        for _ in range(25):
            X_WG = np.eye(4)
            X_WG[:3, :3] = _random_rotation(rng)
            X_WO = X_WG @ np.linalg.inv(g.X_OG)
            holds = gravity_torque_margin(capped, X_WO, obj.com_O_m, obj.mass_kg, force) >= MIN_CARRY_TORQUE_MARGIN
            if limit is None:
                assert holds
            else:
                margin = gravity_torque_margin(capped, X_WO, obj.com_O_m, obj.mass_kg, force)
                if abs(margin - MIN_CARRY_TORQUE_MARGIN) > 1e-6:  # off the boundary
                    assert limit.allows(X_WG[:3, :3]) == holds
        limited += limit is not None
    # The hammer's grasps off its handle's centre of mass hold only in some tilts; the
    # light screwdriver's hold in most or all orientations.
    assert limited_share[0] <= limited / 40 <= limited_share[1]
