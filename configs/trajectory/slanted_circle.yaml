# Eq. (40): a circle of radius 0.2 m slanted by 45 degrees, one revolution every 2*pi seconds.
defaults:
  - slanted_circle_schema
  - _self_

path:
  _target_: neurosmc.trajectories.SlantedCircle
  # center, radius (m), tilt (rad), angular_rate (rad/s): SlantedCircle's defaults, eq. (40)
q0: ${robot.q0}                 # the arm's start configuration (its robot option's); it picks the IK branch
