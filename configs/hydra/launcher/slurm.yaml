# hydra/launcher=slurm: Hydra's submitit_slurm launcher (all its options: partition, timeout_min,
# cpus_per_task, mem_gb, array_parallelism, max_num_timeout, ...), whose sweep outlives a job the
# scheduler cancels, preempts or loses (a failed row; resume=true runs it again) and says as each
# job ends (hydra_plugins/neurosmc_launcher/slurm_launcher.py)
defaults:
  - submitit_slurm

_target_: hydra_plugins.neurosmc_launcher.slurm_launcher.SlurmLauncher
