"""A plotting process forked when a command starts: it imports matplotlib while the command builds, runs
and saves, then draws the saved run folder's figures (``SimResult.load`` + ``save_plots``). The import
(about 0.4 s) then costs no wall time on a machine with two cores. Each PNG is written atomically; a
worker that fails, or cannot be forked, leaves the figures to the command's own process (the files are
the same)."""
from __future__ import annotations

import json
import os
import sys
import threading
from pathlib import Path


class PlotWorker:
    def __init__(self, pid: int, fd: int):
        self.pid, self.fd = pid, fd

    @classmethod
    def start(cls) -> "PlotWorker | None":
        """Fork the worker (None when this process runs threads, cannot fork, or $ELGEN_PLOT_WORKER=0)."""
        if os.environ.get("ELGEN_PLOT_WORKER", "1") == "0" or not hasattr(os, "fork") \
                or (os.cpu_count() or 1) < 2 or threading.active_count() != 1:
            return None
        try:
            r, w = os.pipe()
        except OSError:
            return None
        sys.stdout.flush()
        sys.stderr.flush()
        try:
            pid = os.fork()
        except OSError:
            os.close(r)
            os.close(w)
            return None
        if pid:
            os.close(r)
            return cls(pid, w)
        os.close(w)
        _serve(r)                                   # never returns

    def draw(self, folder: Path, which: str) -> bool:
        """Ask the worker for ``folder``'s figures and wait; whether they were all written."""
        try:
            os.write(self.fd, (json.dumps({"folder": str(folder), "which": which}) + "\n").encode())
        except OSError:
            pass
        return self._wait() == 0

    def cancel(self) -> None:
        """Nothing to draw: the worker exits."""
        self._wait()

    def _wait(self) -> int:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1
        if self.pid <= 0:
            return 1
        try:
            _, status = os.waitpid(self.pid, 0)
        except ChildProcessError:
            status = 1 << 8
        self.pid = -1
        return os.WEXITSTATUS(status) if os.WIFEXITED(status) else 1


def _serve(fd: int) -> None:
    code = 1
    try:
        import matplotlib.backends.backend_agg  # noqa: F401
        import matplotlib.figure  # noqa: F401
        from ..sim.plots import plan, save_plots
        from ..sim.result import SimResult
        with os.fdopen(fd, "rb") as fh:
            line = fh.readline()
        if not line:
            code = 0                                # cancelled
        else:
            req = json.loads(line)
            folder = Path(req["folder"])
            res = SimResult.load(folder)
            save_plots(res, folder, req["which"])
            code = 0 if all((folder / name).is_file() for name, _ in plan(res, req["which"])) else 1
    except BaseException:
        code = 1
    finally:
        os._exit(code)
