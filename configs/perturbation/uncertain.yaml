# A realistic mix of per-seed uncertainty: links' masses off by ~10%, a payload of up to 0.5 kg,
# another of up to 1 kg picked up at perturbation.payload_step_time (its default), friction off by
# ~20% overall and ~20% per joint and coefficient, and encoder-like noise on the measured q and q̇
# (each seed its own, seeded).
defaults:
  - perturbation_schema
  - _self_

friction_scale_std: 0.2
payload_mass_max: 0.5
mass_scale_std: 0.1
friction_coefficient_std: 0.2
payload_step_mass_max: 1.0
sensor_noise_q: 1.0e-4     # rad
sensor_noise_qd: 1.0e-2    # rad/s
