# @package _global_
# The paper's plant: the URDF's arm as modelled, an ideal torque source, ideal sensors, no disturbance,
# every seed the same arm from the path's start (what the run's defaults already are: nothing to set).
