# The default simulated work cell: UR5e on a table, 2FG7 with inward fingertips,
# the object on the table in front of the robot, the paper's two D435i views.
name: default
time_step_s: 0.002
gripper_mounting: inward
object:
  id: bottle
  x_m: 0.45
  y_m: -0.15
  yaw_rad: 0.0
seed: 0
