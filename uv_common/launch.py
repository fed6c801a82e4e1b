"""The console scripts' entry points: import a node's module, then run its ``main``.

Each package names its executables in its ``entry`` module with :func:`entry`.  A node module
imports numpy, scipy and numba (seconds on a first start), and a Ctrl-C that lands during those
imports would print a ``KeyboardInterrupt`` traceback; here it exits 0 quietly, as a Ctrl-C at any
later moment does (``uv_common.ros.spin_main``).  This module imports nothing heavy.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable


def run(module: str, ready: Callable[[], None] | None = None) -> None:
    """Import ``module`` and call its ``main()``; a Ctrl-C that lands during the import, or in
    ``main`` outside its own handling, exits 0.  ``ready`` (tests) is called first, inside that
    guard.
    """
    try:
        if ready is not None:
            ready()
        main = importlib.import_module(module).main
        main()
    except KeyboardInterrupt:
        sys.exit(0)


def entry(module: str) -> Callable[[], None]:
    """A console-script entry point that runs ``module``'s ``main`` behind a quiet Ctrl-C."""
    def run_module() -> None:
        run(module)
    run_module.__doc__ = f'``{module}.main`` behind a quiet Ctrl-C.'
    return run_module
