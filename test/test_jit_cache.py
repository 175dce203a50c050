"""``_jit.njit_cached`` against the numba internals it subclasses (numba is pinned; these tests
fail when an upgrade changes them).

``_jit`` replaces a dispatcher's ``_cache`` by a subclass of ``numba.core.caching.
FunctionCache`` whose ``_index_key(sig, codegen)`` appends the dependency fingerprint.  If numba
renamed the class or the method, changed their signatures, or stopped consulting
``dispatcher._cache`` when it compiles, caching would silently fall back to numba's own key and
a process would keep running stale callee code after a dependency file was edited.
"""
from __future__ import annotations

import inspect
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from rod_rotor_sim import _jit

ROOT = Path(__file__).resolve().parents[1]


def test_the_numba_internals_njit_cached_relies_on_exist():
    from numba.core import caching
    from numba.core.dispatcher import Dispatcher
    assert _jit._DepsFunctionCache is not None, 'numba.core.caching.FunctionCache is gone'
    assert issubclass(_jit._DepsFunctionCache, caching.FunctionCache)
    assert list(inspect.signature(caching.FunctionCache.__init__).parameters) == [
        'self', 'py_func']
    assert list(inspect.signature(caching.FunctionCache._index_key).parameters) == [
        'self', 'sig', 'codegen']
    # the dispatcher compiles through self._cache (load_overload / save_overload)
    src = inspect.getsource(Dispatcher)
    assert 'self._cache.load_overload(' in src and 'self._cache.save_overload(' in src
    for name in ('load_overload', 'save_overload', 'cache_path'):
        assert hasattr(caching.FunctionCache, name), name


def _plus_one_keyed_on(tmp_path):
    """(a dependency file, ``x + 1`` compiled with the cache keyed on it)."""
    dep = tmp_path / 'dep.py'
    dep.write_text('X = 1\n')

    def plus_one(x):
        return x + 1

    return dep, _jit.njit_cached(dep, **_jit.HOT)(plus_one)


def test_njit_cached_installs_the_keyed_cache_and_the_key_ends_with_the_fingerprint(tmp_path):
    dep, disp = _plus_one_keyed_on(tmp_path)
    assert isinstance(disp._cache, _jit._DepsFunctionCache)
    assert disp(1.5) == 2.5
    sig = disp.signatures[0]
    key = disp._cache._index_key(sig, disp.targetctx.codegen())
    assert key[-1] == _jit.source_fingerprint(dep)
    # numba's own part of the key (signature, target, bytecode hashes) is kept before it
    base = super(_jit._DepsFunctionCache, disp._cache)._index_key(sig, disp.targetctx.codegen())
    assert key[:-1] == base


def test_has_index_counts_only_the_signatures_matching_accepts(tmp_path):
    # the rig's cache check and reserve per bearing pack family (scenario.live)
    import numba
    _dep, disp = _plus_one_keyed_on(tmp_path)
    assert disp(1.5) == 2.5
    assert _jit.has_index(disp)
    assert _jit.has_index(disp, lambda types: numba.float64 in types)
    assert not _jit.has_index(disp, lambda types: numba.int64 in types)


# A module with a cached function whose dependency is another file; each run is a new process
# (numba's in-memory state gone) printing the dispatcher's cache hits and misses.
MODULE = '''
from rod_rotor_sim._jit import HOT, njit_cached

DEP = __file__.replace('kern.py', 'dep.py')


@njit_cached(DEP, **HOT)
def twice(x):
    return 2.0 * x
'''
PROBE = '''
import json, sys
sys.path.insert(0, sys.argv[1])
import kern
value = kern.twice(1.25)
sig = kern.twice.signatures[0]
print(json.dumps({'value': value, 'hits': kern.twice.stats.cache_hits[sig],
                  'misses': kern.twice.stats.cache_misses[sig]}))
'''


def _run_script(script: str, folder: Path, cache: Path):
    """``script`` in a fresh interpreter on ``folder`` with numba's cache in ``cache``:
    its last line of output, decoded as JSON.
    """
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(ROOT))
    res = subprocess.run([sys.executable, '-c', script, str(folder)], capture_output=True,
                         text=True, env=env, cwd=folder, timeout=120)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.strip().splitlines()[-1])


def _probe(folder: Path, cache: Path) -> dict:
    return _run_script(PROBE, folder, cache)


@pytest.mark.timeout(300)
def test_a_cached_function_is_loaded_from_disk_and_a_dependency_edit_recompiles(tmp_path):
    src = tmp_path / 'src'
    src.mkdir()
    (src / 'kern.py').write_text(textwrap.dedent(MODULE))
    (src / 'dep.py').write_text('# dependency, version 1\n')
    cache = tmp_path / 'cache'
    first = _probe(src, cache)
    assert first == {'value': 2.5, 'hits': 0, 'misses': 1}           # compiled and saved
    assert list(cache.rglob('*.nbi')) and list(cache.rglob('*.nbc'))
    second = _probe(src, cache)
    assert second == {'value': 2.5, 'hits': 1, 'misses': 0}          # loaded from the cache
    (src / 'dep.py').write_text('# dependency, version 2\n')         # the callee file edited
    third = _probe(src, cache)
    assert third == {'value': 2.5, 'hits': 0, 'misses': 1}           # recompiled
    assert _probe(src, cache) == {'value': 2.5, 'hits': 1, 'misses': 0}


# Process A reserves the function's compile marker (_jit.reserve: what a warm-up does at its
# start), waits until process B has checked that the marker is held and is about to call the
# function, then compiles it.  B must wait for A and load A's result instead of compiling it.
HOLDER = '''
import sys, time
from pathlib import Path
sys.path.insert(0, sys.argv[1])
import kern
from rod_rotor_sim import _jit
ready = Path(sys.argv[2])
with _jit.reserve(kern.twice):
    print('held', flush=True)
    end = time.monotonic() + 60.0
    while not ready.exists() and time.monotonic() < end:
        time.sleep(0.02)
    time.sleep(1.0)             # B is inside its call by now, waiting or (if broken) compiling
    kern.twice(1.25)
print('compiled', kern.twice.stats.cache_misses[kern.twice.signatures[0]], flush=True)
'''
WAITER = '''
import fcntl, json, os, sys
from pathlib import Path
sys.path.insert(0, sys.argv[1])
import kern
marker = kern.twice._cache._marker
fd = os.open(marker, os.O_RDONLY)
try:                            # held by the other process?
    fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    held = False
except OSError:
    held = True
os.close(fd)
Path(sys.argv[2]).write_text('ready')
value = kern.twice(1.25)
sig = kern.twice.signatures[0]
print(json.dumps({'held': held, 'value': value, 'hits': kern.twice.stats.cache_hits[sig],
                  'misses': kern.twice.stats.cache_misses[sig]}))
'''


@pytest.mark.timeout(300)
def test_a_process_waits_for_another_compiling_the_same_function_and_loads_it(tmp_path):
    src = tmp_path / 'src'
    src.mkdir()
    (src / 'kern.py').write_text(textwrap.dedent(MODULE))
    (src / 'dep.py').write_text('# dependency\n')
    ready = tmp_path / 'ready'
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / 'cache'), PYTHONPATH=str(ROOT))
    holder = subprocess.Popen([sys.executable, '-c', HOLDER, str(src), str(ready)], env=env,
                              cwd=src, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == 'held'
        res = subprocess.run([sys.executable, '-c', WAITER, str(src), str(ready)],
                             capture_output=True, text=True, env=env, cwd=src, timeout=120)
        assert res.returncode == 0, res.stderr
        out = json.loads(res.stdout.strip().splitlines()[-1])
        assert holder.stdout.readline().strip() == 'compiled 1'     # A compiled it, once
    finally:
        holder.kill()
        holder.wait()
    # B saw the marker held when it called, and loaded A's result (no compile of its own)
    assert out == {'held': True, 'value': 2.5, 'hits': 1, 'misses': 0}


CLAIM = '''
import json, sys
sys.path.insert(0, sys.argv[1])
import kern
from rod_rotor_sim import _jit
out = []
with _jit.claim(kern.twice) as mine:
    out.append(mine)                # no cache index, the marker free: this process's now
    with _jit.claim(kern.twice) as again:
        out.append(again)           # held (here): not claimed twice
    kern.twice(1.25)
out.append(_jit._HELD == {})        # released after the block
with _jit.claim(kern.twice) as after:
    out.append(after)               # compiled: nothing to claim
with _jit.claim(len) as other:
    out.append(other)               # not an njit_cached function
print(json.dumps(out))
'''


@pytest.mark.timeout(300)
def test_a_warm_up_claims_only_what_is_not_compiled_nor_held(tmp_path):
    # _jit.claim: how one warm-up takes the not yet started end of the other's list
    src = tmp_path / 'src'
    src.mkdir()
    (src / 'kern.py').write_text(textwrap.dedent(MODULE))
    (src / 'dep.py').write_text('# dependency\n')
    assert _run_script(CLAIM, src, tmp_path / 'cache') == [True, False, True, False, False]


def test_a_released_compile_marker_is_free_again(tmp_path):
    marker = str(tmp_path / 'f.compiling')
    assert _jit._hold(marker) and marker in _jit._HELD
    _jit._release(marker)
    assert marker not in _jit._HELD and os.path.exists(marker)   # the file stays, unlocked
    assert _jit._hold(marker)                                    # free again
    _jit._release(marker)


def test_the_steps_helpers_are_inlined_by_llvm_not_by_numba():
    # numba's inline='always' re-types and re-lowers a helper at every call site (most of
    # the step's compile); forceinline compiles it once and LLVM inlines it
    from rod_rotor_sim.rotor import _kernels as K
    for name in ('_station', '_force_rotor', '_journal_forces_jac', '_film_jacobian',
                 '_factor_journals', '_solve_step'):
        opts = getattr(K, name).targetoptions
        assert opts.get('forceinline') is True, name
        assert opts.get('inline', 'never') == 'never', name
        assert isinstance(getattr(K, name)._cache, _jit._DepsFunctionCache), name


def test_the_newmark_steps_are_compiled_only_as_part_of_their_loop():
    # numba inlines a step's IR into its block loop (_jit.IN_CALLER): not compiled, optimised
    # and emitted as a function of its own first (docs/ROTOR.md "Cold start"); numba copies
    # the IR into every caller, so each has exactly one call site
    import inspect

    from rod_rotor_sim.rotor import _kernels as K
    from rod_rotor_sim.rotor import _kernels_ped as KP
    for mod, step, loop in ((K, '_newmark_step', 'run_block'),
                            (KP, '_newmark_step_ped', 'run_block_ped')):
        opts = getattr(mod, step).targetoptions
        assert opts.get('inline') == 'always' and not opts.get('forceinline'), step
        source = inspect.getsource(mod)
        assert source.count(f'{step}(') == 2, step         # its definition and one call
        assert f'{step}(' in inspect.getsource(getattr(mod, loop).py_func), step


RIGID_START = """
import json
from rod_rotor_sim.params import load_config
from rod_rotor_sim.rotor import Simulation
from rod_rotor_sim.rotor import _kernels_ped as KP
sim = Simulation(load_config('config/paper_rotor.yaml'), initial_state='static')
sim.advance(4)
print(json.dumps({name: len(getattr(KP, name).signatures)
                  for name in ('force', '_force_ped', '_force_rigid')}))
"""


def test_a_rigid_support_start_compiles_no_pedestal_force():
    # the generic force (and with it the pedestals' _force_ped) is off the rigid start: the
    # static equilibrium and the step call _force_rigid (a cold start's serial compile chain,
    # docs/ROTOR.md "Cold start"); a fresh process sees what this start itself called or typed
    res = subprocess.run([sys.executable, '-c', RIGID_START], capture_output=True, text=True,
                         cwd=ROOT, timeout=600)
    assert res.returncode == 0, res.stderr
    n = json.loads(res.stdout.strip().splitlines()[-1])
    assert n['force'] == 0 and n['_force_ped'] == 0
    assert n['_force_rigid'] == 1         # the static equilibrium's call from Python


def test_the_rigs_warm_ups_compile_for_the_scenarios_support_model(tmp_path):
    from rod_rotor_sim.scenario.live import Rig
    ped = Rig(tmp_path, tmp_path / 'x.mcap', sim_params=['support.model:=pedestal'])
    rigid = Rig(tmp_path, tmp_path / 'x.mcap', sim_params=['bearing.clearance:=1e-4'])
    for group in ('film', 'all'):
        cmd = ped.warmup_command(group)
        assert cmd[cmd.index('--support') + 1] == 'pedestal'
        assert '--support' not in rigid.warmup_command(group)


TABLE_FAMILY = """
import json
from rod_rotor_sim.bearing import _dispatch as D
from rod_rotor_sim.bearing import _kernels as BK
from rod_rotor_sim.bearing import fast, make_packed
mid, pack = make_packed('none', 1.0)        # the table family's pack (fast's types)
D.packed_force(mid, 0.1, 0.2, 0.01, 0.02, pack)
D.packed_force_jac(mid, 0.1, 0.2, 0.01, 0.02, pack)
print(json.dumps({f.__name__: len(f.signatures) for f in (
    BK.short_rt, BK.long_rt, BK.paper_rt, fast.fast_rt, fast.fast_xy_jac)}))
"""


@pytest.mark.timeout(300)
def test_the_table_familys_film_entry_points_compile_no_analytic_film(tmp_path):
    # the default film's compile leaves the analytic films out (the other branch is pruned
    # before typing: a third of a cold start's compile, docs/ROTOR.md "Cold start"); an empty
    # cache, so that this process compiles (a loaded caller types no callee)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / 'cache'), PYTHONPATH=str(ROOT))
    res = subprocess.run([sys.executable, '-c', TABLE_FAMILY], capture_output=True, text=True,
                         env=env, cwd=ROOT, timeout=280)
    assert res.returncode == 0, res.stderr
    n = json.loads(res.stdout.strip().splitlines()[-1])
    assert n == {'short_rt': 0, 'long_rt': 0, 'paper_rt': 0, 'fast_rt': 1, 'fast_xy_jac': 1}


FAULT_FREE = """
import json
import numpy as np
from rod_rotor_sim.rotor import _kernels as K
par, q = np.zeros(K.N_PAR), np.zeros(K.N)
K._force_rotor(q, q, 1.0, 0.0, 0.0, q, par, q.copy(), None)       # a rotor without faults
terms = (K._bow, K._coupling, K._breathing)
n = [[len(f.signatures) for f in terms]]
K._force_rotor(q, q, 1.0, 0.0, 0.0, q, par, q.copy(), par)        # one with a fault on
n.append([len(f.signatures) for f in terms])
print(json.dumps(n))
"""


@pytest.mark.timeout(300)
def test_a_rotor_without_faults_compiles_no_fault_terms(tmp_path):
    # faults=None: the branch is pruned before typing (docs/ROTOR.md "Cold start", third
    # pass); an empty cache, so that this process compiles (a loaded caller types no callee)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / 'cache'), PYTHONPATH=str(ROOT))
    res = subprocess.run([sys.executable, '-c', FAULT_FREE], capture_output=True, text=True,
                         env=env, cwd=ROOT, timeout=280)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout.strip().splitlines()[-1]) == [[0, 0, 0], [1, 1, 1]]


def test_the_compiled_forces_faults_argument():
    # par when a rotor fault is on (the force reads its slots there), else None
    import numpy as np

    from rod_rotor_sim.rotor import _kernels as K
    from rod_rotor_sim.rotor import faults
    par = np.zeros(K.N_PAR)
    assert faults.active(par) is None
    for flag in (K.P_BOW_ON, K.P_MIS_ON, K.P_CR_MODEL):
        on = par.copy()
        on[flag] = 1.0
        assert faults.active(on) is on
