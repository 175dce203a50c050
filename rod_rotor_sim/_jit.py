"""On-disk numba caching that also follows the source files a compiled function calls into.

numba's ``cache=True`` invalidates a function's cache only when *its own* source file changes.
A compiled function that calls njit code from other files (the rotor loop calling the bearing
kernels) would silently keep running the old callee code after those files were edited.
:func:`njit_cached` adds the SHA-256 of the named dependency files to the cache index key, so an
edit of any of them makes the next process recompile (and cache) a fresh version.

No function cached here may take another compiled function (a dispatcher) as an argument: such
signatures are what made numba 0.68 raise ``ReferenceError: underlying object has vanished``
when a cache index written by another process was loaded (docs/ROTOR.md, "Hot path").
"""
from __future__ import annotations

import hashlib
from pathlib import Path

from numba import njit


def source_fingerprint(*files) -> str:
    """SHA-256 over the contents of ``files`` (paths), in the given order."""
    h = hashlib.sha256()
    for f in files:
        h.update(Path(f).read_bytes())
    return h.hexdigest()


try:
    from numba.core.caching import FunctionCache as _FunctionCache

    class _DepsFunctionCache(_FunctionCache):
        """numba's per-function cache with the dependency fingerprint in the index key."""

        def __init__(self, py_func, deps: str):
            super().__init__(py_func)
            self._deps = deps

        def _index_key(self, sig, codegen):
            return super()._index_key(sig, codegen) + (self._deps,)
except ImportError:                                 # pragma: no cover - other numba layout
    _DepsFunctionCache = None


def njit_cached(*dep_files, **options):
    """``numba.njit(cache=True, **options)`` whose cache is also keyed on ``dep_files``."""
    def deco(py_func):
        disp = njit(cache=True, **options)(py_func)
        if dep_files and _DepsFunctionCache is not None and hasattr(disp, '_cache'):
            disp._cache = _DepsFunctionCache(py_func, source_fingerprint(*dep_files))
        return disp
    return deco


#: Options of the hot kernels (the Newmark loop and the film forces it calls): compiled without
#: numba's reference counting.  With it, every call passing arrays (the bearing ``pack`` tuple
#: is seven) did an atomic incref/decref per array: a third of the step time under ``perf``.
#: Such functions must not allocate (their scratch comes from the caller); numba refuses to
#: compile one that does.  ``_nrt`` is numba's own target option (pinned numba, see
#: docs/ROTOR.md "Hot path").
HOT = {'_nrt': False}
