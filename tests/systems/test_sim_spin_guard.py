"""The simulation's spin guard: a thin, light object spinning fast stays finite, and below
the guard's threshold the physics is untouched."""

import numpy as np
import pytest
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, DiscreteContactApproximation
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from handover.objects import load_object
from handover.paths import make_parser
from handover.systems.sim_spin_guard import SPIN_GUARD_THRESHOLD_RAD_S, SpinGuard, spin_brake_gain, spin_brake_torque


def test_the_brake_opposes_only_the_spin_beyond_the_threshold():
    assert np.all(spin_brake_torque([5.0, -3.0, 1.0], 0.1) == 0.0)
    w = np.array([30.0, 0.0, 40.0])  # 50 rad/s
    torque = spin_brake_torque(w, 0.1, threshold_rad_s=20.0)
    np.testing.assert_allclose(torque, -0.1 * 30.0 * w / 50.0)
    with pytest.raises(ValueError, match="must be positive"):
        spin_brake_gain(0.0, 0.002)


def _spinning_toothbrush(w_rad_s: float, guarded: bool, seconds: float = 1.0, time_step_s: float = 0.002) -> list[float]:
    """A toothbrush in free space (no gravity, no contact) set spinning off its long axis,
    stepped as the station steps it; its spin rate every 0.1 s."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=time_step_s)
    plant.set_discrete_contact_approximation(DiscreteContactApproximation.kSap)
    obj = load_object("toothbrush")
    make_parser(plant).AddModels(str(obj.sdf_path))
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    plant.Finalize()
    body = plant.GetBodyByName("toothbrush_body")
    if guarded:
        M = body.default_spatial_inertia()
        smallest = float(np.min(M.Shift(M.get_com()).CalcRotationalInertia().CalcPrincipalMomentsOfInertia()))
        guard = builder.AddSystem(SpinGuard(int(body.index()), M.get_com(), spin_brake_gain(smallest, time_step_s)))
        builder.Connect(plant.get_body_spatial_velocities_output_port(), guard.get_input_port())
        builder.Connect(guard.get_output_port(), plant.get_applied_spatial_force_input_port())
    simulator = Simulator(builder.Build())
    plant_context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    axis = np.array([1.0, 0.3, 0.2]) / np.linalg.norm([1.0, 0.3, 0.2])
    plant.SetFreeBodySpatialVelocity(context=plant_context, body=body, V_JpJc=SpatialVelocity(w_rad_s * axis, np.zeros(3)))
    rates = []
    for t in np.arange(0.1, seconds + 1e-9, 0.1):
        simulator.AdvanceTo(t)
        rates.append(float(np.linalg.norm(plant.EvalBodySpatialVelocityInWorld(plant_context, body).rotational())))
    return rates


def test_a_toothbrush_spinning_at_60_rad_s_is_braked_to_the_threshold_and_stays_finite():
    rates = _spinning_toothbrush(60.0, guarded=True, seconds=2.0)
    assert np.all(np.isfinite(rates))
    assert rates[-1] == pytest.approx(SPIN_GUARD_THRESHOLD_RAD_S, abs=2.0)


def test_below_the_threshold_the_guard_changes_nothing():
    np.testing.assert_allclose(_spinning_toothbrush(8.0, guarded=True), _spinning_toothbrush(8.0, guarded=False), rtol=1e-12)
