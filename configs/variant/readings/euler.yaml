# @package _global_
# The plant integrated by semi-implicit Euler instead of RK4 (the paper gives no integrator).
sim:
  integrator: semi_implicit_euler
