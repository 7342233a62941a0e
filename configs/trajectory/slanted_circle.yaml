# Eq. (40): a circle of radius 0.2 m slanted by 45 degrees, one revolution every 2*pi seconds.
defaults:
  - slanted_circle_schema
  - _self_

path:
  _target_: neurosmc.trajectories.SlantedCircle
  center: [0.408, 0.408, 0.66]
  radius: 0.2
  tilt: -0.7853981633974483    # -pi/4
  angular_rate: 1.0
q0: ${robot.q0}                 # the arm's start configuration (its robot option's); it picks the IK branch
