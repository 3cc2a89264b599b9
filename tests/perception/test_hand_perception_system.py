import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

import handover.systems.hand_perception_system as hps
from handover.diagrams.scenario import default_cameras
from handover.systems.hand_perception_system import HandPerceptionSystem
from handover.types import HandObservation


def _images(view):
    h, w = view.depth_m.shape
    color = ImageRgba8U(w, h)
    color.mutable_data[:] = view.color_rgba
    depth = ImageDepth32F(w, h)
    depth.mutable_data[:] = view.depth_m[..., None]
    return color, depth


def _fixed(system, views, request):
    context = system.CreateDefaultContext()
    for cam, view in zip(default_cameras(), views):
        color, depth = _images(view)
        system.GetInputPort(f"{cam.name}.color_image").FixValue(context, AbstractValue.Make(color))
        system.GetInputPort(f"{cam.name}.depth_image").FixValue(context, AbstractValue.Make(depth))
    system.GetInputPort("request").FixValue(context, [request])
    return context


def test_ports_and_forced_event(rendered_hands, monkeypatch):
    rh, views = rendered_hands[1]
    calls = []
    real = hps.perceive_hand
    monkeypatch.setattr(hps, "perceive_hand", lambda v, c: calls.append(1) or real(v, c))
    system = HandPerceptionSystem(default_cameras())
    names = {system.get_input_port(i).get_name() for i in range(system.num_input_ports())}
    assert names == {"camera_top.color_image", "camera_top.depth_image", "camera_side.color_image",
                     "camera_side.depth_image", "request"}
    context = _fixed(system, views, 1.0)
    out = system.GetOutputPort("hand_observation")
    assert not out.Eval(context).found  # nothing before the first event
    system.ExecuteForcedEvents(context)
    obs = out.Eval(context)
    assert isinstance(obs, HandObservation) and obs.found and obs.side == rh.side
    out.Eval(context)
    system.ExecuteForcedEvents(context)  # same request number: no refit
    assert len(calls) == 1
    system.GetInputPort("request").FixValue(context, [2.0])
    system.ExecuteForcedEvents(context)
    assert len(calls) == 2


def test_periodic_event_in_a_simulator(empty_table_views):
    system = HandPerceptionSystem(default_cameras(), period_s=0.05)
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    fixed = _fixed(system, empty_table_views, 7.0)
    context.SetTimeStateAndParametersFrom(fixed)
    for cam, view in zip(default_cameras(), empty_table_views):
        color, depth = _images(view)
        system.GetInputPort(f"{cam.name}.color_image").FixValue(context, AbstractValue.Make(color))
        system.GetInputPort(f"{cam.name}.depth_image").FixValue(context, AbstractValue.Make(depth))
    system.GetInputPort("request").FixValue(context, [7.0])
    simulator.AdvanceTo(0.12)
    obs = system.GetOutputPort("hand_observation").Eval(context)
    assert not obs.found and obs.reason.startswith("no hand in view")


def test_corrupt_images_are_reported_not_raised(empty_table_views):
    import dataclasses

    bad = [dataclasses.replace(v) for v in empty_table_views]
    system = HandPerceptionSystem(default_cameras())
    context = _fixed(system, bad, 1.0)
    h, w = bad[0].depth_m.shape
    nan_depth = ImageDepth32F(w, h)
    nan_depth.mutable_data[:] = np.nan
    system.GetInputPort("camera_top.depth_image").FixValue(context, AbstractValue.Make(nan_depth))
    system.ExecuteForcedEvents(context)
    obs = system.GetOutputPort("hand_observation").Eval(context)
    assert not obs.found and "all NaN" in obs.reason
