"""The kernel warm-ups of the live rig's cold start (docs/ROTOR.md "Cold start"): what each of
the two processes compiles, their progress lines, and how the rig shows them while it waits.
No compile here (the split is checked with recording stand-ins; a cold compile is ~20 CPU-s).
"""
from __future__ import annotations

import contextlib
import subprocess
import sys
import types

from rod_rotor_sim.scenario import live


class _Recorder:
    """Stands for a compiled function: records that (and by which list) it was called."""

    def __init__(self, name, calls):
        self.name, self.calls = name, calls

    def __call__(self, *args):
        self.calls.append(self.name)
        return 0.0, 0.0


def _called(monkeypatch, pedestal):
    from rod_rotor_sim.bearing import _dispatch as D
    from rod_rotor_sim.rotor import _kernels as K
    from rod_rotor_sim.rotor import _kernels_ped as KP
    calls = []
    for mod in (K, KP, D):
        for name in dir(mod):
            if hasattr(getattr(mod, name), 'py_func'):        # a numba dispatcher
                monkeypatch.setattr(mod, name, _Recorder(f'{mod.__name__}.{name}', calls))
    film, step = live._leaf_calls(pedestal, 'fast')
    got = []
    for part in (film, step):
        calls.clear()
        live._run_calls(part)
        got.append(list(calls))
    return got


def test_the_two_warm_ups_split_the_steps_helpers_without_overlap(monkeypatch):
    from rod_rotor_sim.rotor import _kernels as K
    k = 'rod_rotor_sim.rotor._kernels.'
    # every helper LLVM inlines into the rigid step is compiled beforehand by one of them
    # (numba would otherwise compile it inside the step's own, serial, compile)
    inline = {k + name for name in dir(K)
              if getattr(getattr(K, name), 'targetoptions', {}).get('forceinline')}
    assert inline, 'no forceinline helpers found'
    film, step = _called(monkeypatch, pedestal=False)
    assert not set(film) & set(step)
    assert inline <= set(film) | set(step), inline - set(film) - set(step)
    # the journal force's chain and the rotor's force terms in the film process, the step
    # matrix and the film Jacobian in the step's
    assert {k + '_station', k + '_force_rotor', k + '_station_fd_jacobian',
            k + '_journal_forces_jac'} <= set(film)
    assert {k + '_condense', k + '_film_jacobian'} <= set(step)
    # no film entry point from Python: compiled so before its callers, it made the step that
    # inlines them 7-9 % dearer per step (docs/ROTOR.md "Cold start")
    assert not {n for n in film + step if n.startswith('rod_rotor_sim.bearing.')}
    # run_block's own leaves too, so that its compile only loads them
    assert {k + '_track_contacts', k + '_residual_acc'} <= set(film)
    assert {k + 'step_size', k + 'speed_profile'} <= set(step)
    # neither waits for the other: the step part starts with the film Jacobian, the film
    # part does everything else before what needs it (the tangent predictor's journal
    # forces); among it the support's force (the step's first callee, after its callees):
    # the step's process loads it instead of compiling it at the head of its serial chain
    assert step[0] == k + '_film_jacobian'
    at = film.index(k + '_journal_forces_jac')
    assert {k + '_force_rigid', k + '_track_contacts', k + '_residual_acc'} <= set(film[:at])
    assert film.index(k + '_force_rigid') > film.index(k + '_force_rotor')


def test_the_support_force_is_the_film_warm_ups_the_step_the_steps(monkeypatch):
    # each warm-up holds the compile marker of the entry point it compiles from its start (a
    # simulator started beside them waits for it): film the support's force, step run_block,
    # each in the variant the rotor's faults plan needs first
    held, steps = [], []
    real = live._reserve_entry

    def reserve(pedestal, model, name, faulted=False):
        held.append((reserve.group, pedestal, name, faulted))
        return contextlib.nullcontext()
    monkeypatch.setattr(live, '_reserve_entry', reserve)
    monkeypatch.setattr(live, '_run_calls', lambda calls: None)
    monkeypatch.setattr(live, '_nice', lambda inc: None)
    import rod_rotor_sim.analysis.classify as classify
    import rod_rotor_sim.nodes._resample_kernel as resample
    from rod_rotor_sim.nodes.sim_core import SimulatorCore
    monkeypatch.setattr(classify, 'warm_up', lambda: None)
    monkeypatch.setattr(resample, 'warm_up', lambda: None)
    monkeypatch.setattr(SimulatorCore, 'warm_step',
                        staticmethod(lambda values: steps.append(values)))
    for plan, faulted in (('off', False), ('start', True), ('later', False)):
        held.clear()
        steps.clear()
        for group, fn in (('film', live.warm_up_film), ('step', live.warm_up)):
            reserve.group = group
            fn(None, 'fast', 'pedestal', faults=plan)
        assert held == [('film', True, 'force', faulted), ('step', True, 'run_block', faulted)]
        # a step with a fault on: from the start, or after the first (in the background)
        bowed = [v.get('bow.disk_1.magnitude', 0.0) > 0.0 for v in steps]
        assert bowed == {'off': [False], 'start': [True], 'later': [False, True]}[plan]
    for pedestal in (False, True):      # each names a compiled entry point of that support
        for name in ('force', 'run_block'):
            with real(pedestal, 'fast', name):
                pass


def test_a_warm_up_takes_the_other_lists_end_until_it_meets_work_done_or_under_way(
        monkeypatch):
    # the two lists end about together whichever process runs faster (_jit.claim: each
    # function compiled once)
    from functools import partial

    from rod_rotor_sim import _jit
    got = []

    class Kernel:
        def __init__(self, name):
            self.name = name

        def __call__(self):
            got.append(self.name)
    free = {'d', 'e'}           # not started by the list's own process
    monkeypatch.setattr(_jit, 'claim', lambda f: contextlib.nullcontext(f.name in free))
    live._take_from_the_end([partial(Kernel(name)) for name in 'abcde'])
    assert got == ['e', 'd']


def test_the_fault_plan_of_the_shipped_scenarios():
    # the rig's warm-ups compile the step with the fault terms only for a rotor that needs it
    from rod_rotor_sim.scenario.timeline import load_scenario
    plans = {name: live.fault_plan(load_scenario(name)) for name in
             ('demo', 'misalignment', 'shaft_bow', 'breathing_joint', 'joint_loosening')}
    assert plans == {'demo': 'off', 'misalignment': 'start', 'shaft_bow': 'later',
                     'breathing_joint': 'later', 'joint_loosening': 'off'}
    rig = live.Rig('.', 'x.mcap', faults='later')
    cmd = rig.warmup_command()
    assert cmd[cmd.index('--faults') + 1] == 'later'
    cmd = live.Rig('.', 'x.mcap').warmup_command()
    assert cmd[cmd.index('--faults') + 1] == 'off'


def test_the_pedestal_warm_ups_call_no_numba_inlined_helper(monkeypatch):
    # inline='always' helpers are inlined into their callers' IR: a standalone compile of
    # one is work for nothing
    from rod_rotor_sim.rotor import _kernels_ped as KP
    numba_inlined = {f'rod_rotor_sim.rotor._kernels_ped.{name}' for name in dir(KP)
                     if getattr(getattr(KP, name), 'targetoptions', {}).get('inline')
                     == 'always'}
    assert numba_inlined
    film, step = _called(monkeypatch, pedestal=True)
    assert film and step and not set(film) & set(step)
    kp = 'rod_rotor_sim.rotor._kernels_ped.'
    assert film.index(kp + '_force_ped') > film.index(kp + '_looseness')     # its callee
    # the pedestal step's own helpers (LLVM-inlined), beforehand: not in its serial compile
    assert {kp + name for name in ('_journal_forces_jac_ped', '_factor_journals_ped',
                                   '_solve_step_ped')} <= set(film + step)
    assert film[-1] == kp + '_journal_forces_jac_ped'       # it needs the film Jacobian
    assert not numba_inlined & set(film + step)


def _warmup_proc(tmp_path, name, script):
    (tmp_path / 'logs').mkdir(exist_ok=True)
    out = open(tmp_path / 'logs' / f'{name}.log', 'w')
    return subprocess.Popen([sys.executable, '-c', script], stdout=out,
                            stderr=subprocess.STDOUT)


def test_the_rig_shows_each_warm_up_line_once_and_only_whole_lines(tmp_path):
    rig = live.Rig(tmp_path, tmp_path / 'x.mcap')
    script = ("import sys, time\n"
              "print('warmup: stage one', flush=True); time.sleep(0.3)\n"
              "sys.stdout.write('warmup: stage'); sys.stdout.flush(); time.sleep(0.3)\n"
              "print(' two', flush=True); time.sleep(0.2)\n"
              "print('warmup: done')\n")
    rig.warm = {'warmup': _warmup_proc(tmp_path, 'warmup', script),
                'warmup-film': _warmup_proc(tmp_path, 'warmup-film',
                                            'import sys; sys.exit(3)')}
    shown = []
    polls = 0
    while rig._warm_news(shown.append):
        polls += 1
    assert polls > 0
    assert [s for s in shown if s.startswith('warmup:')] == [
        'warmup: stage one', 'warmup: stage two', 'warmup: done']
    failed = [s for s in shown if s.startswith('warmup-film failed')]
    assert len(failed) == 1 and 'exit 3' in failed[0]
    assert not rig._warm_news(shown.append) and len(shown) == 4     # nothing again


def test_warmup_prints_a_line_per_stage(monkeypatch, capsys):
    from rod_rotor_sim.cli import warmup

    def fake(config, model, support, *, faults, nice_tail, progress):
        assert nice_tail == warmup.NICE_TAIL and faults == 'off'
        progress('the film force')
        progress('the step')
        return 'fast'
    monkeypatch.setattr(live, 'warm_up', fake)
    monkeypatch.setattr(live, 'warm_up_film', fake)
    for group, tag in (('film', 'warmup-film'), ('all', 'warmup')):
        args = types.SimpleNamespace(bearing=None, config=None, support=None, group=group,
                                     faults='off', quiet=False)
        assert warmup.run(args) == 0
        lines = capsys.readouterr().out.splitlines()
        assert len(lines) == 3
        assert lines[0].startswith(f'{tag}: the film force compiled or loaded (')
        assert lines[1].startswith(f'{tag}: the step compiled or loaded (')
        assert lines[2].startswith('warmup: fast ')
    args.quiet = True
    assert warmup.run(args) == 0 and capsys.readouterr().out == ''


def test_nice_tail_is_off_by_default():
    # an in-process caller (bench_scenario) must not lower its own priority
    import inspect
    for fn in (live.warm_up, live.warm_up_film):
        assert inspect.signature(fn).parameters['nice_tail'].default == 0
