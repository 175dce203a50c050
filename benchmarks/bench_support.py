"""Cost per step of the bearing pedestals (``support.model: pedestal``, docs/MODEL.md 14)
against the rigid supports, measured in the same run.

Run: ``python -m benchmarks.bench_support [--quick]``.  Each round runs the rigid rotor and each
pedestal variant in pairs (the order alternating from round to round, so that load changes and
cache warmth between the two cancel); the ratio is the median over the rounds of (CPU time per
step, pedestal)/(CPU time per step, rigid) with the quartiles beside it, for
``Simulation.advance`` (what a caller pays: the compiled loop and the block's arrays) and for
the compiled loop alone (``_kernels.run_block`` and ``_kernels_ped.run_block_ped``).  Beside
them the ratio of the compiled loop's user-space instructions per step (Linux perf counter of
this thread, ``perf_event_open``; "n/a" where the kernel refuses it): on a machine shared with
other jobs the CPU-time ratios move by several per cent with the load, the instruction count
does not.  Settings: the shipped defaults (fast film, tangent, 120 steps/rev), wbar 1.18,
kernels loaded first.
"""
from __future__ import annotations

import argparse
import ctypes
import fcntl
import os
import platform
import struct
import time

import numpy as np

from rod_rotor_sim.params import load_config
from rod_rotor_sim.rotor import Simulation

CFG = 'config/paper_rotor.yaml'
#: the support variants benchmarked against rigid supports
VARIANTS = {
    'pedestal (defaults: 100 kg, 1e8 N/m)': {'support.model': 'pedestal'},
    'pedestal, hold-down tight (k_c 2e8, gap 0)': {
        'support.model': 'pedestal', 'support.looseness_stiffness': 2e8},
    'looseness scenario, 60 um free play (1800 rpm)': {
        'support.model': 'pedestal', 'support.stiffness_x': 5e6, 'support.stiffness_y': 5e6,
        'support.damping_x': 1e3, 'support.damping_y': 1e3, 'support.looseness_stiffness': 2e8,
        'support.looseness_gap': 6e-5, 'speed_rpm': 1800.0},
    # the paper's explicit film against rigid supports' explicit film: the film on the light
    # housing is stiff for it, the step control refines most steps (MODEL.md 14.1)
    'pedestal, explicit force treatment (both)': {
        'support.model': 'pedestal', 'integration.force_treatment': 'explicit'},
}


def _sim(params, warm_revs=50):
    sim = Simulation(params, initial_state='static')
    sim.advance(warm_revs * sim.steps_per_rev)         # past the start transient
    return sim


def _advance_cost(sim, n):
    t0 = time.process_time()
    sim.advance(n)
    return (time.process_time() - t0) / n


class InstructionCounter:
    """User-space instructions retired by this thread (``perf_event_open``, x86-64/aarch64
    Linux); :attr:`ok` False where the counter cannot be opened (then :meth:`count` gives
    None).
    """

    _SYSCALL = {'x86_64': 298, 'aarch64': 241}
    _ENABLE, _DISABLE, _RESET = 0x2400, 0x2401, 0x2403

    def __init__(self):
        self.fd = -1
        nr = self._SYSCALL.get(platform.machine())
        if nr is None:
            return
        attr = bytearray(128)       # struct perf_event_attr (size 128, PERF_ATTR_SIZE_VER7)
        struct.pack_into('IIQ', attr, 0, 0, 128, 1)     # HARDWARE, size, INSTRUCTIONS
        # flags: disabled (bit 0), exclude_kernel (bit 5), exclude_hv (bit 6)
        struct.pack_into('Q', attr, 40, (1 << 0) | (1 << 5) | (1 << 6))
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            self.fd = libc.syscall(nr, ctypes.create_string_buffer(bytes(attr)), 0, -1, -1, 0)
        except (OSError, AttributeError):
            self.fd = -1

    @property
    def ok(self) -> bool:
        return self.fd >= 0

    def count(self, fn):
        """Instructions ``fn()`` took (None without a counter)."""
        if not self.ok:
            fn()
            return None
        fcntl.ioctl(self.fd, self._RESET, 0)
        fcntl.ioctl(self.fd, self._ENABLE, 0)
        fn()
        fcntl.ioctl(self.fd, self._DISABLE, 0)
        return struct.unpack('Q', os.read(self.fd, 8))[0]


def _kernel_cost(sim, n, counter):
    """(CPU s per step, instructions per step or None) of the compiled loop alone."""
    sim._alloc(n)
    t0 = time.process_time()
    ins = counter.count(lambda: sim._run(n, 0, n))
    return (time.process_time() - t0) / n, (None if ins is None else ins / n)


def support(quick=False, rounds=9):
    """Print and return {variant: (advance ratio, kernel ratio, instruction ratio or None)}
    (medians over the rounds).
    """
    revs = 100 if quick else 300
    counter = InstructionCounter()
    base = load_config(CFG)
    rpm = Simulation(base).scales.rpm_from_wbar(1.18)
    rows = []
    for name, upd in VARIANTS.items():
        p = base.with_updates({'speed_rpm': rpm, **upd})
        rigid = _sim(p.with_updates({'support.model': 'rigid'}))
        rows.append((name, rigid, _sim(p)))
    n = revs * rows[0][1].steps_per_rev
    res = {name: ([], [], [], [], []) for name, _, _ in rows}
    load0 = os.getloadavg()[0]
    for k in range(rounds):
        for name, rigid, ped in rows:
            adv, ker, us, ins, ipr = res[name]
            pair = (rigid, ped) if k % 2 == 0 else (ped, rigid)
            a = {id(s): _advance_cost(s, n) for s in pair}
            c = {id(s): _kernel_cost(s, n, counter) for s in pair}
            a_r, a_p = a[id(rigid)], a[id(ped)]
            (k_r, i_r), (k_p, i_p) = c[id(rigid)], c[id(ped)]
            adv.append(a_p / a_r)
            ker.append(k_p / k_r)
            us.append((a_r * 1e6, a_p * 1e6))
            if i_r is not None:
                ins.append(i_p / i_r)
                ipr.append((i_r, i_p))
    load1 = os.getloadavg()[0]
    print(f'\n== bearing supports: cost per step vs rigid supports, {n} steps per run, '
          f'{rounds} rounds of (rigid, pedestal) pairs (order alternating), CPU time '
          f'(process_time); load average {load0:.1f} -> {load1:.1f} on {os.cpu_count()} CPUs')
    print('| variant | us/step rigid, pedestal (median) | advance: ratio (quartiles) | '
          'compiled loop: ratio (quartiles) | instructions/step rigid, pedestal: ratio | '
          'step control |')
    print('|---|---|---|---|---|---|')
    out = {}
    for name, rigid, ped in rows:
        adv, ker, us, ins, ipr = (np.array(x) for x in res[name])
        qa = np.percentile(adv, [25, 50, 75])
        qk = np.percentile(ker, [25, 50, 75])
        sc = ped.step_control
        if len(ins):
            ri = float(np.median(ins))
            ic = (f'{np.median(ipr[:, 0]):.0f}, {np.median(ipr[:, 1]):.0f}: {ri:.3f}')
        else:
            ri, ic = None, 'n/a'
        out[name] = (qa[1], qk[1], ri)
        print(f'| {name} | {np.median(us[:, 0]):.2f}, {np.median(us[:, 1]):.2f} | '
              f'{qa[1]:.3f} ({qa[0]:.3f}-{qa[2]:.3f}) | {qk[1]:.3f} ({qk[0]:.3f}-{qk[2]:.3f}) '
              f'| {ic} | {sc["refined_steps"]} refined, peak {sc["peak_substeps"]} |',
              flush=True)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='shorter runs')
    args = ap.parse_args(argv)
    support(args.quick)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
