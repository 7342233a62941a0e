"""``hydra/launcher=slurm``: Hydra's submitit SLURM launcher (every option of ``submitit_slurm``),
with what a sweep on a shared cluster needs on top of it:

- a job the scheduler ended without a result (cancelled, preempted and not requeued, timed out,
  its node lost; pending or running) is a failed row of the sweep's summary, its SLURM state as the
  reason, and the other jobs run on: Hydra's launcher stops the whole sweep with submitit's
  exception at the first such job while the others still run, and the summary is never written.
  ``resume=true`` then runs the failed ones again;
- a job whose Python raised outside the run's own guard is a failed row too (the exception's last
  line), not the end of the sweep;
- a line as each job ends (its number, its SLURM id and state, how many are left), where
  submitit's wait is silent.

- a job preempted where its partition requeues preempted jobs (``PreemptMode=REQUEUE``) is
  requeued: SLURM sends SIGTERM at the start of the grace time, the run stops at its next sample
  boundary and writes the metrics of the samples done (marked interrupted), and the job asks for its
  own requeue before it exits (a job that ends by itself within its grace time is otherwise
  recorded as failed, not requeued). It runs again from its start.

``scontrol requeue`` runs a job again, and its result reaches the sweep as any other; a job that
SLURM signals before its time limit (``--signal``, submitit's USR2) is checkpointed by Hydra's
launcher and requeued up to ``max_num_timeout`` times.
"""

from __future__ import annotations

import logging
import math
import signal
import subprocess
import time
from collections.abc import Sequence
from pathlib import Path

from hydra.core.hydra_config import HydraConfig
from hydra.core.singleton import Singleton
from hydra.core.utils import JobReturn, JobStatus, filter_overrides
from hydra_plugins.hydra_submitit_launcher.config import BaseQueueConf
from hydra_plugins.hydra_submitit_launcher.submitit_launcher import SlurmLauncher as HydraSlurmLauncher
from omegaconf import OmegaConf, open_dict

from neurosmc.files import write_text

log = logging.getLogger(__name__)

POLL_S = 2.0  # how often the sweep looks at its jobs (submitit asks the scheduler at most once a minute)


class SlurmLauncher(HydraSlurmLauncher):
    """Hydra's ``submitit_slurm`` launcher whose sweep outlives a job the scheduler ended."""

    def __call__(self, *args, **kwargs) -> JobReturn:
        """The job, on its node: Hydra's, and a requeue where SLURM preempted it (see the module)."""
        logging.getLogger("submitit").propagate = False  # its notes stay in the job's SLURM log, not run.log
        try:
            return super().__call__(*args, **kwargs)
        except SystemExit as stop:
            if stop.code == 128 + signal.SIGTERM:
                requeue_if_preempted()
            raise

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
        assert self.config is not None
        executor = self._executor()
        sweep_dir = Path(str(self.config.hydra.sweep.dir))
        sweep_dir.mkdir(parents=True, exist_ok=True)
        log.info(f"Submitit 'slurm' sweep output dir : {sweep_dir}")
        params = []
        for idx, overrides in enumerate(job_overrides, start=initial_job_idx):
            log.info(f"\t#{idx} : {' '.join(filter_overrides(overrides))}")
            params.append((list(overrides), "hydra.sweep.dir", idx, f"job_id_for_{idx}", Singleton.get_state()))
        jobs = executor.map_array(self, *zip(*params, strict=True))
        self._wait(jobs, initial_job_idx)
        return [self._outcome(job, list(overrides), idx)
                for idx, (job, overrides) in enumerate(zip(jobs, job_overrides, strict=True), start=initial_job_idx)]

    def _executor(self):
        """submitit's SLURM executor with this launcher's parameters, as Hydra's launcher makes it."""
        import submitit

        init_keys = {"submitit_folder", "max_num_timeout"}
        executor = submitit.AutoExecutor(cluster="slurm", folder=self.params["submitit_folder"],
                                         **({"slurm_max_num_timeout": self.params["max_num_timeout"]}
                                            if "max_num_timeout" in self.params else {}))
        base = set(OmegaConf.structured(BaseQueueConf).keys())
        executor.update_parameters(**{k if k in base else f"slurm_{k}": v for k, v in self.params.items()
                                      if k not in init_keys})
        return executor

    @staticmethod
    def _wait(jobs: list, first: int) -> None:
        """Until every job has ended: a line as each does."""
        left = dict(enumerate(jobs, start=first))
        while left:
            for idx, job in list(left.items()):
                if job.done():
                    del left[idx]
                    how = "" if job.paths.result_pickle.exists() else f": {job.state}, without a result"
                    log.info(f"#{idx} ended (SLURM job {job.job_id}{how}); {len(left)} of {len(jobs)} still queued "
                             "or running")
            if left:
                time.sleep(POLL_S)

    def _outcome(self, job, overrides: list[str], idx: int) -> JobReturn:
        """The job's own return, or, where it left none, a completed return of ``inf`` (what run.py
        returns for a failed job: Optuna's worst trial) whose directory's ``error.txt`` says why
        (the summary's failed row)."""
        problem = job.exception()
        if problem is None:
            return job.results()[0]
        state = job.state
        if type(problem).__name__ == "UncompletedJobError":
            reason = (f"the scheduler ended SLURM job {job.job_id} ({state}) before the run finished; "
                      "resume=true runs it again")
        else:  # the job's Python raised outside the run's guard: its last line
            lines = [line for line in str(problem).splitlines() if line.strip()]
            reason = f"SLURM job {job.job_id} raised: {lines[-1].strip() if lines else type(problem).__name__}"
        log.error(f"#{idx}: {reason}")
        job_dir = self._job_dir(overrides, idx)
        hydra_dir = job_dir / ".hydra"
        if not (hydra_dir / "overrides.yaml").is_file():  # it never started: the summary still lists it
            hydra_dir.mkdir(parents=True, exist_ok=True)
            write_text(hydra_dir / "overrides.yaml", OmegaConf.to_yaml(OmegaConf.create(overrides)))
        write_text(job_dir / "error.txt", reason + "\n")
        ret = JobReturn(overrides=overrides, working_dir=str(job_dir), task_name=self.config.hydra.job.name)
        ret.status, ret.return_value = JobStatus.COMPLETED, math.inf  # as run.py's failed job: a sweeper's worst
        return ret

    def _job_dir(self, overrides: list[str], idx: int) -> Path:
        """Job ``idx``'s directory, as Hydra names it (``hydra.sweep.dir`` / ``hydra.sweep.subdir``)."""
        config = self.hydra_context.config_loader.load_sweep_config(self.config, overrides)
        with open_dict(config.hydra.job):
            config.hydra.job.num = idx
        hydra_config, before = HydraConfig.instance(), HydraConfig.instance().cfg
        hydra_config.set_config(config)  # the subdir may name the job's own hydra: values
        try:
            return Path(str(config.hydra.sweep.dir)) / str(config.hydra.sweep.subdir)
        finally:
            hydra_config.cfg = before



def _scontrol(*args: str) -> dict[str, str]:
    """``scontrol show -o ...``'s fields (``{}`` where it fails)."""
    try:
        out = subprocess.run(["scontrol", "show", "-o", *args], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return {}
    return dict(field.split("=", 1) for field in out.stdout.split() if "=" in field) if out.returncode == 0 else {}


def requeue_if_preempted() -> bool:
    """Requeues this SLURM job when the scheduler preempted it (its ``PreemptTime`` set), it may be
    requeued (``Requeue=1``) and its partition requeues preempted jobs; whether it did. A job
    cancelled by ``scancel`` is not preempted and stays cancelled."""
    import submitit

    job_id = submitit.JobEnvironment().job_id
    job = _scontrol("job", job_id)
    if job.get("PreemptTime", "None") in ("None", "Unknown") or job.get("Requeue") != "1":
        return False
    if "REQUEUE" not in _scontrol("partition", job.get("Partition", "")).get("PreemptMode", ""):
        return False
    done = subprocess.run(["scontrol", "requeue", job_id], capture_output=True, text=True, timeout=30)
    if done.returncode != 0:
        print(f"error: SLURM preempted job {job_id}, and its requeue failed: {done.stderr.strip()}", flush=True)
        return False
    print(f"SLURM preempted job {job_id}: requeued, it runs again from its start", flush=True)
    return True
