"""Tests of the hardware drivers against fake clients (no hardware, no network).

The fakes expose the vendor method names (ur_rtde's RTDEControlInterface /
RTDEReceiveInterface, the Compute Box XML-RPC methods, pyrealsense2's
pipeline/config/align/stream/format). The only sockets opened go to
127.0.0.1. Every test joins the threads it starts.
"""

from __future__ import annotations

import importlib.util
import socket
import threading
import time
import xmlrpc.server

import numpy as np
import pytest

from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import Simulator
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from handover.systems.hardware import (
    HardwareConnectionError,
    HardwareFaultError,
    OnRobot2FG7Driver,
    RealSenseD435iCamera,
    RealSenseStream,
    TwoFG7Client,
    UrRtdeDriver,
    UrServoLoop,
    depth_to_points_C,
)

from handover.systems.hardware.fakes import (  # noqa: E402
    Q0,
    FakeComputeBox,
    FakeRs,
    FakeRtdeControl,
    FakeRtdeControlPlain,
    FakeRtdeReceive,
)


# ---------------------------------------------------------------- helpers ---


def free_local_port() -> int:
    """A TCP port on 127.0.0.1 with nothing listening (bind, read, close)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(autouse=True)
def no_thread_left_behind():
    before = set(threading.enumerate())
    yield
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline:
        extra = [t for t in threading.enumerate() if t not in before and t.is_alive()]
        if not extra:
            return
        time.sleep(0.01)
    pytest.fail(f"threads left running: {extra}")


# ------------------------------------------------------------- UR fakes ---


def make_loop(rtde_c=None, **kwargs):
    rtde_c = rtde_c if rtde_c is not None else FakeRtdeControl()
    rtde_r = FakeRtdeReceive()
    kwargs.setdefault("probe_connection", False)
    loop = UrServoLoop("127.0.0.1", rtde_factory=lambda ip: (rtde_c, rtde_r), **kwargs)
    return loop, rtde_c, rtde_r


# ------------------------------------------------------------- UR tests ---


def test_ur_loop_rate_and_initial_target_is_measured_position():
    loop, rtde_c, _ = make_loop()
    loop.start()
    time.sleep(0.3)
    loop.stop()
    n = len(rtde_c.servo_calls)
    # 500 Hz for 0.3 s = 150 cycles; generous bounds for a loaded machine.
    assert 60 <= n <= 200, n
    # No target set: it holds the measured position, never jumps.
    for _, q, args in rtde_c.servo_calls:
        np.testing.assert_allclose(q, Q0)
        assert args == (0.0, 0.0, pytest.approx(0.002), 0.1, 300.0)
    assert rtde_c.calls[-2:] == ["servoStop", "stopScript"]
    assert loop.error is None
    loop.raise_if_failed()


def test_ur_loop_limits_joint_speed_and_reaches_target():
    loop, rtde_c, _ = make_loop(max_joint_speed_rad_s=2.0)
    target = Q0 + np.array([0.3, -0.2, 0.0, 0.0, 0.0, 0.05])
    with loop:
        loop.set_target(target)
        time.sleep(0.35)  # 0.3 rad at 2 rad/s needs 0.15 s
    qs = np.array([Q0] + [q for _, q, _ in rtde_c.servo_calls])
    steps = np.abs(np.diff(qs, axis=0))
    assert steps.max() <= 2.0 * 0.002 + 1e-12
    assert steps.max() > 0.0039  # it did move at the limit
    np.testing.assert_allclose(qs[-1], target, atol=1e-12)


def test_ur_loop_sleep_pacing_without_init_period():
    loop, rtde_c, _ = make_loop(rtde_c=FakeRtdeControlPlain(), rate_hz=200.0)
    loop.start()
    time.sleep(0.25)
    loop.stop()
    n = len(rtde_c.inner.servo_calls)
    assert 20 <= n <= 70, n  # 200 Hz for 0.25 s = 50
    assert rtde_c.inner.calls[-2:] == ["servoStop", "stopScript"]


def test_ur_loop_stale_target_stops_robot_and_raises():
    loop, rtde_c, _ = make_loop(stale_target_timeout_s=0.05)
    loop.start()
    loop.set_target(Q0)
    time.sleep(0.3)
    assert not loop.running
    assert rtde_c.calls[-2:] == ["servoStop", "stopScript"]
    with pytest.raises(HardwareFaultError, match="no new target"):
        loop.raise_if_failed()
    loop.stop()
    # servoStop/stopScript happen once, not again on stop().
    assert rtde_c.calls.count("stopScript") == 1


def test_ur_loop_servoj_exception_stops_robot_and_surfaces_in_drake():
    rtde_c = FakeRtdeControl(fail_after=5)
    loop, _, _ = make_loop(rtde_c=rtde_c)
    driver = UrRtdeDriver(loop, period_s=0.008)
    context = driver.CreateDefaultContext()
    driver.get_input_port(0).FixValue(context, Q0)
    driver.ExecuteForcedEvents(context)  # starts the loop
    deadline = time.monotonic() + 2.0
    while loop.running and time.monotonic() < deadline:
        time.sleep(0.01)
    assert not loop.running
    assert rtde_c.calls[-2:] == ["servoStop", "stopScript"]
    with pytest.raises(HardwareFaultError, match="control script is not running"):
        driver.ExecuteForcedEvents(context)
    driver.Stop()


def test_ur_driver_in_simulator_sends_input_and_reports_state():
    loop, rtde_c, rtde_r = make_loop()
    driver = UrRtdeDriver(loop, period_s=0.008)
    assert driver.get_input_port(0).get_name() == "position"
    assert driver.get_output_port(0).get_name() == "state_estimated"
    assert driver.get_output_port(0).size() == 12
    context = driver.CreateDefaultContext()
    # Before any event the output is the state measured at construction.
    np.testing.assert_allclose(driver.get_output_port(0).Eval(context), np.concatenate([Q0, [0.01] * 6]))
    target = Q0 + 0.01
    driver.GetInputPort("position").FixValue(context, target)
    simulator = Simulator(driver, context)
    simulator.set_target_realtime_rate(1.0)  # the robot lives in real time
    rtde_r.q = Q0 + 0.005  # the fake robot "moved"
    simulator.AdvanceTo(0.1)
    driver.Stop()
    assert not loop.running
    np.testing.assert_allclose(rtde_c.servo_calls[-1][1], target)
    state = driver.GetOutputPort("state_estimated").Eval(context)
    np.testing.assert_allclose(state[:6], Q0 + 0.005)
    np.testing.assert_allclose(state[6:], 0.01)
    assert rtde_c.calls[-2:] == ["servoStop", "stopScript"]
    with pytest.raises(HardwareFaultError, match="stopped"):
        driver.ExecuteForcedEvents(context)


def test_ur_driver_context_manager_stops_loop():
    loop, rtde_c, _ = make_loop()
    with UrRtdeDriver(loop) as driver:
        assert loop.running
        context = driver.CreateDefaultContext()
        driver.get_input_port(0).FixValue(context, Q0)
        driver.ExecuteForcedEvents(context)
    assert not loop.running
    assert rtde_c.calls[-2:] == ["servoStop", "stopScript"]


def test_ur_set_target_validates():
    loop, _, _ = make_loop()
    with pytest.raises(ValueError, match="6 joint positions"):
        loop.set_target([0.0] * 5)
    with pytest.raises(ValueError, match="finite"):
        loop.set_target([np.nan] * 6)
    loop.stop()


def test_ur_nothing_listening_fails_fast_naming_address():
    port = free_local_port()
    factory_calls = []
    t0 = time.monotonic()
    with pytest.raises(HardwareConnectionError, match=f"127.0.0.1:{port}") as info:
        UrServoLoop(
            "127.0.0.1",
            rtde_factory=lambda ip: factory_calls.append(ip),
            rtde_port=port,
            connect_timeout_s=2.0,
        )
    assert time.monotonic() - t0 < 3.0
    assert "UR robot" in str(info.value)
    assert factory_calls == []  # no RTDE interface was attempted


def test_ur_probe_passes_when_something_listens():
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        loop, _, _ = make_loop(probe_connection=True, rtde_port=server.getsockname()[1], connect_timeout_s=1.0)
        loop.stop()


@pytest.mark.skipif(importlib.util.find_spec("rtde_control") is not None, reason="ur_rtde is installed")
def test_ur_missing_package_says_how_to_install():
    with pytest.raises(ImportError, match="pip install ur_rtde"):
        UrServoLoop("127.0.0.1", rtde_port=free_local_port())


# --------------------------------------------------------- gripper fakes ---


def make_client(box=None, **kwargs):
    box = box if box is not None else FakeComputeBox()
    urls = []

    def factory(url):
        urls.append(url)
        return box

    kwargs.setdefault("probe_connection", False)
    client = TwoFG7Client("127.0.0.1", proxy_factory=factory, **kwargs)
    assert urls == ["http://127.0.0.1:41414/"]
    return client, box


# --------------------------------------------------------- gripper tests ---


def test_gripper_client_units_and_force_clamp():
    client, box = make_client()
    assert client.get_external_width_m() == pytest.approx(0.020)
    assert (client.min_external_width_m, client.max_external_width_m) == (pytest.approx(0.001), pytest.approx(0.038))
    client.grip_external(0.0125, 40.0, 60)
    assert box.grips[-1] == (0, pytest.approx(12.5), 40, 60)
    with pytest.warns(UserWarning, match="200 N is outside.*using 140 N"):
        client.grip_external(0.010, 200.0)
    assert box.grips[-1][2] == 140
    with pytest.warns(UserWarning, match="using 20 N"):
        client.grip_external(0.010, 5.0)
    assert box.grips[-1][2] == 20
    assert client.grip_detected() is False and client.is_busy() is False


def test_gripper_client_refuses_width_outside_range_and_bad_speed():
    client, box = make_client()
    with pytest.raises(ValueError, match=r"0\.0500 m \(50\.0 mm\) is outside the external range \[1\.0, 38\.0\] mm"):
        client.grip_external(0.050, 40.0)
    with pytest.raises(ValueError, match="outside the external range"):
        client.grip_external(0.0, 40.0)
    with pytest.raises(ValueError, match="speed 5 %"):
        client.grip_external(0.010, 40.0, 5)
    assert box.grips == []


def test_gripper_driver_sends_changed_commands_only():
    client, box = make_client()
    driver = OnRobot2FG7Driver(client, period_s=0.02, poll_rate_hz=200.0)
    names_in = [driver.get_input_port(i).get_name() for i in range(driver.num_input_ports())]
    names_out = [driver.get_output_port(i).get_name() for i in range(driver.num_output_ports())]
    assert names_in == ["position", "force_limit"] and names_out == ["state_measured", "grip_detected"]
    context = driver.CreateDefaultContext()
    np.testing.assert_allclose(driver.GetOutputPort("state_measured").Eval(context), [0.020, 0.0])
    driver.GetInputPort("position").FixValue(context, [0.030])
    driver.GetInputPort("force_limit").FixValue(context, [50.0])

    def settle(predicate):
        deadline = time.monotonic() + 2.0
        while not predicate() and time.monotonic() < deadline:
            driver.ExecuteForcedEvents(context)
            time.sleep(0.01)
        driver.ExecuteForcedEvents(context)
        return predicate()

    try:
        assert settle(lambda: driver.GetOutputPort("state_measured").Eval(context)[0] == pytest.approx(0.030))
        assert box.grips == [(0, pytest.approx(30.0), 50, 50)]
        # Changes within the deadband (0.5 mm, 1 N) are not sent ...
        driver.GetInputPort("position").FixValue(context, [0.0302])
        driver.GetInputPort("force_limit").FixValue(context, [50.5])
        time.sleep(0.05)
        driver.ExecuteForcedEvents(context)
        time.sleep(0.05)
        assert len(box.grips) == 1
        # ... a larger one is, and the grip flag comes through.
        box.detected = True
        driver.GetInputPort("position").FixValue(context, [0.010])
        assert settle(lambda: driver.GetOutputPort("grip_detected").Eval(context)[0] == 1.0
                      and driver.GetOutputPort("state_measured").Eval(context)[0] == pytest.approx(0.010))
        assert box.grips[-1] == (0, pytest.approx(10.0), 50, 50)
    finally:
        driver.Stop()
    assert not driver.worker.running


def test_gripper_driver_out_of_range_command_surfaces_in_drake():
    client, box = make_client()
    driver = OnRobot2FG7Driver(client)
    context = driver.CreateDefaultContext()
    driver.GetInputPort("position").FixValue(context, [0.0])
    driver.GetInputPort("force_limit").FixValue(context, [40.0])
    try:
        driver.ExecuteForcedEvents(context)
        deadline = time.monotonic() + 2.0
        while driver.worker.running and time.monotonic() < deadline:
            time.sleep(0.01)
        with pytest.raises(HardwareFaultError, match="outside the external range"):
            driver.ExecuteForcedEvents(context)
    finally:
        driver.Stop()
    assert box.grips == []


def test_gripper_driver_clamp_width_option_in_simulator():
    client, box = make_client()
    driver = OnRobot2FG7Driver(client, clamp_width_to_range=True)
    context = driver.CreateDefaultContext()
    driver.GetInputPort("position").FixValue(context, [0.0])
    driver.GetInputPort("force_limit").FixValue(context, [40.0])
    simulator = Simulator(driver, context)
    simulator.set_target_realtime_rate(1.0)
    try:
        simulator.AdvanceTo(0.15)
    finally:
        driver.Stop()
    assert box.grips[0] == (0, pytest.approx(1.0), 40, 50)
    assert driver.GetOutputPort("state_measured").Eval(context)[0] == pytest.approx(0.001)


def test_gripper_nothing_listening_fails_fast_naming_address():
    port = free_local_port()
    t0 = time.monotonic()
    with pytest.raises(HardwareConnectionError, match=f"no OnRobot Compute Box answers at 127.0.0.1:{port}"):
        TwoFG7Client("127.0.0.1", port=port, connect_timeout_s=2.0)
    assert time.monotonic() - t0 < 3.0


def test_gripper_silent_server_times_out_instead_of_hanging():
    # Accepts TCP (the backlog does) but never answers an HTTP request.
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        port = server.getsockname()[1]
        t0 = time.monotonic()
        with pytest.raises(HardwareConnectionError, match=f"127.0.0.1:{port}.*twofg_get_min_external_width"):
            TwoFG7Client("127.0.0.1", port=port, connect_timeout_s=1.0, rpc_timeout_s=0.3)
        assert time.monotonic() - t0 < 2.0


def test_gripper_real_xmlrpc_transport_against_local_server():
    box = FakeComputeBox()
    server = xmlrpc.server.SimpleXMLRPCServer(("127.0.0.1", 0), logRequests=False, allow_none=True)
    server.register_instance(box)
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05})
    thread.start()
    try:
        client = TwoFG7Client("127.0.0.1", port=server.server_address[1], rpc_timeout_s=1.0)
        assert client.get_external_width_m() == pytest.approx(0.020)
        client.grip_external(0.015, 30.0, 40)
        assert box.grips == [(0, pytest.approx(15.0), 30, 40)]
    finally:
        server.shutdown()
        server.server_close()
        thread.join()


# ---------------------------------------------------------- camera fakes ---


def wall_scene(h=480, w=640, z_mm=1000):
    depth = np.full((h, w), z_mm, dtype=np.uint16)
    depth[0, 0] = 0  # one pixel without depth
    color = np.zeros((h, w, 3), dtype=np.uint8)
    color[..., 0] = 200
    color[..., 2] = np.arange(w, dtype=np.uint8)[None, :]
    return depth, color


# ---------------------------------------------------------- camera tests ---


def test_depth_to_points_flat_wall_and_invalid_pixels():
    depth = np.ones((3, 4), dtype=np.float32)
    depth[0, 1] = 0.0
    depth[2, 3] = np.inf
    depth[1, 2] = np.nan
    p = depth_to_points_C(depth, fx=2.0, fy=4.0, cx=1.0, cy=1.0)
    assert p.shape == (3, 12)
    valid = np.all(np.isfinite(p), axis=0)
    assert valid.sum() == 9
    np.testing.assert_allclose(p[2, valid], 1.0)
    # Pixel (u=3, v=0): x = (3-1)/2 = 1 (right), y = (0-1)/4 = -0.25 (up).
    np.testing.assert_allclose(p[:, 0 * 4 + 3], [1.0, -0.25, 1.0])
    np.testing.assert_allclose(p[:, 2 * 4 + 0], [-0.5, 0.25, 1.0])
    assert np.all(p[:, 1] == np.inf) and np.all(p[:, 11] == np.inf)
    assert np.all(np.isnan(p[:, 6]))
    # Depth scales the ray.
    np.testing.assert_allclose(depth_to_points_C(np.full((1, 1), 2.0), 1.0, 1.0, 0.0, 0.0)[:, 0], [0.0, 0.0, 2.0])


def test_realsense_stream_configures_pipeline_and_converts_depth():
    depth_raw, color = wall_scene()
    rs = FakeRs(depth_raw, color)
    with RealSenseStream("123", rs_module=rs, start_timeout_s=1.0) as stream:
        frame = stream.latest()
        assert rs.enabled == [("color", 640, 480, "rgb8", 30), ("depth", 640, 480, "z16", 30)]
        assert rs.aligned_to == "color"
        assert stream.intrinsics.fx == 500.0 and stream.intrinsics.width == 640
        assert frame.color.shape == (480, 640, 3) and frame.color.dtype == np.uint8
        assert frame.depth_m.dtype == np.float32
        assert frame.depth_m[10, 10] == pytest.approx(1.0)
        assert frame.depth_m[0, 0] == np.inf
    assert rs.pipelines[0].stopped


def test_realsense_missing_device_or_frames_fails_naming_serial():
    depth_raw, color = wall_scene()
    with pytest.raises(HardwareConnectionError, match="serial 999.*No device connected"):
        RealSenseStream("999", rs_module=FakeRs(depth_raw, color), start_timeout_s=0.5)
    rs = FakeRs(depth_raw, color, deliver=False)
    t0 = time.monotonic()
    with pytest.raises(HardwareConnectionError, match=r"no frames from RealSense D435i \(serial 123\) within 0.5 s"):
        RealSenseStream("123", rs_module=rs, start_timeout_s=0.5)
    assert time.monotonic() - t0 < 2.0
    assert rs.pipelines[0].stopped


@pytest.mark.skipif(importlib.util.find_spec("pyrealsense2") is not None, reason="pyrealsense2 is installed")
def test_realsense_missing_package_says_how_to_install():
    with pytest.raises(ImportError, match="pip install pyrealsense2"):
        RealSenseStream()


def test_camera_system_outputs_images_and_world_point_cloud():
    depth_raw, color = wall_scene()
    stream = RealSenseStream("123", rs_module=FakeRs(depth_raw, color), start_timeout_s=1.0)
    X_WC = RigidTransform(RollPitchYaw(0.3, -0.2, 1.0), [0.5, -0.1, 1.2])
    camera = RealSenseD435iCamera(stream, X_WC)
    try:
        names = [camera.get_output_port(i).get_name() for i in range(camera.num_output_ports())]
        assert names == ["color_image", "depth_image", "point_cloud"]
        context = camera.CreateDefaultContext()
        simulator = Simulator(camera, context)
        simulator.AdvanceTo(0.05)  # initialization + periodic events

        rgba = camera.GetOutputPort("color_image").Eval(context)
        assert isinstance(rgba, ImageRgba8U) and (rgba.width(), rgba.height()) == (640, 480)
        np.testing.assert_array_equal(rgba.data[..., :3], color)
        assert np.all(rgba.data[..., 3] == 255)

        depth = camera.GetOutputPort("depth_image").Eval(context)
        assert isinstance(depth, ImageDepth32F)
        assert depth.data[5, 5, 0] == pytest.approx(1.0) and depth.data[0, 0, 0] == np.inf

        cloud = camera.GetOutputPort("point_cloud").Eval(context)
        assert cloud.size() == 640 * 480 and cloud.has_rgbs()
        xyz_W = cloud.xyzs()
        valid = np.all(np.isfinite(xyz_W), axis=0)
        assert valid.sum() == 640 * 480 - 1 and np.all(xyz_W[:, 0] == np.inf)
        # Back in the camera frame the wall is flat at z = 1 m.
        p_C = X_WC.inverse().multiply(xyz_W[:, valid])
        np.testing.assert_allclose(p_C[2], 1.0, atol=1e-6)
        # The optical centre's pixel lies on the camera's +z axis in W.
        centre = 239 * 640 + 319
        np.testing.assert_allclose(
            xyz_W[:, centre], X_WC.multiply([-0.5 / 500.0, -0.5 / 500.0, 1.0]), atol=1e-6
        )
        np.testing.assert_array_equal(cloud.rgbs()[:, centre], color[239, 319])
    finally:
        camera.Stop()


def test_camera_forced_event_with_identity_pose():
    depth_raw, color = wall_scene(h=4, w=6, z_mm=1000)
    stream = RealSenseStream(None, rs_module=FakeRs(depth_raw, color), width=6, height=4, start_timeout_s=1.0)
    camera = RealSenseD435iCamera(stream)
    try:
        context = camera.CreateDefaultContext()
        # Before any event: nothing seen, everything too far.
        assert np.all(camera.GetOutputPort("depth_image").Eval(context).data == np.inf)
        camera.ExecuteForcedEvents(context)
        xyz = camera.GetOutputPort("point_cloud").Eval(context).xyzs()
        np.testing.assert_allclose(xyz[2, 1:], 1.0)
    finally:
        camera.Stop()
