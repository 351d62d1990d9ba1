"""A real Dask cluster for tests and benchmarks: ``dask scheduler`` and ``dask worker`` *processes*.

:class:`ProcessCluster` starts one scheduler and ``n`` single-threaded workers on 127.0.0.1,
each a separate operating-system process (``--no-nanny``: the worker *is* the process, so
``kill -9`` of its pid loses it for good -- no nanny restarts it), on free ports, with no
dashboard. Workers run in their own scratch directory (not the client's cwd) with only the
library on ``PYTHONPATH``, as a worker on another machine would. Every wait is bounded;
:meth:`ProcessCluster.close` stops every process it started (terminate, then kill).
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import TracebackType

import aquarom

SRC = Path(aquarom.__file__).resolve().parents[1]
DASK = str(Path(sys.executable).with_name("dask"))


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now (bind to port 0, read it back)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def worker_env() -> dict[str, str]:
    """The environment of the cluster's processes: this one, with ``PYTHONPATH`` = the library under test only."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONSTARTUP")}
    env["PYTHONPATH"] = str(SRC)
    env["OMP_NUM_THREADS"] = "1"
    return env


class ProcessCluster:
    """``dask scheduler`` + ``n_workers`` x ``dask worker --nthreads 1 --no-nanny`` on 127.0.0.1.

    Use as a context manager; ``address`` is the scheduler's ``tcp://`` address and ``workers``
    the worker processes (``kill_worker(i)`` sends SIGKILL to one).
    """

    def __init__(self, n_workers: int = 2, *, timeout: float = 60.0) -> None:
        self.n_workers = int(n_workers)
        self.timeout = float(timeout)
        self.port = free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.scratch = Path(tempfile.mkdtemp(prefix="aquarom-dask-"))
        self.scheduler: subprocess.Popen[bytes] | None = None
        self.workers: list[subprocess.Popen[bytes]] = []

    def _spawn(self, args: list[str], name: str) -> subprocess.Popen[bytes]:
        log = open(self.scratch / f"{name}.log", "wb")  # noqa: SIM115 - closed with the process
        try:
            return subprocess.Popen(
                [DASK, *args], cwd=self.scratch, env=worker_env(), stdout=log, stderr=subprocess.STDOUT
            )
        finally:
            log.close()

    def start(self) -> ProcessCluster:
        """Start the scheduler, then the workers; return once all workers have registered (or raise)."""
        import distributed

        try:
            self.scheduler = self._spawn(
                ["scheduler", "--host", "127.0.0.1", "--port", str(self.port), "--no-dashboard"], "scheduler"
            )
            self._wait_listening()
            for i in range(self.n_workers):
                self.add_worker(f"w{i}")
            with distributed.Client(self.address, timeout=f"{self.timeout}s") as client:
                client.wait_for_workers(self.n_workers, timeout=self.timeout)
        except BaseException:
            self.close()
            raise
        return self

    def add_worker(self, name: str) -> subprocess.Popen[bytes]:
        """Start one more single-threaded worker process (it registers on its own)."""
        wdir = self.scratch / name
        wdir.mkdir(exist_ok=True)
        p = self._spawn(
            [
                "worker",
                self.address,
                "--nthreads",
                "1",
                "--no-nanny",
                "--no-dashboard",
                "--host",
                "127.0.0.1",
                "--name",
                name,
                "--local-directory",
                str(wdir),
                "--death-timeout",
                "30",
            ],
            name,
        )
        self.workers.append(p)
        return p

    def _wait_listening(self) -> None:
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            assert self.scheduler is not None
            if self.scheduler.poll() is not None:
                raise RuntimeError(f"dask scheduler exited: {self.log('scheduler')[-2000:]}")
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=0.5):
                    return
            except OSError:
                time.sleep(0.1)
        raise TimeoutError(f"dask scheduler not listening on {self.address} after {self.timeout} s")

    def log(self, name: str) -> str:
        """The output of ``scheduler`` or a worker (``w0``, ``w1``...)."""
        p = self.scratch / f"{name}.log"
        return p.read_text(errors="replace") if p.exists() else ""

    def kill_worker(self, i: int) -> None:
        """``kill -9`` worker ``i`` and reap it."""
        p = self.workers[i]
        os.kill(p.pid, signal.SIGKILL)
        p.wait(timeout=self.timeout)

    def close(self) -> None:
        """Stop every process this cluster started, workers first, then the scheduler (SIGTERM; SIGKILL after 5 s).

        Workers go first: a worker whose scheduler vanishes under it waits to reconnect before it exits.
        """
        for group in (self.workers, [self.scheduler] if self.scheduler is not None else []):
            for p in group:
                if p.poll() is None:
                    p.terminate()
            for p in group:
                try:
                    p.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait(timeout=10)
        self.workers, self.scheduler = [], None
        shutil.rmtree(self.scratch, ignore_errors=True)

    def __enter__(self) -> ProcessCluster:
        return self.start()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()
