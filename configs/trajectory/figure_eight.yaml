# A figure-eight in the circle's tilted plane, crossing itself at the circle's start point.
defaults:
  - figure_eight_schema
  - _self_

path:
  _target_: neurosmc.trajectories.FigureEight
  # center (the circle's start point), amplitude (m), tilt (rad), angular_rate (rad/s): FigureEight's defaults
q0: ${robot.q0}                 # the arm's start configuration (its robot option's); it picks the IK branch
