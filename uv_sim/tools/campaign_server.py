"""The run server of a campaign worker: imports the package and loads its compiled kernels once,
then forks each run from that warm process.

A run started as ``python -m uv_sim.tools.scenario`` spends about 2 s of CPU before its first
step (importing rclpy, numpy, scipy, numba and the nodes, loading numba's cached kernels); a run
forked from this server starts with all of that done.  Each run is still a process of its own: a
new session (its process group is its pid), its own ``ROS_DOMAIN_ID`` in its environment before
``rclpy.init`` (nothing here initialises rclpy, opens DDS or runs Python threads; the threads the
libraries start at import — OpenBLAS's idle pools of numpy and scipy, rclpy's signal-handler
thread — are not carried into the child, which needs none of them: a run ends by itself or by
SIGKILL, and leaves with ``os._exit``), its own working folder, stdout and stderr files; it is
killed (``PR_SET_PDEATHSIG``) when this server dies, and this server ends its run and exits when
its worker goes (end of file on its input).
What the run does is ``run_scenario``'s ``main`` with the same arguments, so its result is the one
``run_scenario`` gives alone.

Protocol, one JSON object a line (the worker's side is :class:`uv_sim.tools.campaign_run.RunServer`):

- server → worker, once warm: ``{"ready": true}``
- worker → server: ``{"argv": [...], "cwd": DIR, "env": {...}, "stdout": FILE, "stderr": FILE}``
- server → worker: ``{"pid": PID}`` (the run started), then ``{"status": S, "cpu_s": C}``: its
  wait status (``os.waitstatus_to_exitcode`` gives the exit code, negative for a signal) and its
  user + system CPU time [s].

No Dask here.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import select
import signal
import sys
from typing import Any

PROTOCOL_IN, PROTOCOL_OUT = 0, 1       # the worker's pipes (moved off 0 and 1 at start)


def die_with_parent() -> None:
    """SIGKILL when the parent (this process's creator) dies (Linux; in a child before exec, too)."""
    with contextlib.suppress(Exception):
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGKILL)   # PR_SET_PDEATHSIG


def warm() -> None:
    """Import what a run imports and load (or compile) the 2-D and 3-D kernels the nodes call."""
    import uv_sim.tools.scenario  # noqa: F401 - the run's own entry point and all it imports
    from uv_sim.tools.runner import declared_parameters
    from uv_sim.tools.warmup import warm_kernels
    declared_parameters()
    warm_kernels(three_d=True)


class Lines:
    """Lines of JSON read from a file descriptor without Python's buffering (so ``select`` on the
    descriptor tells the truth).
    """

    def __init__(self, fd: int) -> None:
        self.fd = fd
        self.buf = b''
        self.eof = False

    def pending(self) -> dict[str, Any] | None:
        if b'\n' not in self.buf:
            return None
        line, self.buf = self.buf.split(b'\n', 1)
        return json.loads(line)

    def fill(self) -> None:
        chunk = os.read(self.fd, 65536)
        if chunk:
            self.buf += chunk
        else:
            self.eof = True

    def read(self) -> dict[str, Any] | None:
        """The next object; None at end of file."""
        while True:
            msg = self.pending()
            if msg is not None:
                return msg
            if self.eof:
                return None
            self.fill()


def send(fd: int, msg: dict[str, Any]) -> None:
    os.write(fd, (json.dumps(msg) + '\n').encode())


def _child(req: dict[str, Any], fds: tuple[int, int], server: int) -> None:
    """In the forked run: its own session, folder, environment and output files; then
    ``run_scenario``'s main.  Never returns.
    """
    code = 1
    try:
        os.setsid()
        die_with_parent()
        if os.getppid() != server:            # the server died before the line above
            os._exit(1)
        for fd in fds:
            os.close(fd)
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        os.chdir(req['cwd'])
        os.environ.update(req['env'])
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        for fd, path in ((1, req['stdout']), (2, req['stderr'])):
            f = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            os.dup2(f, fd)
            os.close(f)
        sys.stdin = open(0, closefd=False)                                   # noqa: SIM115
        sys.stdout = open(1, 'w', closefd=False, encoding='utf-8')           # noqa: SIM115
        sys.stderr = open(2, 'w', closefd=False, encoding='utf-8')           # noqa: SIM115
        sys.argv = ['run_scenario', *req['argv']]
        from uv_sim.tools.scenario import main
        try:
            main(req['argv'])
            code = 0
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        except BaseException:  # noqa: BLE001 - the run's own crash: its traceback is its stderr
            import traceback
            traceback.print_exc()
            code = 1
        with contextlib.suppress(Exception):
            sys.stdout.flush()
            sys.stderr.flush()
    finally:
        os._exit(code)


def _pidfd(pid: int) -> int | None:
    """A descriptor that ``select`` sees readable when the child ``pid`` ends, or None where the
    system has none (then the callers poll).
    """
    try:
        return os.pidfd_open(pid)
    except (AttributeError, OSError):
        return None


def _wait(pid: int, lines: Lines) -> tuple[int, float] | None:
    """Wait for the run ``pid``; (wait status, CPU [s]), or None when the worker went first (the
    run is then killed).
    """
    pidfd = _pidfd(pid)
    try:
        while True:
            ready, _, _ = select.select([lines.fd] + ([pidfd] if pidfd is not None else []), [], [],
                                        None if pidfd is not None else 0.05)
            if lines.fd in ready:
                lines.fill()
                if lines.eof:
                    with contextlib.suppress(ProcessLookupError):
                        os.killpg(pid, signal.SIGKILL)
                    os.waitpid(pid, 0)
                    return None
            done, status, usage = os.wait4(pid, os.WNOHANG)
            if done:
                return status, usage.ru_utime + usage.ru_stime
    finally:
        if pidfd is not None:
            os.close(pidfd)


def wait_run(pid: int, time_limit_s: float) -> tuple[int | None, float]:
    """Wait for the child ``pid`` up to ``time_limit_s`` [s] of wall time, then kill its process
    group; (its wait status, None when it was killed at the limit; its CPU [s]).
    """
    import time
    deadline = time.monotonic() + time_limit_s
    pidfd = _pidfd(pid)
    try:
        while True:
            done, status, usage = os.wait4(pid, os.WNOHANG)
            if done:
                return status, usage.ru_utime + usage.ru_stime
            left = deadline - time.monotonic()
            if left <= 0:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(pid, signal.SIGKILL)
                _, _, usage = os.wait4(pid, 0)
                return None, usage.ru_utime + usage.ru_stime
            select.select([pidfd] if pidfd is not None else [], [], [], min(left, 0.05 if pidfd is None else left))
    finally:
        if pidfd is not None:
            os.close(pidfd)


def serve() -> None:
    """Warm up, say so, then run each request in a forked child until the input ends."""
    fd_in, fd_out = os.dup(PROTOCOL_IN), os.dup(PROTOCOL_OUT)
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    os.dup2(2, 1)                            # a stray print goes to the log, never to the protocol
    signal.signal(signal.SIGINT, signal.SIG_IGN)      # Ctrl-C is the campaign's; the worker ends this
    warm()
    send(fd_out, {'ready': True})
    lines = Lines(fd_in)
    while True:
        req = lines.read()
        if req is None:
            os._exit(0)                       # the worker went: nothing to flush, no interpreter teardown
        sys.stdout.flush()
        sys.stderr.flush()
        server = os.getpid()
        pid = os.fork()
        if pid == 0:
            _child(req, (fd_in, fd_out), server)
        send(fd_out, {'pid': pid})
        ended = _wait(pid, lines)
        if ended is None:
            os._exit(0)
        send(fd_out, {'status': ended[0], 'cpu_s': round(ended[1], 3)})


if __name__ == '__main__':
    serve()
