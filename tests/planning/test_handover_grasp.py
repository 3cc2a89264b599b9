"""Which finger mounting an object needs, and the carry's grip check."""

import numpy as np

from handover.objects import load_object
from handover.planning.handover_grasp import best_mounting, handover_grasp_candidates
from handover.planning.pick import carry_torque_margin, grip_force_for_mass_n
from handover.types import FingerMounting

X_TABLE = np.eye(4)
X_TABLE[:3, 3] = [0.15, -0.45, 0.0]


def test_auto_mounting_picks_the_fingers_that_fit_the_object():
    assert best_mounting("can", X_TABLE) == FingerMounting.OUTWARD  # Ø66 mm: wider than the inward 39 mm
    assert best_mounting("knife", X_TABLE) == FingerMounting.INWARD  # a 2 mm blade: narrower than the outward 35 mm


def test_the_carry_check_tightens_as_the_object_turns_away_from_the_table_pose():
    obj = load_object("hammer")
    candidates, _ = handover_grasp_candidates(obj, FingerMounting.INWARD)
    force = grip_force_for_mass_n(obj.mass_kg)
    com = np.asarray(obj.com_O_m)
    turned = X_TABLE.copy()
    turned[:3, :3] = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # rolled 90 deg about x
    still = [carry_torque_margin(g, X_TABLE, X_TABLE, com, obj.mass_kg, force) for g in candidates]
    rolling = [carry_torque_margin(g, X_TABLE, turned, com, obj.mass_kg, force) for g in candidates]
    # Checking the whole turn can only lower a margin, and does for some grasps.
    assert all(r <= s + 1e-9 for r, s in zip(rolling, still))
    assert any(r < s - 1e-6 for r, s in zip(rolling, still))
