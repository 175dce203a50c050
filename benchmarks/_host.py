"""The host's own speed at the time of a benchmark, printed beside its figures.

This 2-core VM's speed moves with its host: the same code takes up to ~2x the CPU seconds from
one quarter of an hour to the next, and memory a process touches for the first time can cost
~20 ms per MB (a Firecracker guest with free-page reporting: pages the guest freed a few
seconds earlier have been handed back to the host, which must supply them again).  A figure
is read with these two numbers of the same minutes (docs/SCENARIOS.md, "Offline speed").
"""
from __future__ import annotations

import time

#: iterations of the CPU probe: ~0.35-0.45 s in this VM's fast phases, 0.8-1.2 s in its slow
CPU_PROBE_ITERATIONS = 5_000_000
# the loop as module-level code (its variables in a dict, as in a script): the same loop with
# local variables took 0.22-0.43 s in slow and fast minutes alike, this one 0.77-0.94 s in a
# slow phase and 0.35-0.40 s in a fast one (2026-12-21), and the earlier figures in the docs
# are of this form
_PROBE = compile('s = 0\nfor i in range(n):\n    s += i\n', '<cpu probe>', 'exec')
#: megabytes the memory probe touches (the size of the demo's recording)
MEMORY_PROBE_MB = 64


def cpu_probe_s() -> float:
    """Wall seconds of a plain Python loop (:data:`CPU_PROBE_ITERATIONS` additions to a
    module-level variable).
    """
    namespace = {'n': CPU_PROBE_ITERATIONS}
    t = time.perf_counter()
    exec(_PROBE, namespace)             # noqa: S102  (our own constant code)
    return time.perf_counter() - t


def memory_probe_s() -> float:
    """Wall seconds to allocate and write :data:`MEMORY_PROBE_MB` of fresh memory.  (It frees
    that memory again: the next process may reuse those pages cheaply, so it is run after the
    measurements, not before.)
    """
    import numpy as np
    t = time.perf_counter()
    a = np.empty(MEMORY_PROBE_MB << 17)            # float64: 8 bytes each
    a[:] = 1.0
    dt = time.perf_counter() - t
    del a
    return dt


def host_line(memory: bool = False) -> str:
    """One line: the CPU probe (and with ``memory`` the memory probe) now."""
    loop = f'{CPU_PROBE_ITERATIONS // 1_000_000}M-iteration Python loop'
    text = f'host: {loop} {cpu_probe_s():.2f} s'
    if memory:
        text += (f'; first touch of {MEMORY_PROBE_MB} MB {memory_probe_s():.2f} s '
                 f'(~{MEMORY_PROBE_MB * 0.02:.1f} s when the host has reclaimed the free pages)')
    return text
