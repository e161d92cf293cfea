"""Child processes with log files, always stopped: SIGINT, then SIGTERM, then SIGKILL.

One supervisor for everything that starts the package's programs as separate processes:
``fmcw-radar demo``, the node tests that run the installed executables, and the soak benchmark.

    with ProcessGroup(log_dir, env) as group:
        driver = group.start('driver_node', [sys.executable, '-m', 'fmcw_radar.nodes.driver_node'])
        ...
        group.stop(driver)          # one child, in the order the caller wants
    # leaving the block stops whatever still runs

Each child runs in its own session, and signals go to its whole process group (a program that
starts helpers of its own is stopped with them). SIGINT comes first because it is a clean
shutdown for rclpy nodes and the recorder (a bag is closed); a child that ignores it is sent
SIGTERM, then SIGKILL.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import IO, Any

#: Seconds a child gets to exit after SIGINT, and after SIGTERM, before the next signal.
STOP_TIMEOUT_S = 10.0
TERM_TIMEOUT_S = 3.0
#: Exit statuses of a child that stopped cleanly on SIGINT (rclpy nodes exit 0 or 130).
CLEAN_EXIT = (0, -signal.SIGINT, 130)
#: Characters of each log that :meth:`ProcessGroup.logs` shows.
LOG_TAIL_CHARS = 3000


class ProcessExitedError(RuntimeError):
    """A child that should still run has exited (the message holds its log's tail)."""


@dataclass
class ManagedProcess:
    """One child: its process, its log file and, when asked for, its piped stdout.

    Attributes
    ----------
    stdout : IO[str] or None
        The child's standard output, when it was started with ``pipe_stdout`` (its standard
        error still goes to the log).
    """

    name: str
    process: subprocess.Popen[Any]
    log_path: Path
    log: IO[bytes]

    @property
    def stdout(self) -> IO[str] | None:
        return self.process.stdout

    @property
    def returncode(self) -> int | None:
        return self.process.returncode

    def alive(self) -> bool:
        return self.process.poll() is None

    def wait(self, timeout_s: float) -> int:
        """Wait for the child to exit by itself; its exit status.

        Raises
        ------
        subprocess.TimeoutExpired
            When it still runs after ``timeout_s``.
        """
        return self.process.wait(timeout=timeout_s)

    def output(self, tail_chars: int | None = None) -> str:
        """What the child wrote to its log so far (the last ``tail_chars`` characters)."""
        text = self.log_path.read_text(errors='replace') if self.log_path.is_file() else ''
        return text if tail_chars is None else text[-tail_chars:]

    def signal(self, sig: int) -> None:
        """Send ``sig`` to the child's process group (nothing when it has exited)."""
        if not self.alive():
            return
        try:
            os.killpg(self.process.pid, sig)
        except ProcessLookupError:
            pass


@dataclass
class ProcessGroup:
    """Children started with :meth:`start`, each logging to ``log_dir/<name>.log``.

    Parameters
    ----------
    log_dir : path
        Folder of the logs (created); ``pids.txt`` there lists every child started.
    env : mapping, optional
        Environment of the children (default: this process's).
    cwd : path, optional
        Working folder of the children (default: this process's).
    """

    log_dir: Path
    env: Mapping[str, str] | None = None
    cwd: Path | None = None
    children: list[ManagedProcess] = field(default_factory=list)

    def start(self, name: str, command: Sequence[str], *, pipe_stdout: bool = False
              ) -> ManagedProcess:
        """Start ``command`` as child ``name``; stdout and stderr go to its log.

        With ``pipe_stdout`` the child's stdout is a text pipe (``child.stdout``) for the
        caller to read, e.g. a program that prints where it listens; stderr still goes to the
        log.
        """
        self.log_dir.mkdir(parents=True, exist_ok=True)
        log_path = self.log_dir / f'{name}.log'
        log = log_path.open('wb')
        process = subprocess.Popen(
            list(command), stdout=subprocess.PIPE if pipe_stdout else log,
            stderr=log if pipe_stdout else subprocess.STDOUT, stdin=subprocess.DEVNULL,
            env=dict(self.env) if self.env is not None else None,
            cwd=self.cwd, start_new_session=True, text=pipe_stdout)
        child = ManagedProcess(name, process, log_path, log)
        self.children.append(child)
        with (self.log_dir / 'pids.txt').open('a') as pids:
            pids.write(f'{process.pid} {name}\n')
        return child

    def stop(self, child: ManagedProcess, timeout_s: float = STOP_TIMEOUT_S) -> int | None:
        """Stop one child (SIGINT, then SIGTERM, then SIGKILL); return its exit status."""
        return self._stop([child], timeout_s)[0]

    def stop_all(self, timeout_s: float = STOP_TIMEOUT_S) -> None:
        """Stop every child still running, all at once, newest first."""
        self._stop(list(reversed(self.children)), timeout_s)

    def _stop(self, children: list[ManagedProcess], timeout_s: float) -> list[int | None]:
        for sig, wait_s in ((signal.SIGINT, timeout_s), (signal.SIGTERM, TERM_TIMEOUT_S),
                            (signal.SIGKILL, TERM_TIMEOUT_S)):
            running = [child for child in children if child.alive()]
            if not running:
                break
            for child in running:
                child.signal(sig)
            deadline = time.monotonic() + wait_s
            for child in running:
                try:
                    child.process.wait(timeout=max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    continue
        for child in children:
            if not child.alive():
                child.log.close()
                if child.process.stdout is not None:
                    child.process.stdout.close()
        return [child.process.poll() for child in children]

    def check_alive(self) -> None:
        """Raise :class:`ProcessExitedError` if a child has exited."""
        for child in self.children:
            if not child.alive():
                raise ProcessExitedError(f'{child.name} exited with status {child.returncode}:\n'
                                    f'{child.output(LOG_TAIL_CHARS)}')

    def logs(self, tail_chars: int = LOG_TAIL_CHARS) -> str:
        """The tail of every child's log, for a failure message."""
        return '\n'.join(f'--- {child.name} (status {child.process.poll()})\n'
                         f'{child.output(tail_chars)}' for child in self.children)

    def __enter__(self) -> ProcessGroup:
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.stop_all()
