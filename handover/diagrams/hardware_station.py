"""The station against the real robot: the same exported ports as the simulated one.

UR5e through ur_rtde (servoJ in a 500 Hz loop of its own thread), the 2FG7 through the
OnRobot Compute Box's XML-RPC server, each RealSense D435i through pyrealsense2.
Each driver checks its device answers before anything is built, and fails within the
scenario's `hardware.connect_timeout_s` with a message naming the address.
"""

from __future__ import annotations

from pydrake.systems.framework import Diagram, DiagramBuilder

from handover.diagrams.scenario import Scenario
from handover.systems.hardware import (
    OnRobot2FG7Driver,
    RealSenseD435iCamera,
    RealSenseStream,
    TwoFG7Client,
    UrRtdeDriver,
    UrServoLoop,
)


def make_hardware_station(scenario: Scenario, clients) -> Diagram:
    hw = scenario.hardware
    builder = DiagramBuilder()
    loop = UrServoLoop(
        hw.robot_ip,
        rtde_factory=clients.rtde_factory,
        rate_hz=hw.servo_rate_hz,
        connect_timeout_s=hw.connect_timeout_s,
        rtde_port=hw.rtde_port,
        probe_connection=clients.probes(clients.rtde_factory),
    )
    arm = builder.AddNamedSystem("ur5e.driver", UrRtdeDriver(loop))
    builder.ExportInput(arm.GetInputPort("position"), "ur5e.position")
    builder.ExportOutput(arm.GetOutputPort("state_estimated"), "ur5e.state_estimated")
    builder.ExportOutput(arm.GetOutputPort("tcp_wrench_measured"), "ur5e.tcp_wrench_measured")

    client = TwoFG7Client(
        hw.gripper_ip,
        proxy_factory=clients.xmlrpc_proxy_factory,
        connect_timeout_s=hw.connect_timeout_s,
        port=hw.gripper_port,
        t_index=hw.gripper_tool_index,
        probe_connection=clients.probes(clients.xmlrpc_proxy_factory),
    )
    # Clamp like the simulated servo: "close" is the mounting's minimum width.
    gripper = builder.AddNamedSystem("gripper.driver", OnRobot2FG7Driver(client, clamp_width_to_range=True))
    builder.ExportInput(gripper.GetInputPort("position"), "gripper.position")
    builder.ExportInput(gripper.GetInputPort("force_limit"), "gripper.force_limit")
    builder.ExportOutput(gripper.GetOutputPort("state_measured"), "gripper.state_measured")

    for camera in scenario.cameras:
        stream = RealSenseStream(
            camera.serial or None,
            rs_module=clients.realsense_module,
            width=camera.width_px,
            height=camera.height_px,
            fps=int(camera.fps),
        )
        system = builder.AddNamedSystem(
            f"{camera.name}.driver",
            RealSenseD435iCamera(stream, camera.X_WC.GetDeterministicValue(), period_s=1.0 / camera.fps),
        )
        for port in ("color_image", "depth_image", "point_cloud"):
            builder.ExportOutput(system.GetOutputPort(port), f"{camera.name}.{port}")
    diagram = builder.Build()
    diagram.set_name(f"station_hardware[{scenario.name}]")
    return diagram


def stop_hardware_station(station: Diagram) -> None:
    """Stops every driver's thread (the arm first: servoStop, then stopScript)."""
    for system in station.GetSystems():
        stop = getattr(system, "Stop", None)
        if callable(stop):
            stop()
