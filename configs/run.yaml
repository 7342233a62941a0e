# One configuration over sim.num_seeds seeds: python experiments/run.py controller=smc sim.num_seeds=8
defaults:
  - run_schema
  - robot: three_link_rods
  - trajectory: slanted_circle
  - controller: nsmc
  - network: rbf_like
  - learning: momentum
  - sim: default
  - logger: tensorboard
  - _self_
  - experiment: null        # experiment=<name>: a file of configs/experiment/ that only overrides

seed: 0                     # seeds seed .. seed + num_seeds - 1
perturbation:               # per-seed plant perturbations, off by default
  friction_scale_std: 0.0   # k1, k2 scaled by 1 + std * N(0, 1)
  payload_mass_max: 0.0     # kg, U(0, max) at the end effector
  mass_scale_std: 0.0       # every link's mass and inertia scaled by 1 + std * N(0, 1) (at least 0.1)
  friction_coefficient_std: 0.0  # each joint's k1 and k2 scaled by their own 1 + std * N(0, 1) (at least 0)
  payload_step_mass_max: 0.0     # kg, U(0, max) picked up at the end effector at payload_step_time
  payload_step_time: 5.0         # s
  sensor_noise_q: 0.0            # rad: std of seeded Gaussian noise on the measured q (the controller's view)
  sensor_noise_qd: 0.0           # rad/s: on the measured q̇
figures: true
resume: false               # true: a multirun re-run with the same command continues its newest sweep directory:
                            # complete jobs are skipped, the missing, failed and interrupted ones run again
record_every: auto          # samples between the figures' recorded points; auto: at most 5000 points a run
metrics:                    # a seed is on track when its max joint error from settle_time on stays under
  settle_time: 1.0          # s
  on_track_threshold: 0.05  # rad
  stability: true           # V = ½ sᵀ D s, the sliding condition sᵀṡ < 0, the margin k_m − ‖Δ‖∞ (eqs. 10, 16, 19, 39)
  sliding_band: 0.01        # rad/s: the sliding condition is judged where ‖s‖∞ is above this

hydra:
  callbacks:
    resume_sweep:             # resume=true: the sweep continues in the newest directory the same command made
      _target_: experiments.sweep.ResumeSweep
    sweep_summary:            # summary.csv / summary.md / sweep_<param>.png at the end of a multirun
      _target_: experiments.sweep.SweepSummary
  run:
    dir: outputs/run/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  job_logging:
    handlers:
      file:                   # run.log is created by the first line logged: a run refused up front leaves no file
        delay: true
