"""The hardware station: built against fake clients it has the simulated station's ports;
with no robot at the address it fails fast, naming the address."""

import socket
import time

import numpy as np
import pytest

from handover.diagrams.hardware_station import stop_hardware_station
from handover.diagrams.scenario import load_scenario, scenario_path
from handover.diagrams.station import HardwareClients, MakeStation, exported_port_names, hardware_port_names
from handover.systems.hardware import HardwareConnectionError
from handover.systems.hardware.fakes import FakeComputeBox, FakeRs, FakeRtdeControl, FakeRtdeReceive


def _fake_clients():
    depth = np.full((480, 640), 900, dtype=np.uint16)
    color = np.zeros((480, 640, 3), dtype=np.uint8)
    rtde = (FakeRtdeControl(), FakeRtdeReceive())
    box = FakeComputeBox()
    return HardwareClients(rtde_factory=lambda ip: rtde, xmlrpc_proxy_factory=lambda url: box,
                           realsense_module=FakeRs(depth, color, device_serials=("",)))


def test_hardware_and_sim_stations_have_identical_port_names():
    scenario = load_scenario(scenario_path("hardware"))
    hardware = MakeStation(scenario, hardware=True, hardware_clients=_fake_clients())
    try:
        sim = MakeStation(scenario)
        hw_in, hw_out = exported_port_names(hardware)
        sim_in, sim_out = exported_port_names(sim)
        assert hw_in == sim_in
        assert hw_out == hardware_port_names(sim_out)
        # The hardware station evaluates its outputs from state, with fixed inputs.
        context = hardware.CreateDefaultContext()
        hardware.GetInputPort("ur5e.position").FixValue(context, scenario.initial_joint_positions_rad)
        hardware.GetInputPort("gripper.position").FixValue(context, [0.02])
        hardware.GetInputPort("gripper.force_limit").FixValue(context, [40.0])
        assert hardware.GetOutputPort("ur5e.state_estimated").Eval(context).shape == (12,)
    finally:
        stop_hardware_station(hardware)


def test_no_robot_at_the_address_fails_within_seconds_naming_it():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    scenario = load_scenario(scenario_path("hardware"))
    scenario.hardware.robot_ip = "127.0.0.1"
    scenario.hardware.rtde_port = port
    scenario.hardware.connect_timeout_s = 2.0
    # The real clients' connection check, with fake libraries behind it.
    clients = _fake_clients()
    clients.probe_connections = True
    start = time.monotonic()
    with pytest.raises(HardwareConnectionError, match=f"127.0.0.1:{port}"):
        MakeStation(scenario, hardware=True, hardware_clients=clients)
    assert time.monotonic() - start < 5.0
