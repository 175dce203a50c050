"""On-disk numba caching that also follows the source files a compiled function calls into.

numba's ``cache=True`` invalidates a function's cache only when *its own* source file changes.
A compiled function that calls njit code from other files (the rotor loop calling the bearing
kernels) would silently keep running the old callee code after those files were edited.
:func:`njit_cached` adds the SHA-256 of the named dependency files to the cache index key, so an
edit of any of them makes the next process recompile (and cache) a fresh version.

No function cached here may take another compiled function (a dispatcher) as an argument: such
signatures are what made numba 0.68 raise ``ReferenceError: underlying object has vanished``
when a cache index written by another process was loaded (docs/ROTOR.md, "Hot path").

Compiles shared between processes: a process that misses the cache of such a function while
another process is compiling that same function (an ``flock`` held on ``<cache
name>.compiling`` beside numba's index) waits for it and loads its result instead of compiling
it a second time (:data:`WAIT_S` at most).  So the live rig's warm-up processes split the cold
compile between the two cores, and the simulator started beside them loads what they compile
(:func:`reserve`: a warm-up holds the markers of what it will compile from its start).
"""
from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import time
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
            # held while this function is compiled (see the module docstring)
            self._marker = os.path.join(self._cache_path,
                                        f'{self._impl.filename_base}.compiling')

        def _index_key(self, sig, codegen):
            return super()._index_key(sig, codegen) + (self._deps,)

        def load_overload(self, sig, target_context):
            data = super().load_overload(sig, target_context)
            if data is not None or self._marker in _HELD:
                return data
            end = time.monotonic() + WAIT_S
            while not _hold(self._marker):
                if time.monotonic() > end:
                    return None             # waited long enough: compile it here too
                time.sleep(0.05)            # another process compiles it: wait for its result
            # ours now; the other process may have saved it meanwhile
            data = super().load_overload(sig, target_context)
            if data is not None:
                _release(self._marker)
            return data

        def save_overload(self, sig, data):
            try:
                super().save_overload(sig, data)
            finally:
                _release(self._marker)
except ImportError:                                 # pragma: no cover - other numba layout
    _DepsFunctionCache = None

#: longest wait [s] for another process's compile of the same function before compiling it here
WAIT_S = 240.0
#: compile markers this process holds: path -> open file descriptor (its flock)
_HELD: dict[str, int] = {}


def _hold(marker: str) -> bool:
    """Take the compile marker ``marker`` (exclusive flock, not waiting): True when this process
    holds it now, also when it cannot be created (nothing to share then: compile here).
    """
    if marker in _HELD:
        return True
    try:
        os.makedirs(os.path.dirname(marker), exist_ok=True)
        fd = os.open(marker, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError:                 # read-only cache folder: no sharing
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return False                # another process holds it
    _HELD[marker] = fd
    return True


def _release(marker: str) -> None:
    fd = _HELD.pop(marker, None)
    if fd is not None:
        os.close(fd)                # closing drops the flock; the (empty) file stays


def has_index(dispatcher, matching=None) -> bool:
    """True if the ``njit_cached`` function ``dispatcher`` has a cache index on disk with
    entries for its current source (it was compiled here before: most likely a cache hit);
    ``matching(argument_types) -> bool``: only entries whose signature it accepts count.
    """
    cache_file = getattr(getattr(dispatcher, '_cache', None), '_cache_file', None)
    try:        # numba's index reader: {} if missing, or written for another source stamp
        keys = cache_file._load_index()
        # a key is (argument types, target, ...): _DepsFunctionCache._index_key
        return any(matching is None or matching(key[0]) for key in keys)
    except Exception:               # noqa: BLE001 unreadable, or another numba layout
        return False


@contextlib.contextmanager
def reserve(*dispatchers, matching=None):
    """Hold the compile markers of those of ``dispatchers`` (``njit_cached`` functions) that
    have no cache index yet (a fresh install; ``matching``: no entry it accepts, as
    :func:`has_index`), for the block: another process that misses their cache meanwhile waits
    until this one compiled them.  A warm-up that will compile them takes them at its start,
    so a process started beside it does not begin the same compile before the warm-up gets
    there.  (With an index, most likely a hit, nothing is held: the others load it
    themselves.)
    """
    held = []
    for d in dispatchers:
        cache = getattr(d, '_cache', None)
        marker = getattr(cache, '_marker', None)
        if marker is None or marker in _HELD or has_index(d, matching):
            continue
        if _hold(marker) and marker in _HELD:
            held.append(marker)
    try:
        yield
    finally:
        for m in held:
            _release(m)


@contextlib.contextmanager
def claim(dispatcher):
    """Hold the compile marker of ``dispatcher`` (an ``njit_cached`` function) for the block if
    it has no cache index and no process holds the marker: yields True then (this process is
    to compile it now; another that misses it meanwhile waits and loads it), else False
    (compiled before, being compiled by another process, or not such a function).
    """
    marker = getattr(getattr(dispatcher, '_cache', None), '_marker', None)
    mine = (marker is not None and marker not in _HELD and not has_index(dispatcher)
            and _hold(marker) and marker in _HELD)
    try:
        yield mine
    finally:
        if mine:
            _release(marker)


def njit_cached(*dep_files, **options):
    """``numba.njit(cache=True, **options)`` whose cache is also keyed on ``dep_files``."""
    def deco(py_func):
        disp = njit(cache=True, **options)(py_func)
        if _DepsFunctionCache is not None and hasattr(disp, '_cache'):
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

#: Options of a small per-step helper that its callers get inlined: compiled once as a function
#: of its own and marked ``alwaysinline`` for LLVM (numba's ``forceinline``), which inlines it
#: into every caller when the callers' modules are linked.  numba's own ``inline='always'``
#: instead deep-copies the helper's IR into each call site and types and lowers it there again:
#: for the Newmark step (a dozen such sites, some nested) that was 60 % of its compile, and
#: the helper could not be compiled beforehand by another process (docs/ROTOR.md "Cold start").
INLINE = {'forceinline': True}

#: Options of a function with exactly one compiled caller that is never run on its own (the
#: Newmark step, called only by its block loop): numba inlines its IR into that caller, so it
#: is typed as part of the caller and optimised and emitted once, in the caller's module.
#: Compiled as an :data:`INLINE` function of its own, LLVM optimised and emitted it first by
#: itself and then again inside the loop (a cold start's serial chain 25.1 -> 21.5 G
#: instructions, docs/ROTOR.md "Cold start").  Only for one call site: numba copies the IR
#: into every caller.
IN_CALLER = {'inline': 'always'}
