"""A real one-node SLURM cluster on this machine, for the SLURM sweep tests.

``OneNodeCluster`` starts munged, mariadbd, slurmdbd, slurmctld and slurmd (Debian's
``slurm-wlm``, ``slurmdbd``, ``munge``, ``mariadb-server``) as root, with every config file,
socket, pid file, log, the SLURM state and the accounting database in one temporary folder
and on free local ports, so nothing in ``/etc`` or ``/run`` is used or changed. Clients
(``sbatch``, ``squeue``, ``sacct``, submitit) find it through ``SLURM_CONF`` (``env()``).
``stop()`` cancels every job, waits for an empty queue (job steps outlive slurmd otherwise),
stops the daemons by the PIDs they wrote and removes the folder: nothing is left running.

Accounting is required: without slurmdbd ``sacct`` fails, submitit cannot see that a
cancelled job ended, and the sweep waits forever.
"""
from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from pathlib import Path

BINARIES = ("munged", "munge", "mariadbd", "mariadb-install-db", "mariadb", "slurmdbd", "slurmctld", "slurmd",
            "sbatch", "squeue", "sacct", "scancel", "sinfo", "srun")  # fmt: skip
PARTITION = "debug"


def why_not_startable() -> str | None:
    """Why a cluster cannot start here (None: it can)."""
    if os.name != "posix" or os.geteuid() != 0:
        return "needs root (the SLURM daemons run as root on this one-node test cluster)"
    missing = [b for b in BINARIES if shutil.which(b) is None and not Path("/usr/sbin", b).exists()]
    if missing:
        return "missing " + ", ".join(missing) + " (apt-get install slurm-wlm slurmdbd munge mariadb-server)"
    return None


def _which(name: str) -> str:
    return shutil.which(name) or str(Path("/usr/sbin", name))


def _free_ports(n: int) -> list[int]:
    socks = [socket.socket() for _ in range(n)]
    try:
        for s in socks:
            s.bind(("127.0.0.1", 0))
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # a zombie child of this process counts as gone
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def _wait(what: str, check, timeout_s: float, log: Path | None = None) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if check():
            return
        time.sleep(0.2)
    tail = log.read_text(errors="replace")[-3000:] if log is not None and log.exists() else "(no log)"
    raise RuntimeError(f"slurm test cluster: {what} not ready after {timeout_s:.0f} s; {log}:\n{tail}")


def _port_open(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.5)
        return s.connect_ex(("127.0.0.1", port)) == 0


class OneNodeCluster:
    def __init__(self) -> None:
        self.root = Path(tempfile.mkdtemp(prefix="gaitexp-slurm-"))
        self.root.chmod(0o755)  # munged wants every folder above its socket traversable
        self.node = socket.gethostname().split(".")[0]
        self.pids: dict[str, int] = {}  # daemon -> pid, in start order
        self.start_s: dict[str, float] = {}  # seconds each step of start() took
        self._mariadbd: subprocess.Popen | None = None
        self.mysql_port, self.dbd_port, self.ctld_port, self.slurmd_port = _free_ports(4)
        for d in ("etc", "munge", "mysql", "run", "log", "state", "spool"):
            (self.root / d).mkdir()
        self.conf = self.root / "etc" / "slurm.conf"
        self.munge_socket = self.root / "munge" / "munge.socket"

    # ------------------------------------------------------------------ start
    def env(self) -> dict[str, str]:
        """The environment for SLURM clients and daemons of this cluster."""
        return {**os.environ, "SLURM_CONF": str(self.conf)}

    def _run(self, argv: list[str], **kw) -> subprocess.CompletedProcess:
        proc = subprocess.run(argv, capture_output=True, text=True, env=self.env(), timeout=120, **kw)
        if proc.returncode != 0:
            raise RuntimeError(f"slurm test cluster: {' '.join(argv)} exited {proc.returncode}: {proc.stderr[-2000:]}")
        return proc

    def _daemon(self, name: str, argv: list[str], pid_file: Path, log: Path, timeout_s: float = 30) -> None:
        """Start a daemon that forks and writes ``pid_file``; record its pid."""
        subprocess.run(argv, env=self.env(), timeout=60, stdin=subprocess.DEVNULL,
                       stdout=open(log.with_suffix(".start"), "w"), stderr=subprocess.STDOUT)  # fmt: skip
        _wait(f"{name} pid file", lambda: pid_file.exists() and pid_file.read_text().strip().isdigit(), timeout_s, log)
        self.pids[name] = int(pid_file.read_text().strip())

    def start(self) -> OneNodeCluster:
        log, run = self.root / "log", self.root / "run"
        steps = {
            "munged": self._start_munge,
            "mariadbd": self._start_mariadb,
            "slurmdbd": lambda: (
                self._write_configs(),
                self._daemon("slurmdbd", [_which("slurmdbd")], run / "slurmdbd.pid", log / "slurmdbd.log"),
                _wait("slurmdbd port", lambda: _port_open(self.dbd_port), 60, log / "slurmdbd.log"),
            ),
            "slurmctld": lambda: self._daemon("slurmctld", [_which("slurmctld"), "-f", str(self.conf)],
                                              run / "slurmctld.pid", log / "slurmctld.log"),  # fmt: skip
            "slurmd": lambda: (
                self._daemon("slurmd", [_which("slurmd"), "-f", str(self.conf), "-N", self.node], run / "slurmd.pid",
                             log / "slurmd.log"),  # fmt: skip
                _wait("the node (sinfo: idle)", self._node_idle, 60, log / "slurmctld.log"),
            ),
        }
        try:
            for name, step in steps.items():
                t0 = time.perf_counter()
                step()
                self.start_s[name] = time.perf_counter() - t0
        except BaseException:
            self.stop()
            raise
        return self

    def _start_munge(self) -> None:
        key = self.root / "munge" / "munge.key"
        key.write_bytes(os.urandom(1024))
        key.chmod(0o400)
        m = self.root / "munge"
        self._daemon("munged", [_which("munged"), f"--key-file={key}", f"--socket={self.munge_socket}",
                                f"--pid-file={m / 'munged.pid'}", f"--log-file={self.root / 'log' / 'munged.log'}",
                                f"--seed-file={m / 'munged.seed'}"],
                     m / "munged.pid", self.root / "log" / "munged.log")  # fmt: skip
        self._run(["sh", "-c", f"munge -S {self.munge_socket} -n | unmunge -S {self.munge_socket}"])

    def _start_mariadb(self) -> None:
        data, sock = self.root / "mysql", self.root / "run" / "mysqld.sock"
        self._run([_which("mariadb-install-db"), "--no-defaults", f"--datadir={data}", "--user=root",
                   "--auth-root-authentication-method=socket", "--skip-test-db", "--skip-name-resolve"])  # fmt: skip
        log = self.root / "log" / "mariadb.log"
        pid_file = self.root / "run" / "mariadbd.pid"
        self._mariadbd = subprocess.Popen([_which("mariadbd"), "--no-defaults", f"--datadir={data}", f"--socket={sock}",
                          f"--port={self.mysql_port}", "--bind-address=127.0.0.1", f"--pid-file={pid_file}",
                          "--user=root", "--skip-name-resolve", f"--log-error={log}", "--innodb-buffer-pool-size=32M"],
                         stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         start_new_session=True)  # fmt: skip
        _wait("mariadbd", lambda: sock.exists() and pid_file.exists(), 60, log)
        self.pids["mariadbd"] = int(pid_file.read_text().strip())
        sql = ("CREATE USER 'slurm'@'127.0.0.1' IDENTIFIED BY 'slurm-test';"
               "GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1';")  # fmt: skip
        self._run([_which("mariadb"), "--no-defaults", f"--socket={sock}", "-u", "root", "-e", sql])

    def _node_line(self) -> str:
        line = self._run([_which("slurmd"), "-C"]).stdout.splitlines()[0]  # NodeName=... CPUs=... RealMemory=...
        fields = [f for f in line.split() if not f.startswith("NodeName=")]
        return f"NodeName={self.node} NodeAddr=127.0.0.1 " + " ".join(fields) + " State=UNKNOWN"

    def _write_configs(self) -> None:
        r = self.root
        auth = f"AuthType=auth/munge\nAuthInfo=socket={self.munge_socket}\n"
        dbd = r / "etc" / "slurmdbd.conf"  # read from SLURM_CONF's folder
        dbd.write_text(
            auth + f"DbdHost=localhost\nDbdPort={self.dbd_port}\nSlurmUser=root\n"
            f"PidFile={r / 'run' / 'slurmdbd.pid'}\nLogFile={r / 'log' / 'slurmdbd.log'}\n"
            "StorageType=accounting_storage/mysql\nStorageHost=127.0.0.1\n"
            f"StoragePort={self.mysql_port}\nStorageUser=slurm\nStoragePass=slurm-test\nStorageLoc=slurm_acct_db\n"
        )  # fmt: skip
        dbd.chmod(0o600)
        self.conf.write_text(
            f"ClusterName=gaitexp-test\nSlurmctldHost={self.node}(127.0.0.1)\n" + auth
            + f"CredType=cred/munge\nSlurmctldPort={self.ctld_port}\nSlurmdPort={self.slurmd_port}\n"
            "SlurmUser=root\nSlurmdUser=root\nMailProg=/bin/true\n"
            "ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\nMpiDefault=none\nSwitchType=switch/none\n"
            "SelectType=select/cons_tres\nSelectTypeParameters=CR_Core\nReturnToService=2\n"
            "KillWait=10\n"  # SIGTERM .. SIGKILL of a cancelled job (30 s by default)
            f"StateSaveLocation={r / 'state'}\nSlurmdSpoolDir={r / 'spool'}\n"
            f"SlurmctldPidFile={r / 'run' / 'slurmctld.pid'}\nSlurmdPidFile={r / 'run' / 'slurmd.pid'}\n"
            f"SlurmctldLogFile={r / 'log' / 'slurmctld.log'}\nSlurmdLogFile={r / 'log' / 'slurmd.log'}\n"
            f"AccountingStorageType=accounting_storage/slurmdbd\nAccountingStorageHost=localhost\n"
            f"AccountingStoragePort={self.dbd_port}\nAccountingStoragePass={self.munge_socket}\n"  # its munge socket
            "JobAcctGatherType=jobacct_gather/linux\n"
            + self._node_line() + "\n"
            + f"PartitionName={PARTITION} Nodes={self.node} Default=YES MaxTime=INFINITE State=UP\n"
        )  # fmt: skip

    def _node_idle(self) -> bool:
        proc = subprocess.run([_which("sinfo"), "-h", "-N", "-o", "%t"], capture_output=True, text=True, env=self.env())
        return proc.returncode == 0 and proc.stdout.strip() == "idle"

    # ------------------------------------------------------------------ use
    def squeue(self) -> list[tuple[str, str]]:
        """(job id, state) of every job in the queue (array tasks as ``ID_TASK``)."""
        out = self._run([_which("squeue"), "-h", "-r", "-o", "%i %T"]).stdout
        return [tuple(line.split()[:2]) for line in out.splitlines() if line.strip()]

    def sacct(self, job_id: str) -> list[tuple[str, str]]:
        """(job id, state) of the job's allocations (no steps) from the accounting database."""
        out = self._run([_which("sacct"), "-n", "-X", "-P", "-j", job_id, "-o", "JobID,State"]).stdout
        return [tuple(line.split("|")[:2]) for line in out.splitlines() if line.strip()]

    def ended(self, job_id: str, timeout_s: float = 120) -> list[tuple[str, str]]:
        """``sacct`` of the job once none of its tasks is pending or running any more (a task
        reads RUNNING for a moment after its result is written and the driver has it)."""
        deadline = time.monotonic() + timeout_s
        while True:
            states = self.sacct(job_id)
            if states and not any(st in ("PENDING", "RUNNING", "COMPLETING") for _, st in states):
                return states
            if time.monotonic() > deadline:
                raise RuntimeError(f"slurm test cluster: job {job_id} still {states} after {timeout_s:.0f} s")
            time.sleep(0.5)

    def scancel(self, job_id: str) -> None:
        self._run([_which("scancel"), job_id])

    # ------------------------------------------------------------------ stop
    def stop(self) -> None:
        """Cancel every job, wait for an empty queue, stop the daemons by PID, remove the folder."""
        if "slurmctld" in self.pids and _pid_alive(self.pids["slurmctld"]):
            try:
                subprocess.run([_which("scancel"), "--full", "-u", "root"], env=self.env(), timeout=30, capture_output=True)
                deadline = time.monotonic() + 60
                while time.monotonic() < deadline and self.squeue():
                    time.sleep(0.5)
            except (RuntimeError, subprocess.TimeoutExpired):
                pass
        for name in reversed(list(self.pids)):
            pid = self.pids[name]
            if not _pid_alive(pid):
                continue
            os.kill(pid, signal.SIGTERM)
            deadline = time.monotonic() + 30
            while _pid_alive(pid) and time.monotonic() < deadline:
                time.sleep(0.1)
            if _pid_alive(pid):
                os.kill(pid, signal.SIGKILL)
        self.pids.clear()
        if self._mariadbd is not None:  # our own child: reap it
            self._mariadbd.wait(timeout=30)
        shutil.rmtree(self.root, ignore_errors=True)

    def logs(self) -> str:
        """The last lines of every daemon log (for a failing test's message)."""
        parts = []
        for f in sorted((self.root / "log").glob("*")):
            parts.append(f"--- {f.name}\n" + f.read_text(errors="replace")[-1500:])
        return "\n".join(parts)
