# The real work cell: set the addresses of your robot, Compute Box and cameras.
name: hardware
gripper_mounting: inward
object:
  id: bottle
hardware:
  robot_ip: 192.168.1.102
  gripper_ip: 192.168.1.1
  connect_timeout_s: 3.0
cameras:
  - name: camera_top
    serial: ""
    X_WC:
      translation: [0.45, 0.0, 1.25]
      rotation: !Rpy { deg: [180.0, 0.0, 90.0] }
  - name: camera_side
    serial: ""
    X_WC:
      translation: [0.45, -0.95, 0.55]
      rotation: !Rpy { deg: [-110.0, 0.0, 0.0] }
