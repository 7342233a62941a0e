# The nominal plant: every seed the arm of the robot config, no sensor noise (perturbation.<key>=...
# sets one; perturbation=uncertain is a realistic mix).
defaults:
  - perturbation_schema
  - _self_

friction_scale_std: 0.0   # k1, k2 scaled by 1 + std * N(0, 1)
payload_mass_max: 0.0     # kg, U(0, max) at the end effector
mass_scale_std: 0.0       # every link's mass and inertia scaled by 1 + std * N(0, 1) (at least 0.1)
friction_coefficient_std: 0.0  # each joint's k1 and k2 scaled by their own 1 + std * N(0, 1) (at least 0)
payload_step_mass_max: 0.0     # kg, U(0, max) picked up at the end effector at payload_step_time
payload_step_time: 5.0         # s
sensor_noise_q: 0.0            # rad: std of seeded Gaussian noise on the measured q (the controller's view)
sensor_noise_qd: 0.0           # rad/s: on the measured q̇
