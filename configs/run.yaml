# One configuration over sim.num_seeds seeds: python experiments/run.py controller=smc sim.num_seeds=8
defaults:
  - run_schema
  - robot: three_link_rods
  - trajectory: slanted_circle
  - controller: nsmc
  - network: rbf_like
  - learning: momentum
  - sim: default
  - perturbation: none      # per-seed plant and sensor perturbations: none, uncertain (perturbation.<key>=...)
  - actuator: ideal         # the drives between commanded and applied torque: ideal (actuator.<key>=... sets one)
  - sensor: ideal           # what the controller measures: ideal (sensor.<key>=... sets an encoder's stage)
  - disturbance: none       # external joint torques: none (disturbance.<key>=... sets a step, impulse, sinusoid)
  - plant: null             # plant=nominal|model_error|real_arm: the plant as a whole (sets the four above)
  - logger: tensorboard
  - _self_
  - experiment: null        # experiment=<name>: a file of configs/experiment/ that only overrides
  - variant: null           # variant=<study>/<name>: one job of a study's sweep (configs/variant/), after experiment
  - debug: null             # debug=fast: 1 s, 2 seeds; debug=dry: print the resolved config and exit

seed: 0                     # seeds seed .. seed + num_seeds - 1
dry_run: false              # true (debug=dry): print the resolved config and exit, nothing written
figures: true               # false: no PNG figures (metrics, logs and tables only)
animation: false            # true: arm.gif, the recorded seeds' arm following the path (reproduce.py: true)
resume: false               # true: a multirun re-run with the same command continues its newest sweep directory:
                            # complete jobs are skipped, the missing, failed and interrupted ones run again
compare: false              # true: the paper's comparison (what reproduce.py runs): the law's SMC half (learning
                            # rate 0) beside its learning half on the same seeds, in one batch
gain_scaling: none          # effective_inertia | inertia: the controller's torque gains (its INERTIA_GAINS: Kc, Ks,
                            # ...) shaped per joint by 1/(M(q0)^-1)_ii (the joint's inertia, others free) or M_ii(q0),
                            # over the largest: the heaviest joint keeps the gain given (for robot=panda)
record_every: auto          # samples between the figures' recorded points; auto: at most 5000 points a run
grid: null                  # numbers swept inside one batch, every cell on the same seeds (B = cells x num_seeds):
                            # grid='{controller.Ks: [10, 100], learning.momentum: [0, 0.9]}'; per cell: summary.csv
grid_shards: null           # N: the grid cut into N contiguous blocks of cells, one job each; grid_shard (0..N-1):
grid_shard: null            # this job's block; --multirun grid_shards=8 'grid_shard=range(8)': one summary of all
objective: rms_cartesian_error  # what run.py returns to a sweeper (Optuna's): this metric's mean over the seeds
                            # (joint metrics: over the joints too); inf where a seed diverged or the job failed
findings: null              # a directory a multirun's summary tables and figures are also copied into at its end
                            # (the docs' Findings pages: findings=docs/findings/<study>, from the repository root)
# metrics.*: TrackingMetrics' options, its defaults (--cfg job prints them): a seed is on track when its max
# joint error from metrics.settle_time (s) on stays under metrics.on_track_threshold (rad); metrics.stability:
# V = ½ sᵀ D s, the sliding condition sᵀṡ < 0, the margin k_m − ‖Δ‖∞ (eqs. 10, 16, 19, 39); metrics.sliding_band
# (rad/s): the sliding condition is judged where ‖s‖∞ is above it.

hydra:
  help:                       # --help: what a user can choose (the typed *_schema entries left out)
    template: |
      ${hydra.help.app_name}: neuro-sliding mode control runs (python experiments/${hydra.help.app_name}.py [overrides]).

      == Config groups (group=option; a folder's, group/folder: option, as group=folder/option) ==
      ${neurosmc_choices:}

      == Top-level options ==
      seed=0               seeds seed .. seed + sim.num_seeds - 1 (sim.num_seeds=32 seeds in one batch)
      sim.duration=10      simulated seconds (sim.dt, sim.dtype, sim.backend, sim.num_threads: see sim below)
      figures=true         false: no PNG figures (metrics, tables and logs only)
      animation=false      true: arm.gif, the recorded seed's arm following the path (reproduce: true)
      compare=false        true: the SMC half (learning rate 0) beside the learning half on the same seeds (reproduce: true)
      gain_scaling=none    effective_inertia|inertia: torque gains scaled per joint by 1/(M(q0)^-1)_ii or M_ii(q0)
      record_every=auto    samples between the figures' recorded points (auto: at most 5000 a run)
      resume=false         true, in a --multirun: continue the newest sweep of the same command
      dry_run=false        true: print the resolved config and exit (what debug=dry sets)
      logger=tensorboard   logger=none: no event files; logger.csv=true: scalars.csv beside them
      metrics.*            settle_time, on_track_threshold, stability, sliding_band
      perturbation.*       per-seed plant and sensor perturbations (the group's keys), off by default
      actuator.*           delay (samples), rate_limit (N·m/s), effort (N·m or urdf), time_constant (s): off by default
      learning.torque=commanded  applied: the network learns from the part of v actuator.effort lets through
      sensor.*             bias_std (rad), counts_per_revolution, velocity (exact|differenced), velocity_cutoff (Hz),
                           delay (samples): off by default; the noise is perturbation.sensor_noise_q/qd
      disturbance.*        step_amplitude/step_time, impulse/impulse_time, sine_amplitude/sine_frequency/
                           sine_random_phase, noise_std/noise_bandwidth: external joint torques, off by default
      grid={KEY: [..]}     controller.*, learning.*, perturbation.*, actuator.*, sensor.*, disturbance.* numbers
      grid_shards=N        the grid cut into N blocks of cells, a job each (with grid_shard)
      grid_shard=I         this job's block, 0 .. N-1 (--multirun grid_shards=N 'grid_shard=range(N)')
      objective=rms_cartesian_error  what run.py returns to a sweeper (Optuna's): that metric's mean, inf if a seed is lost
      findings=DIR         in a --multirun: the sweep's tables and figures also copied into DIR (docs/findings/<study>)
      comparisons=[{name: N, a: A, b: B}]  in a --multirun: paired tables compare_N.md of B against A at its end (experiments/compare.py)
      experiment=NAME      a file of configs/experiment/ that sets several of the above
      variant=STUDY/NAME   a file of configs/variant/: one job of a study's sweep, after experiment
      debug=fast           a 1 s run of 2 seeds; debug=dry prints the resolved config and exits

      == Config (override anything: key.sub=value) ==
      $CONFIG
      --cfg job prints the resolved config and exits; --hydra-help shows Hydra's own flags.
  callbacks:
    resume_sweep:             # resume=true: the sweep continues in the newest directory the same command made
      _target_: sweep_callbacks.ResumeSweep
    sweep_summary:            # summary.csv / summary.md / sweep_<param>.png at the end of a multirun
      _target_: sweep_callbacks.SweepSummary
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
