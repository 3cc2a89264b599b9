# A handover in simulation: the default work cell with a person across the table. The
# object lies beside the robot, more than 0.3 m from wherever the person holds a hand
# out (so the robot may pick it at full speed), and the person's hand is sampled from
# the receiver's seed.
name: handover
time_step_s: 0.002
gripper_mounting: auto  # per object, the finger mounting with the most grasps that pick it
object:
  id: hammer
  x_m: 0.15
  y_m: -0.45
  yaw_rad: 0.0
receiver:
  enabled: true
  side: ""
  grasp_type: ""
  seed: 0
seed: 0
