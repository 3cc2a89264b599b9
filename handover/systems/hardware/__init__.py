"""Hardware drivers as Drake LeafSystems: UR5e (RTDE), OnRobot 2FG7, RealSense D435i.

Each driver is a plain-Python core that owns the device connection and a
background thread, plus a thin LeafSystem with the same port names as the
simulated station. Vendor packages (``ur_rtde``, ``pyrealsense2``) are
optional and imported only when a driver is built without an injected fake.
"""

from handover.systems.hardware.errors import HardwareConnectionError, HardwareFaultError
from handover.systems.hardware.onrobot_2fg7 import OnRobot2FG7Driver, TwoFG7Client
from handover.systems.hardware.realsense_d435i import (
    CameraIntrinsics,
    RealSenseD435iCamera,
    RealSenseStream,
    RgbdFrame,
    depth_to_points_C,
)
from handover.systems.hardware.ur_rtde_driver import UrRtdeDriver, UrServoLoop

__all__ = [
    "HardwareConnectionError",
    "HardwareFaultError",
    "UrServoLoop",
    "UrRtdeDriver",
    "TwoFG7Client",
    "OnRobot2FG7Driver",
    "RealSenseStream",
    "RealSenseD435iCamera",
    "CameraIntrinsics",
    "RgbdFrame",
    "depth_to_points_C",
]
