"""Python's cyclic garbage collector around work that builds long-lived objects.

A collection walks every object the collector tracks; one of the oldest generation walks them
all.  While a process imports numba and loads its kernels (~150,000 objects) or a summary
decodes a recording into tuples it keeps, the collections find next to no garbage: measured on
the offline demo command, 4 full collections (0.05-0.13 s each) and ~450 young ones, 0.4-0.5 s
of its serial start-up and read-back.  Bottom layer: imports nothing of the project.
"""
from __future__ import annotations

import contextlib
import gc


@contextlib.contextmanager
def collector_paused(freeze: bool = True):
    """No cyclic collection inside the block; with ``freeze``, what is alive at its end is moved
    out of later collections (``gc.freeze``: reference counting still frees what is dropped;
    :func:`collect_frozen_again` hands it back).  The collector's former state is restored.
    """
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if freeze:
            gc.freeze()
        if was:
            gc.enable()


def collect_frozen_again() -> None:
    """Give the objects frozen so far back to the collector (a long-lived process -- a data
    set worker, a test session -- that ran a scenario keeps collecting what was alive then).
    """
    gc.unfreeze()
