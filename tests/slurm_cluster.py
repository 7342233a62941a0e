"""A one-node SLURM cluster on localhost for the tests (and for a user trying a sweep before the
real cluster: docs/guide/experiments.md): Debian's slurmctld, slurmd and munge, root as SlurmUser,
``proctrack/linuxproc``, ``select/cons_tres``, no accounting, its configuration, state and logs in
one directory and its daemons on free ports, so that it never touches a cluster the machine
already has. Clients find it by ``SLURM_CONF`` (:attr:`Cluster.env`). From a shell, as root:

    NEUROSMC_SLURM=1 python tests/slurm_cluster.py start /tmp/slurm   # prints the SLURM_CONF to export
    NEUROSMC_SLURM=1 python tests/slurm_cluster.py stop /tmp/slurm

Only started on request: the tests opt in with ``NEUROSMC_SLURM=1`` (``.ci/run`` sets it);
without it, or without root or the packages (installed by apt where ``NEUROSMC_SLURM_INSTALL=1``),
:func:`unavailable` says why and the tests skip with that reason.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import socket
import subprocess
import time
from pathlib import Path

PACKAGES = ("slurmctld", "slurmd", "slurm-client", "munge")
DAEMONS = ("slurmctld", "slurmd", "munged", "sinfo", "sbatch", "scontrol")


def _binary(name: str) -> str | None:
    return shutil.which(name) or next((p for p in (f"/usr/sbin/{name}", f"/usr/bin/{name}") if os.access(p, os.X_OK)),
                                      None)


def unavailable() -> str | None:
    """Why no cluster can be started here, or None: not asked for, not root, no packages (after
    trying apt where asked to)."""
    if os.environ.get("NEUROSMC_SLURM") != "1":
        return "a real SLURM cluster is only started with NEUROSMC_SLURM=1 (.ci/run sets it)"
    if os.geteuid() != 0:
        return "the one-node SLURM cluster runs its daemons as root; this user is not"
    missing = [name for name in DAEMONS if _binary(name) is None]
    if missing and os.environ.get("NEUROSMC_SLURM_INSTALL") == "1" and shutil.which("apt-get"):
        subprocess.run(["apt-get", "install", "-y", "-q", *PACKAGES], capture_output=True, timeout=600,
                       env={**os.environ, "DEBIAN_FRONTEND": "noninteractive"})
        missing = [name for name in DAEMONS if _binary(name) is None]
    if missing:
        return f"SLURM is not installed ({', '.join(missing)} missing; apt-get install {' '.join(PACKAGES)})"
    return None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _memory_mb() -> int:
    for line in Path("/proc/meminfo").read_text().splitlines():
        if line.startswith("MemTotal:"):
            return int(line.split()[1]) // 1024
    return 2048


@dataclasses.dataclass
class Cluster:
    directory: Path
    conf: Path
    partition: str = "debug"
    started_munge: bool = False

    @property
    def env(self) -> dict:
        """The environment a client (sbatch, submitit) runs in to reach this cluster."""
        return {**os.environ, "SLURM_CONF": str(self.conf)}

    def run(self, *args: str, check: bool = True) -> subprocess.CompletedProcess:
        """A SLURM client command (``squeue``, ``scancel``, ``scontrol``) against this cluster."""
        return subprocess.run([_binary(args[0]) or args[0], *args[1:]], capture_output=True, text=True,
                              env=self.env, timeout=60, check=check)

    def stop(self) -> None:
        self.run("scontrol", "shutdown", check=False)
        for name in ("slurmctld", "slurmd"):
            pid = self.directory / f"{name}.pid"
            deadline = time.monotonic() + 10
            while pid.exists() and time.monotonic() < deadline:
                time.sleep(0.2)
        if self.started_munge:
            subprocess.run(["pkill", "-x", "munged"], check=False)


def _configuration(directory: Path, node: str) -> str:
    cpus = os.cpu_count() or 1
    return "\n".join([
        "ClusterName=neurosmc-test", f"SlurmctldHost={node}", "SlurmUser=root", "SlurmdUser=root",
        "AuthType=auth/munge", "ProctrackType=proctrack/linuxproc", "TaskPlugin=task/none",
        "SelectType=select/cons_tres", "SelectTypeParameters=CR_Core", "SchedulerType=sched/backfill",
        f"SlurmctldPort={_free_port()}", f"SlurmdPort={_free_port()}",
        f"StateSaveLocation={directory / 'state'}", f"SlurmdSpoolDir={directory / 'spool'}",
        f"SlurmctldPidFile={directory / 'slurmctld.pid'}", f"SlurmdPidFile={directory / 'slurmd.pid'}",
        f"SlurmctldLogFile={directory / 'slurmctld.log'}", f"SlurmdLogFile={directory / 'slurmd.log'}",
        "ReturnToService=2", "MpiDefault=none", "JobAcctGatherType=jobacct_gather/none",
        "AccountingStorageType=accounting_storage/none", "KillWait=5", "MinJobAge=300",
        f"NodeName={node} CPUs={cpus} RealMemory={max(512, _memory_mb() - 1024)} State=UNKNOWN",
        "PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP", ""])


def start(directory: Path, timeout: float = 60.0) -> Cluster:
    """A one-node cluster with its files in ``directory``, its node idle; a ``RuntimeError`` naming
    the log to read where it does not come up."""
    directory.mkdir(parents=True, exist_ok=True)
    for sub in ("state", "spool"):
        (directory / sub).mkdir(exist_ok=True)
    node = socket.gethostname().split(".")[0]
    conf = directory / "slurm.conf"
    conf.write_text(_configuration(directory, node))
    started_munge = subprocess.run(["pgrep", "-x", "munged"], capture_output=True).returncode != 0
    if started_munge:
        Path("/run/munge").mkdir(parents=True, exist_ok=True)
        shutil.chown("/run/munge", "munge", "munge")
        subprocess.run(["su", "-s", "/bin/sh", "munge", "-c", _binary("munged")], check=True, timeout=30)
    cluster = Cluster(directory, conf, started_munge=started_munge)
    for daemon in ("slurmctld", "slurmd"):
        subprocess.run([_binary(daemon), "-f", str(conf)], check=True, timeout=30, env=cluster.env)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        state = cluster.run("sinfo", "-h", "-o", "%t", check=False).stdout.strip()
        if state == "idle":
            return cluster
        time.sleep(0.5)
    cluster.stop()
    raise RuntimeError(f"the one-node SLURM cluster did not come up in {timeout:.0f} s (node state "
                       f"{state!r}); see {directory / 'slurmctld.log'} and {directory / 'slurmd.log'}")


def main(argv: list[str]) -> int:
    """``start DIR`` or ``stop DIR``: the cluster of :func:`start` from a shell (one line on error)."""
    import sys

    if len(argv) != 2 or argv[0] not in ("start", "stop"):
        print("usage: python tests/slurm_cluster.py start|stop DIR", file=sys.stderr)
        return 2
    directory = Path(argv[1]).resolve()
    if argv[0] == "stop":
        if not (directory / "slurm.conf").is_file():
            print(f"error: {directory} holds no cluster (no slurm.conf)", file=sys.stderr)
            return 2
        Cluster(directory, directory / "slurm.conf").stop()
        return 0
    why = unavailable()
    if why is not None:
        print(f"error: {why}", file=sys.stderr)
        return 2
    try:
        cluster = start(directory)
    except (RuntimeError, OSError, subprocess.SubprocessError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(f"export SLURM_CONF={cluster.conf}   # partition {cluster.partition}; stop: python tests/slurm_cluster.py "
          f"stop {directory}")
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(main(sys.argv[1:]))
