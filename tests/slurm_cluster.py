"""A one-node SLURM cluster on localhost for the tests (and for a user trying a sweep before the
real cluster: docs/guide/experiments.md): Debian's slurmctld, slurmd and munge, root as SlurmUser,
``proctrack/linuxproc``, ``select/cons_tres``, and accounting as a real cluster keeps it (slurmdbd
on a MariaDB server of its own: ``sacct`` knows every job's end, so a sweep learns that a job was
cancelled, rather than polling for its result for ever), its configuration, state, database and
logs in one directory and its daemons on free ports, so that it never touches a cluster or a
database the machine already has. Clients find it by ``SLURM_CONF`` (:attr:`Cluster.env`). From a shell, as root:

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

PACKAGES = ("slurmctld", "slurmd", "slurm-client", "munge", "slurmdbd", "mariadb-server")
DAEMONS = ("slurmctld", "slurmd", "munged", "sinfo", "sbatch", "scontrol", "slurmdbd", "mariadbd",
           "mariadb-install-db")
GRACE_S = 10  # a preempted job's time between SIGTERM and SIGKILL
DATABASE = ("slurm_acct_db", "slurm", "neurosmc-test")  # name, user, password: the cluster's own server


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
    urgent_partition: str = "urgent"  # its jobs preempt (requeue) those of ``partition``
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
        _wait_gone(self.directory / "slurmctld.pid", self.directory / "slurmd.pid")
        for name in ("slurmdbd", "mariadb"):  # accounting, after the controller that writes to it
            _kill(self.directory / f"{name}.pid")
        if self.started_munge:
            subprocess.run(["pkill", "-x", "munged"], check=False)


def _wait_gone(*pids: Path, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while any(p.exists() for p in pids) and time.monotonic() < deadline:
        time.sleep(0.2)


def _kill(pid_file: Path) -> None:
    """Stops the daemon whose pid ``pid_file`` holds (SIGTERM, then waits for it to go)."""
    try:
        pid = int(pid_file.read_text().split()[0])
        os.kill(pid, 15)
    except (OSError, ValueError, IndexError):
        return
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except OSError:
            return
        time.sleep(0.2)


def _start_accounting(directory: Path, env: dict) -> int:
    """A MariaDB server with its data in ``directory/db`` on a free local port, and slurmdbd over it;
    the port slurmdbd listens on."""
    db, sock, db_port, dbd_port = directory / "db", directory / "mariadb.sock", _free_port(), _free_port()
    name, user, password = DATABASE
    if not db.is_dir():
        subprocess.run([_binary("mariadb-install-db"), "--no-defaults", f"--datadir={db}", "--user=root",
                        "--auth-root-authentication-method=normal", "--skip-test-db"],
                       check=True, capture_output=True, timeout=120)
    subprocess.Popen([_binary("mariadbd"), "--no-defaults", f"--datadir={db}", f"--socket={sock}", f"--port={db_port}",
                      "--bind-address=127.0.0.1", "--skip-name-resolve", "--user=root",
                      f"--pid-file={directory / 'mariadb.pid'}", f"--log-error={directory / 'mariadb.log'}"],
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    grant = (f"CREATE USER IF NOT EXISTS '{user}'@'127.0.0.1' IDENTIFIED BY '{password}'; "
             f"GRANT ALL ON {name}.* TO '{user}'@'127.0.0.1';")
    client = _binary("mariadb") or _binary("mysql")
    deadline = time.monotonic() + 60
    while subprocess.run([client, "--no-defaults", f"--socket={sock}", "-u", "root", "-e", grant],
                         capture_output=True, timeout=30).returncode != 0:
        if time.monotonic() > deadline:
            raise RuntimeError(f"the cluster's MariaDB server did not come up in 60 s; see {directory / 'mariadb.log'}")
        time.sleep(0.5)
    conf = directory / "slurmdbd.conf"  # beside slurm.conf, where slurmdbd looks; its password: root's only
    conf.write_text("\n".join([
        "AuthType=auth/munge", "DbdHost=localhost", f"DbdPort={dbd_port}", "SlurmUser=root",
        f"PidFile={directory / 'slurmdbd.pid'}", f"LogFile={directory / 'slurmdbd.log'}",
        "StorageType=accounting_storage/mysql", "StorageHost=127.0.0.1", f"StoragePort={db_port}",
        f"StorageUser={user}", f"StoragePass={password}", f"StorageLoc={name}", ""]))
    conf.chmod(0o600)
    subprocess.run([_binary("slurmdbd")], check=True, timeout=30, env=env)
    return dbd_port


def _register(cluster: Cluster, timeout: float = 60.0) -> None:
    """The cluster in its accounting database (sacctmgr, once slurmdbd answers)."""
    deadline = time.monotonic() + timeout
    while True:
        listed = cluster.run("sacctmgr", "-n", "-P", "list", "cluster", "format=cluster", check=False)
        if listed.returncode == 0:
            if "neurosmc-test" not in listed.stdout.split():
                cluster.run("sacctmgr", "-i", "add", "cluster", "neurosmc-test")
            return
        if time.monotonic() > deadline:
            raise RuntimeError(f"slurmdbd did not answer in {timeout:.0f} s; see "
                               f"{cluster.directory / 'slurmdbd.log'}")
        time.sleep(0.5)


def _configuration(directory: Path, node: str, dbd_port: int) -> str:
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
        "AccountingStorageType=accounting_storage/slurmdbd", "AccountingStorageHost=localhost",
        f"AccountingStoragePort={dbd_port}", "KillWait=5", "MinJobAge=300",
        f"NodeName={node} CPUs={cpus} RealMemory={max(512, _memory_mb() - 1024)} State=UNKNOWN",
        # preemption as a shared cluster has it: a job of "urgent" requeues the jobs of "debug" it needs
        # the CPUs of, after SIGTERM and a grace time (then SIGKILL)
        "PreemptType=preempt/partition_prio", "PreemptMode=REQUEUE",
        f"PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP PriorityTier=1 GraceTime={GRACE_S}",
        "PartitionName=urgent Nodes=ALL MaxTime=INFINITE State=UP PriorityTier=2 PreemptMode=OFF", ""])


def start(directory: Path, timeout: float = 60.0) -> Cluster:
    """A one-node cluster with its files in ``directory``, its node idle; a ``RuntimeError`` naming
    the log to read where it does not come up."""
    directory.mkdir(parents=True, exist_ok=True)
    for sub in ("state", "spool"):
        (directory / sub).mkdir(exist_ok=True)
    node = socket.gethostname().split(".")[0]
    conf = directory / "slurm.conf"
    started_munge = subprocess.run(["pgrep", "-x", "munged"], capture_output=True).returncode != 0
    if started_munge:
        Path("/run/munge").mkdir(parents=True, exist_ok=True)
        shutil.chown("/run/munge", "munge", "munge")
        subprocess.run(["su", "-s", "/bin/sh", "munge", "-c", _binary("munged")], check=True, timeout=30)
    cluster = Cluster(directory, conf, started_munge=started_munge)
    conf.write_text(_configuration(directory, node, _start_accounting(directory, cluster.env)))
    _register(cluster)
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
