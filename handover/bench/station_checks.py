"""Measurements of the foundation: kinematics against the DH table, joint tracking,
camera depth against the true surface. The tests assert on these figures and
`python -m handover.bench.station_checks [--json]` prints them."""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from handover.diagrams.scenario import Scenario, load_scenario, scenario_path
from handover.diagrams.station import MakeStation, hold_station_still, object_pose_on_table
from handover.modelgen import ur5e
from handover.paths import make_parser, models_dir


def dh_agreement(num_configurations: int = 100, seed: int = 7) -> dict:
    """Largest difference between the URDF's tool0 and Universal Robots' DH table."""
    plant = MultibodyPlant(0.0)
    instance = make_parser(plant).AddModels(str(models_dir() / "ur5e" / "ur5e.urdf"))[0]
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link", instance))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(seed)
    base, tool0 = plant.GetFrameByName("base_link", instance), plant.GetFrameByName("tool0", instance)
    worst_p, worst_R = 0.0, 0.0
    for _ in range(num_configurations):
        q = rng.uniform(-2 * np.pi, 2 * np.pi, 6)
        q[2] = rng.uniform(-np.pi, np.pi)
        plant.SetPositions(context, instance, q)
        X = plant.CalcRelativeTransform(context, base, tool0).GetAsMatrix4()
        X_dh = ur5e.dh_forward_kinematics(q)
        worst_p = max(worst_p, float(np.max(np.abs(X[:3, 3] - X_dh[:3, 3]))))
        worst_R = max(worst_R, float(np.max(np.abs(X[:3, :3] - X_dh[:3, :3]))))
    return {"configurations": num_configurations, "max_position_error_m": worst_p, "max_rotation_error": worst_R}


def joint_tracking(scenario: Scenario, duration_s: float = 2.0) -> dict:
    """A smooth joint-space move over `duration_s`: the worst tracking error."""
    builder = DiagramBuilder()
    station = builder.AddSystem(MakeStation(scenario))
    q0 = np.asarray(scenario.initial_joint_positions_rad)
    q1 = q0 + np.array([0.5, -0.3, 0.4, 0.6, -0.5, 0.8])
    trajectory = PiecewisePolynomial.CubicShapePreserving([0.0, duration_s], np.column_stack([q0, q1]), True)
    builder.Connect(builder.AddSystem(TrajectorySource(trajectory)).get_output_port(), station.GetInputPort("ur5e.position"))
    builder.Connect(builder.AddSystem(ConstantVectorSource([0.039])).get_output_port(), station.GetInputPort("gripper.position"))
    builder.Connect(builder.AddSystem(ConstantVectorSource([40.0])).get_output_port(), station.GetInputPort("gripper.force_limit"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    station_context = station.GetMyContextFromRoot(context)
    simulator.Initialize()
    worst = 0.0
    t0 = time.perf_counter()
    for t in np.linspace(0.0, duration_s, 41):
        simulator.AdvanceTo(t)
        q = station.GetOutputPort("ur5e.state_estimated").Eval(station_context)[:6]
        worst = max(worst, float(np.max(np.abs(q - trajectory.value(t).ravel()))))
    return {"duration_s": duration_s, "max_tracking_error_rad": worst, "wall_s": time.perf_counter() - t0}


def camera_depth(scenario: Scenario) -> dict:
    """Per camera: how far the points it sees on the object lie from the object's surface."""
    from handover.objects import load_object

    station = MakeStation(scenario)
    context = station.CreateDefaultContext()
    hold_station_still(station, context, scenario)
    obj = load_object(scenario.object.id)
    X_OW = object_pose_on_table(scenario).inverse().GetAsMatrix4()
    out = {}
    for camera in scenario.cameras:
        cloud = station.GetOutputPort(f"{camera.name}.point_cloud").Eval(context)
        xyz = cloud.xyzs().T
        xyz = xyz[np.all(np.isfinite(xyz), axis=1)]
        p_O = xyz @ X_OW[:3, :3].T + X_OW[:3, 3]
        near = (np.abs(obj.signed_distance(p_O)) < 0.03) & (p_O[:, 2] > 0.005)  # the object, not the table
        errors = np.abs(obj.signed_distance(p_O[near]))
        out[camera.name] = {
            "object_points": int(near.sum()),
            "median_error_m": float(np.median(errors)) if len(errors) else float("nan"),
            "p95_error_m": float(np.percentile(errors, 95)) if len(errors) else float("nan"),
        }
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    scenario = load_scenario(scenario_path("default"))
    figures = {"dh": dh_agreement(), "tracking": joint_tracking(scenario), "cameras": camera_depth(scenario)}
    if args.json:
        print(json.dumps(figures))
    else:
        d, t = figures["dh"], figures["tracking"]
        print(f"tool0 vs DH table over {d['configurations']} configurations: {d['max_position_error_m']:.2e} m, "
              f"rotation entries {d['max_rotation_error']:.2e}")
        print(f"joint tracking over a {t['duration_s']:.0f} s move: {t['max_tracking_error_rad'] * 1000:.2f} mrad worst "
              f"({t['wall_s']:.2f} s wall)")
        for name, c in figures["cameras"].items():
            print(f"{name}: {c['object_points']} object points, depth error median {c['median_error_m'] * 1000:.2f} mm, "
                  f"95th percentile {c['p95_error_m'] * 1000:.2f} mm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
