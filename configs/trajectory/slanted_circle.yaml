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
q0: [0.6378, 0.8260, -1.2445]  # the paper's initial joint angles; they also pick the IK elbow branch
