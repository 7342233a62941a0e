# A figure-eight in the circle's tilted plane, crossing itself at the circle's start point.
defaults:
  - figure_eight_schema
  - _self_

path:
  _target_: neurosmc.trajectories.FigureEight
  center: [0.5494213562373095, 0.408, 0.8014213562373095]
  amplitude: 0.1               # m
  tilt: -0.7853981633974483
  angular_rate: 1.0
q0: ${robot.q0}                 # the arm's start configuration (its robot option's); it picks the IK branch
