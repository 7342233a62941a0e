# The ideal sensor: the controller reads q and q̇ exactly (with perturbation.sensor_noise_q/qd's
# Gaussian noise when set); sensor.<key>=... sets an encoder's stage.
defaults:
  - sensor_schema
  - _self_

# Every stage off (neurosmc.simulation.encoder.Encoder's defaults), in the order they act:
#   bias_std               rad per joint: each seed's constant bias, bias_std * N(0, 1) from its own stream
#   counts_per_revolution  per joint: angles quantised to 2π / counts
#   velocity               exact (q̇) | differenced: (q_k − q_k−1) / dt of the measured angles
#   velocity_cutoff        Hz per joint: a first-order low-pass of the differenced velocity
#   delay                  whole control samples from measuring to the controller seeing it
