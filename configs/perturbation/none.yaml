# The nominal plant: every seed the arm of the robot config, no sensor noise (perturbation.<key>=...
# sets one; perturbation=uncertain is a realistic mix).
defaults:
  - perturbation_schema
  - _self_

# Every amount off (build_plant's defaults):
#   friction_scale_std        k1, k2 scaled by 1 + std * N(0, 1)
#   payload_mass_max          kg, U(0, max) at the end effector
#   mass_scale_std            every link's mass and inertia scaled by 1 + std * N(0, 1) (at least 0.1)
#   friction_coefficient_std  each joint's k1 and k2 scaled by their own 1 + std * N(0, 1) (at least 0)
#   payload_step_mass_max     kg, U(0, max) picked up at the end effector at payload_step_time (s)
#   sensor_noise_q            rad: std of seeded Gaussian noise on the measured q (the controller's view)
#   sensor_noise_qd           rad/s: on the measured q̇
#   link_mass_scale_std       each link's own mass and inertia scaled by 1 + std * N(0, 1) (on mass_scale_std's)
#   start_offset_std          rad: each joint starts at q0 + std * N(0, 1) (a start off the path)
#   start_velocity_std        rad/s: each joint's starting velocity std * N(0, 1)
