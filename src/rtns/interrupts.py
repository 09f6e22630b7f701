"""Hold Ctrl-C and SIGTERM back over work that a signal must not break off in the middle."""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager
from typing import Iterator


@contextmanager
def signals_held() -> Iterator[None]:
    """Run the block with SIGINT and SIGTERM deferred, then deliver any that came to the handlers as they were.

    For importing C extensions and for numba compiling or loading the kernels: a signal inside an extension's
    initialisation breaks its import (and the interpreter then dies of the signal even when the error is
    handled), and one inside numba's compiler leaves it half-built. Outside the main thread, where Python
    cannot set handlers (a Dask worker's), the block runs as it is."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    held = {signum: signal.signal(signum, lambda number, _frame: pending.append(number))
            for signum in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for signum, handler in held.items():
            signal.signal(signum, handler)
        for signum in dict.fromkeys(pending):
            signal.raise_signal(signum)
