"""A second thread for array work that releases the GIL: numpy's partitions and sorts, the
compiled loops (ctypes releases it during a call).

The work is split in two shares of rows or samples: the calling thread does one, one helper
thread (kept for the process's life) the other, so that both cores of the machine work on
one envelope.  Each share's results depend on its own rows or samples only, so a split never
changes a result.  Measured on this 2-core machine: the percentiles' partition of 45 rows of
10,000 float32 entries 7.9 ms on one thread, 4.2 ms split so (two helper threads and a
waiting caller gave no gain: 7.6 ms).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

# below this many entries in all, handing a share over costs about what it saves
SPLIT_MIN_ENTRIES = 100_000


@functools.cache
def _helper() -> ThreadPoolExecutor:
    """The helper thread, started on first use."""
    return ThreadPoolExecutor(1, thread_name_prefix="hump-helper")


def split(work: Callable[[int, int], object], size: int, entries: int, blocks: int = 1) -> None:
    """``work(lo, hi)`` over ``range(size)`` [rows or samples] in two shares, one on the
    helper thread and one on this, when the work covers at least :data:`SPLIT_MIN_ENTRIES`
    ``entries`` [-] and each share is not empty; else in one call here.  With ``blocks``
    (``size`` laid out as that many equal blocks, say the samples of two targets stacked,
    whose costs differ), each share takes half of every block: this thread the first halves,
    the helper the second.  A share's error is raised here, after both shares have ended."""
    block = size // blocks
    if block < 2 or entries < SPLIT_MIN_ENTRIES or block * blocks != size:
        work(0, size)
        return

    def halves(second: bool) -> None:
        for start in range(0, size, block):
            mid = start + block // 2
            if second:
                work(mid, start + block)
            else:
                work(start, mid)

    other = _helper().submit(halves, True)
    try:
        halves(False)
    finally:
        other.result()
