"""Keep Python's garbage collector from pausing the control loop for tens of milliseconds.

Once numba has compiled or loaded the IK loop the process holds 130,000-230,000 objects, and a
full collection walks all of them: 45 ms after a cached load, about 100 ms after a fresh compile
(measured on a 2-vCPU guest, idle). The collector runs one whenever enough new objects survive,
so an 8 s demo met three of them, 14-62 ms each, mid-loop: missed cycles and, on a busy machine, a
100 ms bus watchdog tripped between arming it and reading it back (the servos stop and the session
ends). Collecting once before the servos' clock starts and freezing what survives
(`gc.freeze`) leaves later collections only the objects made since, a fraction of a millisecond.
"""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator

__all__ = ["heap_frozen"]


@contextlib.contextmanager
def heap_frozen() -> Iterator[None]:
    """Collect now, freeze the survivors for the block, and unfreeze them after it.

    Unfreezing matters where one process runs many sessions (tests, notebooks): objects frozen
    here that die later are only reclaimed once they are back in the collector's generations.
    """
    gc.collect()
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()
