# @package _global_
# Each seed its own arm, start and disturbance: the model-error mix of perturbation=uncertain (masses, payloads,
# one picked up during the run, friction, sensor noise) with each link's mass and inertia also off on its own
# (10%), a start off the path (0.01 rad per joint) and band-limited torque noise (2 N·m, 20 Hz); the drives
# and encoders ideal (plant=real_arm has those), the controllers' models left nominal.
defaults:
  - override /perturbation: uncertain

perturbation:
  link_mass_scale_std: 0.1          # each link's own scale, on top of the one shared by every link
  start_offset_std: 0.01            # rad: each seed starts off the path

disturbance:
  noise_std: 2.0                    # N·m per joint: band-limited torque noise
  noise_bandwidth: 20.0             # Hz
