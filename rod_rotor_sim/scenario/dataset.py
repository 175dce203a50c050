"""Labelled fault data sets: thousands of scenarios played offline, as Dask tasks.

A **spec** (``datasets/*.yaml``, validated by :func:`load_spec` before anything runs) names a
base rotor (config, film, start settings), the operating conditions (steady speeds, run-ups,
coast-downs), the instrument background (probe noise and runout ranges), the fault classes of
:data:`FAULTS` with their severity ranges and case counts, a seed and the split rules.
:func:`sample_cases` draws every **case** from the seed alone (one generator per case,
``default_rng([seed, case_id])``): its class, severity, condition, speeds, baseline length and
split.  A case is one scenario (a healthy baseline then the fault, or the fault from the
start; :func:`case_scenario_doc`) played by the scenario engine's :func:`~.engine.play` on

* the array back-end (:func:`_array_backend`): the offline back-end with its recording taken
  out -- the simulator core (:class:`~rod_rotor_sim.nodes.sim_core.SimulatorCore`) stepped in
  simulation time with nothing else: the fast path; or
* with ``--mcap``, :class:`~.offline.OfflineBackend` (analyzer + the MCAP of the whole rig)
  with the same arrays taken from the same core outputs (:func:`_mcap_backend`).

Both step the core with the offline back-end's own stepping (chunks of
:data:`~.offline.CHUNK_S`), so the arrays are the same with and without ``--mcap`` (tested).
Per case the worker returns one Parquet file (:func:`case_table`: one row per shaft
revolution, keyphasor-aligned waveforms of every probe at
``samples_per_rev`` samples, speed, keyphasor time, labels) and its metadata; the client writes
it to a temporary name and renames it when complete, then writes the case's ``.json`` (with the
SHA-256 of the files) the same way.  A rerun verifies those checksums and skips finished cases
(:func:`build`).  At the end: ``manifest.parquet``/``manifest.csv`` (one row per case) and
``DATASET_CARD.md`` (docs/DATASETS.md).

Columns, units and label definitions: docs/DATASETS.md.
"""
from __future__ import annotations

import hashlib
import io
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import yaml

from rod_rotor_sim.params import ConfigError
from rod_rotor_sim.params.files import yaml_problem
from rod_rotor_sim.scenario.timeline import (NAME_RE, Phase, Scenario, ScenarioError,
                                             _closest, _NoAliasLoader, printable,
                                             scenario_from_doc)

FORMAT_VERSION = 1
MAX_SPEC_BYTES = 1 << 20
MAX_CASES = 100_000
MAX_CASE_S = 600.0              # simulated seconds of one case (phases + warm-up)
CONDITIONS = ('steady', 'runup', 'coastdown')
SPLITS = ('train', 'test', 'unseen')
# per-revolution channels: the X/Y proximity probes at the bearings (the probe model: gap
# change toward the probe incl. runout, noise, glitches) and the disks' true displacement
PROBE_CHANNELS = ('bearing_a_probe_x', 'bearing_a_probe_y', 'bearing_b_probe_x',
                  'bearing_b_probe_y')
DISK_CHANNELS = ('disk_1_x', 'disk_1_y', 'disk_2_x', 'disk_2_y')
CHANNELS = PROBE_CHANNELS + DISK_CHANNELS
SPEC_KEYS = {'name', 'description', 'seed', 'config', 'bearing', 'simulator', 'duration_s',
             'warmup_s', 'samples_per_rev', 'baseline_fraction', 'from_start_fraction',
             'conditions', 'probes', 'classes', 'split'}
CONDITION_KEYS = {'weight', 'speed_rpm', 'ramp_rpm_per_s'}
PROBE_KEYS = {'noise_v', 'runout_um', 'glitch_rate_hz'}
CLASS_KEYS = {'cases', 'severity', 'threshold_rpm'}
SPLIT_KEYS = {'test_fraction', 'unseen_fraction', 'unseen_speed_rpm', 'unseen_severity_top'}


@dataclass(frozen=True)
class FaultClass:
    """One fault class: its severity's meaning and unit, the default range, the conditions it
    can run under, and whether it can only be present from the start (a start-only parameter).
    """

    name: str
    severity: str                       # what the number is
    unit: str
    default: tuple[float, float] | None
    conditions: tuple[str, ...] = CONDITIONS
    from_start_only: bool = False
    speed_from_severity: bool = False   # the class sets the speed (steady only)


FAULTS = {f.name: f for f in (
    FaultClass('none', 'healthy: no fault', '', None),
    FaultClass('unbalance', 'relative growth of disk 1 unbalance eccentricity (e1 -> e1 (1 + s), '
               'its phase turned by a uniform -90..90 deg)', '1', (0.5, 2.0)),
    FaultClass('joint_loosening', 'fraction of the joint stiffness lost (contact.kb, contact.kr '
               '-> (1 - s) x)', '1', (0.3, 0.8)),
    FaultClass('rub', 'fraction of the free disk orbit radius cut by a seal at the disks '
               '(rub.seal_clearance = (1 - s) x the largest disk radius of a pre-run)', '1',
               (0.02, 0.08), conditions=('steady',), from_start_only=True),
    FaultClass('oil_whip', 'speed above the linear oil-film stability threshold, relative '
               '(speed = threshold_rpm (1 + s))', '1', (0.03, 0.12), conditions=('steady',),
               from_start_only=True, speed_from_severity=True),
    FaultClass('probe_noise', 'broadband noise on every probe (probes.noise_v)', 'V rms',
               (0.02, 0.1)),
    FaultClass('probe_runout', 'target runout of every probe (probes.runout_um)', 'um pk-pk',
               (8.0, 30.0)),
    FaultClass('probe_glitch', 'single-sample spikes of 2 V on every probe '
               '(probes.glitch_rate_hz)', '1/s', (2.0, 10.0)),
    FaultClass('shaft_bow', 'bow at both disks (bow.disk_j.magnitude), its angle uniform '
               '0..360 deg', 'um', (10.0, 40.0)),
    FaultClass('misalignment', 'parallel offset of the driver shaft at the coupling '
               '(misalignment.offset_x/y), its direction uniform 0..360 deg; needs '
               'misalignment.coupling_stiffness > 0 in simulator:', 'um', (50.0, 300.0)),
    FaultClass('breathing_joint', 'stiffness lost when the joint is fully open '
               '(breathing.model cosine, breathing.stiffness_loss), its angle uniform',
               '1', (0.05, 0.2)),
    # last: a class's index in FAULTS seeds its split, so the classes before keep theirs
    FaultClass('looseness', 'free play of the loose pedestal hold-down(s) about the rest '
               'position (support.looseness_gap; which pedestal: support.looseness_bearing); '
               'needs support.model pedestal and support.looseness_stiffness > 0 in '
               'simulator: (the tight hold-down of the healthy rig)', 'um', (30.0, 100.0)),
)}
OIL_WHIP_THRESHOLD_RPM = 3235.0     # the paper rotor's linear threshold (wbar 1.51, fast film)


def _schema_of(fault: str) -> tuple[str, ...]:
    """Parameters a class needs in the simulator's schema (a class whose parameters are not on
    this build is refused with that reason).
    """
    return {'shaft_bow': ('bow.disk_1.magnitude',),
            'misalignment': ('misalignment.offset_x',),
            'breathing_joint': ('breathing.stiffness_loss',),
            'rub': ('rub.seal_clearance',),
            'looseness': ('support.looseness_gap',)}.get(fault, ())


# ---------------------------------------------------------------------------- the spec
@dataclass
class DatasetSpec:
    """A validated spec (see the module docstring and docs/DATASETS.md, "The spec")."""

    name: str
    description: str
    seed: int
    config: str
    bearing: str | None
    simulator: dict
    duration_s: float
    warmup_s: float
    samples_per_rev: int
    baseline_fraction: tuple[float, float]
    from_start_fraction: float
    conditions: dict
    probes: dict
    classes: dict
    split: dict
    doc: dict = field(default_factory=dict)     # the validated document (hashed)
    path: Path | None = None

    @property
    def n_cases(self) -> int:
        return sum(c['cases'] for c in self.classes.values())

    @property
    def spec_hash(self) -> str:
        """SHA-256 of the validated spec and the format version (resume refuses another)."""
        text = json.dumps({'format': FORMAT_VERSION, 'spec': self.doc}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()


def dataset_dirs() -> list[Path]:
    """Where shipped specs live: the source tree, then the installed share dir."""
    return [Path(__file__).resolve().parents[2] / 'datasets',
            Path(sys.prefix) / 'share' / 'rod_rotor_sim' / 'datasets']


def find_spec(name) -> Path:
    """A spec by path, or a shipped one by name (``smoke`` or ``datasets/smoke.yaml``)."""
    p = Path(name).expanduser()
    if p.is_file():
        return p
    stem = p.name if p.suffix in ('.yaml', '.yml') else p.name + '.yaml'
    for d in dataset_dirs():
        if (d / stem).is_file():
            return d / stem
    shipped = sorted({f.stem for d in dataset_dirs() if d.is_dir() for f in d.glob('*.yaml')})
    raise ScenarioError(f'dataset spec {str(name)!r} not found{_closest(p.stem, shipped)}; '
                        'shipped: ' + ', '.join(shipped))


def load_spec(path) -> DatasetSpec:
    """Read and validate a spec file; raises :class:`ScenarioError` (exit 2) with the reason."""
    path = find_spec(path)
    try:
        if path.stat().st_size > MAX_SPEC_BYTES:
            raise ScenarioError(f'{path}: larger than {MAX_SPEC_BYTES} bytes')
        doc = yaml.load(path.read_text(), Loader=_NoAliasLoader)    # noqa: S506 safe loader
    except OSError as exc:
        raise ScenarioError(f'{path}: cannot read ({exc.strerror or exc})') from exc
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise ScenarioError(f'{path}: not a YAML dataset spec: '
                            f'{printable(yaml_problem(exc))}') from exc
    except RecursionError as exc:
        raise ScenarioError(f'{path}: nested too deeply') from exc
    return spec_from_doc(doc, path)


def _unknown(mapping, known, where):
    bad = sorted(set(map(str, mapping)) - set(known))
    if bad:
        raise ScenarioError(f'{where}: unknown key {printable(bad[0])!r}{_closest(bad[0], known)}')


def _number(value, where, lo=-math.inf, hi=math.inf, integer=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f'{where}: expected a number, got {printable(repr(value))}')
    if integer and int(value) != value:
        raise ScenarioError(f'{where}: expected a whole number, got {value!r}')
    if not lo <= value <= hi:
        raise ScenarioError(f'{where}: {value:g} is outside {lo:g} .. {hi:g}')
    return int(value) if integer else float(value)


def _range(value, where, lo=-math.inf, hi=math.inf) -> tuple[float, float]:
    """``[lo, hi]`` (or one number: a fixed value) within the given limits."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        v = _number(value, where, lo, hi)
        return (v, v)
    if not isinstance(value, list) or len(value) != 2:
        raise ScenarioError(f'{where}: expected [low, high] or a number')
    a, b = (_number(v, where, lo, hi) for v in value)
    if a > b:
        raise ScenarioError(f'{where}: low {a:g} > high {b:g}')
    return (a, b)


def _mapping(value, where) -> dict:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ScenarioError(f'{where}: expected a mapping')
    return value


def spec_from_doc(doc, path) -> DatasetSpec:
    """Validate a parsed spec document (``{'dataset': {...}}``); ``path`` names it."""
    path = Path(path)
    if not isinstance(doc, dict) or not isinstance(doc.get('dataset'), dict):
        raise ScenarioError(f'{path}: expected a mapping "dataset:" (docs/DATASETS.md)')
    unknown_top = sorted(set(map(str, doc)) - {'dataset'})
    if unknown_top:
        raise ScenarioError(f'{path}: unknown key {printable(unknown_top[0])!r} '
                            '(everything goes under dataset:)')
    body = doc['dataset']
    _unknown(body, SPEC_KEYS, path)
    name = str(body.get('name') or path.stem)
    if not NAME_RE.fullmatch(name):
        raise ScenarioError(f'{path}: name {printable(name)!r} must be a file name (letters, '
                            'digits, ".", "_", "-")')
    seed = _number(body.get('seed', 0), f'{path}: seed', 0, 2**31 - 1, integer=True)
    duration = _number(body.get('duration_s', 10.0), f'{path}: duration_s', 0.05, MAX_CASE_S)
    warmup = _number(body.get('warmup_s', 1.0), f'{path}: warmup_s', 0.0, MAX_CASE_S)
    spr = _number(body.get('samples_per_rev', 64), f'{path}: samples_per_rev', 8, 1024,
                  integer=True)
    base_frac = _range(body.get('baseline_fraction', [0.3, 0.5]), f'{path}: baseline_fraction',
                       0.0, 0.95)
    from_start = _number(body.get('from_start_fraction', 0.25), f'{path}: from_start_fraction',
                         0.0, 1.0)
    # the base rotor: checked as a scenario (names, ranges, start-only, config, bearing)
    simulator = dict(_mapping(body.get('simulator'), f'{path}: simulator'))
    base_doc = {'name': name, 'config': body.get('config', 'paper_rotor.yaml'),
                'simulator': dict(simulator), 'phases': [{'label': 'base', 'hold_s': 1.0}]}
    if body.get('bearing') is not None:
        base_doc['bearing'] = body['bearing']
    base = scenario_from_doc({'scenario': base_doc}, path)
    conditions = {}
    for cname, c in _mapping(body.get('conditions') or {'steady': {}},
                             f'{path}: conditions').items():
        where = f'{path}: conditions: {cname}'
        if cname not in CONDITIONS:
            raise ScenarioError(f'{path}: conditions: unknown condition {printable(cname)!r}'
                                f'{_closest(str(cname), CONDITIONS)}; one of '
                                + ', '.join(CONDITIONS))
        c = _mapping(c, where)
        _unknown(c, CONDITION_KEYS if cname != 'steady' else CONDITION_KEYS - {'ramp_rpm_per_s'},
                 where)
        conditions[cname] = {
            'weight': _number(c.get('weight', 1.0), f'{where}: weight', 0.0, 1e6),
            'speed_rpm': _range(c.get('speed_rpm', [1500.0, 3000.0]), f'{where}: speed_rpm',
                                1.0, 20000.0)}
        if cname != 'steady':
            conditions[cname]['ramp_rpm_per_s'] = _range(c.get('ramp_rpm_per_s', [100.0, 300.0]),
                                                         f'{where}: ramp_rpm_per_s', 1.0, 1e5)
    if not any(c['weight'] > 0 for c in conditions.values()):
        raise ScenarioError(f'{path}: conditions: every weight is 0')
    probes = {}
    pr = _mapping(body.get('probes'), f'{path}: probes')
    _unknown(pr, PROBE_KEYS, f'{path}: probes')
    probes['noise_v'] = _range(pr.get('noise_v', 0.0), f'{path}: probes: noise_v', 0.0, 10.0)
    probes['runout_um'] = _range(pr.get('runout_um', 0.0), f'{path}: probes: runout_um', 0.0,
                                 1000.0)
    probes['glitch_rate_hz'] = _range(pr.get('glitch_rate_hz', 0.0),
                                      f'{path}: probes: glitch_rate_hz', 0.0, 1000.0)
    from rod_rotor_sim.nodes.ros_params import simulator_specs
    specs = simulator_specs()
    raw_classes = _mapping(body.get('classes'), f'{path}: classes')
    if not raw_classes:
        raise ScenarioError(f'{path}: classes: expected at least one fault class '
                            f'({", ".join(FAULTS)})')
    classes = {}
    for cname, c in raw_classes.items():
        where = f'{path}: classes: {cname}'
        if cname not in FAULTS:
            raise ScenarioError(f'{path}: classes: unknown fault class {printable(cname)!r}'
                                f'{_closest(str(cname), FAULTS)}; known: ' + ', '.join(FAULTS))
        fc = FAULTS[cname]
        missing = [p for p in _schema_of(cname) if p not in specs]
        if missing:
            raise ScenarioError(f'{where}: this build has no parameter {missing[0]}')
        c = _mapping(c, where)
        _unknown(c, CLASS_KEYS if cname == 'oil_whip' else CLASS_KEYS - {'threshold_rpm'}, where)
        entry = {'cases': _number(c.get('cases', 1), f'{where}: cases', 0, MAX_CASES,
                                  integer=True)}
        if fc.default is not None:
            entry['severity'] = _range(c.get('severity', list(fc.default)),
                                       f'{where}: severity', 0.0, 1e6)
        elif 'severity' in c:
            raise ScenarioError(f'{where}: class none has no severity')
        if cname == 'oil_whip':
            entry['threshold_rpm'] = _number(c.get('threshold_rpm', OIL_WHIP_THRESHOLD_RPM),
                                             f'{where}: threshold_rpm', 1.0, 20000.0)
        if not any(conditions.get(k, {}).get('weight', 0) > 0 for k in fc.conditions):
            raise ScenarioError(f'{where}: runs only under {", ".join(fc.conditions)}, which '
                                'conditions: does not give')
        classes[cname] = entry
    n = sum(c['cases'] for c in classes.values())
    if not 0 < n <= MAX_CASES:
        raise ScenarioError(f'{path}: {n} cases; a data set has 1 .. {MAX_CASES}')
    if duration + warmup > MAX_CASE_S:
        raise ScenarioError(f'{path}: warmup_s + duration_s > {MAX_CASE_S:g} s')
    sp = _mapping(body.get('split'), f'{path}: split')
    _unknown(sp, SPLIT_KEYS, f'{path}: split')
    split = {'test_fraction': _number(sp.get('test_fraction', 0.2), f'{path}: split: '
                                      'test_fraction', 0.0, 0.9),
             'unseen_fraction': _number(sp.get('unseen_fraction', 0.2), f'{path}: split: '
                                        'unseen_fraction', 0.0, 0.9),
             'unseen_severity_top': _number(sp.get('unseen_severity_top', 0.25),
                                            f'{path}: split: unseen_severity_top', 0.0, 0.9)}
    band = sp.get('unseen_speed_rpm')
    split['unseen_speed_rpm'] = (None if band is None else
                                 _range(band, f'{path}: split: unseen_speed_rpm', 0.0, 20000.0))
    values = base_values(base)
    if 'misalignment' in classes and not values.get('misalignment.coupling_stiffness', 0.0) > 0:
        raise ScenarioError(f'{path}: classes: misalignment needs a coupling: set '
                            'misalignment.coupling_stiffness > 0 under simulator:')
    if 'looseness' in classes and not (values.get('support.model') == 'pedestal' and
                                       values.get('support.looseness_stiffness', 0.0) > 0):
        # every class runs on the same rig: the healthy one has the hold-down, tight
        raise ScenarioError(f'{path}: classes: looseness needs bearing pedestals with a '
                            'hold-down: set support.model: pedestal and '
                            'support.looseness_stiffness > 0 under simulator:')
    validated = {'name': name, 'description': str(body.get('description') or '').strip(),
                 'seed': seed, 'config': base.config or 'paper_rotor.yaml',
                 'bearing': base.bearing, 'simulator': dict(base.simulator),
                 'duration_s': duration, 'warmup_s': warmup, 'samples_per_rev': spr,
                 'baseline_fraction': list(base_frac), 'from_start_fraction': from_start,
                 'conditions': {k: {kk: list(vv) if isinstance(vv, tuple) else vv
                                    for kk, vv in v.items()} for k, v in conditions.items()},
                 'probes': {k: list(v) for k, v in probes.items()},
                 'classes': {k: {kk: list(vv) if isinstance(vv, tuple) else vv
                                 for kk, vv in v.items()} for k, v in classes.items()},
                 'split': {k: list(v) if isinstance(v, tuple) else v for k, v in split.items()}}
    spec = DatasetSpec(name=name, description=validated['description'], seed=seed,
                       config=validated['config'], bearing=base.bearing,
                       simulator=dict(base.simulator), duration_s=duration, warmup_s=warmup,
                       samples_per_rev=spr, baseline_fraction=base_frac,
                       from_start_fraction=from_start, conditions=conditions, probes=probes,
                       classes=classes, split=split, doc=validated, path=path)
    cases = sample_cases(spec)          # every draw must succeed before anything runs
    _check_cases(spec, cases, specs, path)
    return spec


# ---------------------------------------------------------------------------- values
_CONFIG_CACHE: dict = {}


def base_values(scenario: Scenario) -> dict:
    """The simulator's start values for ``scenario``, as the offline back-end computes them
    (schema defaults, the config file, the bearing, ``simulator:``), with the config file
    read once per process.
    """
    from rod_rotor_sim.nodes.ros_params import simulator_specs
    from rod_rotor_sim.params import load_config
    specs = simulator_specs()
    name = scenario.config or 'paper_rotor.yaml'
    if name not in _CONFIG_CACHE:
        config = load_config(name)
        _CONFIG_CACHE[name] = {k: v for k, v in config.values.items() if k in specs}
    values = {n: s.default for n, s in specs.items()}
    values.update(_CONFIG_CACHE[name])
    if scenario.bearing:
        values['bearing.model'] = scenario.bearing
    values.update(scenario.simulator)
    return {n: specs[n].validate(v) for n, v in values.items()}


# ---------------------------------------------------------------------------- sampling
def _draw(rng, lo: float, hi: float) -> float:
    return float(lo if hi <= lo else rng.uniform(lo, hi))


def _draw_outside(rng, lo, hi, band, inside: bool, where: str) -> float:
    """A uniform draw from [lo, hi] inside (or outside) ``band``; ScenarioError if empty."""
    if band is None:
        if inside:
            raise ScenarioError(f'{where}: no unseen speed band (split: unseen_speed_rpm)')
        return _draw(rng, lo, hi)
    a, b = band
    if inside:
        pieces = [(max(lo, a), min(hi, b))]
    else:
        pieces = [(lo, min(hi, a)), (max(lo, b), hi)]
    pieces = [(p, q) for p, q in pieces if q > p or (q == p and lo == hi)]
    widths = np.array([q - p for p, q in pieces], float)
    if not pieces:
        raise ScenarioError(f'{where}: [{lo:g}, {hi:g}] rpm has no room '
                            f'{"inside" if inside else "outside"} the unseen band [{a:g}, {b:g}]')
    k = int(rng.choice(len(pieces), p=widths / widths.sum())) if widths.sum() > 0 else 0
    return _draw(rng, *pieces[k])


def _severity(rng, rng_sev, top: float, unseen: bool) -> float:
    lo, hi = rng_sev
    cut = hi - top * (hi - lo)
    return _draw(rng, cut, hi) if unseen else _draw(rng, lo, cut if top > 0 else hi)


def sample_cases(spec: DatasetSpec) -> list[dict]:
    """Every case of the spec, drawn from the seed alone (the same list on any machine).

    Per class, ``round(cases * unseen_fraction)`` cases are "unseen": their speed inside
    ``unseen_speed_rpm`` or their severity in the top ``unseen_severity_top`` of the class's
    range (by the parity of the case's index in its class; classes whose speed is their
    severity or that have none use the one that applies); of the others
    ``round(n * test_fraction)`` are "test", the rest "train", and no train or test case draws
    a speed or severity in the held-out bands.
    """
    cases = []
    sp = spec.split
    cid = 0
    for cname, entry in spec.classes.items():
        fc = FAULTS[cname]
        n = entry['cases']
        perm = np.random.default_rng([spec.seed, 1_000_003, list(FAULTS).index(cname)])
        order = perm.permutation(n)
        n_unseen = int(round(n * sp['unseen_fraction']))
        n_test = int(round((n - n_unseen) * sp['test_fraction']))
        split_of = {}
        for rank, k in enumerate(order):
            split_of[int(k)] = ('unseen' if rank < n_unseen else
                                'test' if rank < n_unseen + n_test else 'train')
        for k in range(n):
            rng = np.random.default_rng([spec.seed, cid])
            where = f'{spec.path}: case {cid} ({cname})'
            split = split_of[k]
            unseen_by = None
            if split == 'unseen':
                can_speed = sp['unseen_speed_rpm'] is not None and not fc.speed_from_severity
                can_sev = fc.default is not None and sp['unseen_severity_top'] > 0
                if not (can_speed or can_sev):
                    raise ScenarioError(f'{spec.path}: split: class {cname} has no held-out '
                                        'speed band or severity to be unseen by (set '
                                        'unseen_speed_rpm or unseen_severity_top)')
                unseen_by = ('speed' if can_speed and (not can_sev or k % 2 == 0)
                             else 'severity')
            allowed = [c for c in fc.conditions if spec.conditions.get(c, {}).get('weight', 0)]
            w = np.array([spec.conditions[c]['weight'] for c in allowed], float)
            cond = allowed[int(rng.choice(len(allowed), p=w / w.sum()))]
            cs = spec.conditions[cond]
            severity = (0.0 if fc.default is None else
                        _severity(rng, entry['severity'], sp['unseen_severity_top'],
                                  unseen_by == 'severity'))
            band = sp['unseen_speed_rpm']
            ramp = 0.0
            if fc.speed_from_severity:
                s0 = s1 = entry['threshold_rpm'] * (1.0 + severity)
            elif cond == 'steady':
                s0 = s1 = _draw_outside(rng, *cs['speed_rpm'], band, unseen_by == 'speed', where)
            else:
                ramp = _draw(rng, *cs['ramp_rpm_per_s'])
                span = 0.2 * (cs['speed_rpm'][1] - cs['speed_rpm'][0])
                for _ in range(200):
                    # the higher speed decides "unseen by speed"; a train/test ramp never
                    # crosses the held-out band; a ramp spans >= 20 % of the range
                    hi = _draw_outside(rng, *cs['speed_rpm'], band, unseen_by == 'speed',
                                       where)
                    lo = _draw_outside(rng, cs['speed_rpm'][0], hi, band, False, where)
                    if hi - lo >= span and (unseen_by == 'speed' or band is None
                                            or not (lo < band[1] and hi > band[0])):
                        break
                else:
                    raise ScenarioError(f'{where}: cannot draw a {cond} outside the unseen '
                                        'speed band')
                s0, s1 = (lo, hi) if cond == 'runup' else (hi, lo)
            from_start = fc.from_start_only or (cname != 'none' and
                                                rng.random() < spec.from_start_fraction)
            baseline_s = (0.0 if from_start or cname == 'none'
                          else spec.duration_s * _draw(rng, *spec.baseline_fraction))
            extra = {'angle_deg': round(float(rng.uniform(0.0, 360.0)), 6),
                     'phase_shift_deg': round(float(rng.uniform(-90.0, 90.0)), 6)}
            cases.append({
                'case_id': cid, 'fault': cname, 'severity': round(severity, 9),
                'severity_unit': fc.unit, 'split': split, 'unseen_by': unseen_by or '',
                'condition': cond, 'speed_start_rpm': round(s0, 6),
                'speed_end_rpm': round(s1, 6), 'ramp_rpm_per_s': round(ramp, 6),
                'from_start': bool(from_start), 'baseline_s': round(baseline_s, 6),
                'duration_s': spec.duration_s, 'warmup_s': spec.warmup_s,
                'probe_noise_v': round(_draw(rng, *spec.probes['noise_v']), 9),
                'probe_runout_um': round(_draw(rng, *spec.probes['runout_um']), 6),
                'probe_seed': int(rng.integers(0, 2**31 - 1 - 10_000)), **extra,
                # drawn last: the draws before it do not depend on whether it is in the spec
                'probe_glitch_rate_hz': round(_draw(rng, *spec.probes['glitch_rate_hz']), 6)})
            cid += 1
    return cases


def _fault_changes(case: dict, values: dict) -> dict:
    """Absolute parameter values of a case's fault (from the base values ``values``)."""
    s, cname = case['severity'], case['fault']
    a = math.radians(case['angle_deg'])
    if cname == 'unbalance':
        return {'unbalance.disk_1.eccentricity': values['unbalance.disk_1.eccentricity']
                * (1.0 + s),
                'unbalance.disk_1.phase_deg': float(np.clip(values['unbalance.disk_1.phase_deg']
                                                            + case['phase_shift_deg'], -360,
                                                            360))}
    if cname == 'joint_loosening':
        return {'contact.kb': values['contact.kb'] * (1.0 - s),
                'contact.kr': values['contact.kr'] * (1.0 - s)}
    if cname == 'probe_noise':
        return {'probes.noise_v': s}
    if cname == 'probe_runout':
        return {'probes.runout_um': s}
    if cname == 'probe_glitch':
        return {'probes.glitch_rate_hz': s, 'probes.glitch_v': 2.0}
    if cname == 'shaft_bow':
        return {'bow.disk_1.magnitude': s * 1e-6, 'bow.disk_2.magnitude': s * 1e-6,
                'bow.disk_1.angle_deg': case['angle_deg'],
                'bow.disk_2.angle_deg': case['angle_deg']}
    if cname == 'misalignment':
        # from the base's driver position (0 on rigid supports; on pedestals a spec aligns it
        # with the sagged housing)
        return {'misalignment.offset_x': values['misalignment.offset_x']
                + s * 1e-6 * math.cos(a),
                'misalignment.offset_y': values['misalignment.offset_y']
                + s * 1e-6 * math.sin(a)}
    if cname == 'breathing_joint':
        return {'breathing.model': 'cosine', 'breathing.stiffness_loss': s,
                'breathing.angle_deg': case['angle_deg']}
    if cname == 'looseness':
        return {'support.looseness_gap': s * 1e-6}
    return {}     # none; rub (start-only, set by the worker's pre-run); oil_whip (speed)


def case_scenario_doc(spec: DatasetSpec, case: dict, values: dict,
                      seal_clearance: float | None = None) -> dict:
    """The scenario document of a case (``{'scenario': {...}}``, docs/SCENARIOS.md)."""
    sim = dict(spec.simulator)
    sim.update({'speed_rpm': case['speed_start_rpm'], 'probes.seed': case['probe_seed'],
                'probes.noise_v': case['probe_noise_v'],
                'probes.runout_um': case['probe_runout_um'],
                'probes.glitch_rate_hz': case['probe_glitch_rate_hz']})
    if case['ramp_rpm_per_s'] > 0:
        sim['speed_ramp_rpm_per_s'] = case['ramp_rpm_per_s']
    fault = _fault_changes(case, values)
    if case['fault'] == 'rub':
        sim['rub.seal_clearance'] = float(seal_clearance if seal_clearance is not None
                                          else 0.0)
    speed_set = ({'speed_rpm': case['speed_end_rpm']}
                 if case['speed_end_rpm'] != case['speed_start_rpm'] else {})
    unit = '' if case['severity_unit'] in ('', '1') else f' {case["severity_unit"]}'
    label = f'{case["fault"]} severity {case["severity"]:g}{unit}'
    if case['fault'] == 'none':
        phases = [{'label': 'healthy', 'fault': 'none', 'set': speed_set,
                   'wait_speed': False, 'hold_s': case['duration_s']}]
    elif case['from_start']:
        sim.update(fault)
        phases = [{'label': f'{label} (from the start)', 'fault': case['fault'],
                   'set': speed_set, 'wait_speed': False, 'hold_s': case['duration_s']}]
    else:
        phases = [{'label': 'healthy baseline', 'fault': 'none', 'set': speed_set,
                   'wait_speed': False, 'hold_s': case['baseline_s']},
                  {'label': label, 'fault': case['fault'], 'set': fault, 'wait_speed': False,
                   'hold_s': case['duration_s'] - case['baseline_s']}]
    body = {'name': f'{spec.name}-case{case["case_id"]:06d}',
            'description': f'data set {spec.name}, case {case["case_id"]}',
            'config': spec.config, 'simulator': sim, 'phases': phases}
    if spec.bearing:
        body['bearing'] = spec.bearing
    return {'scenario': body}


def _check_cases(spec: DatasetSpec, cases: list[dict], specs: dict, path) -> None:
    """Every case's values against the schema (cheap), and one full scenario check per
    (class, condition, from-start) kind (the loader's checks, ~30 ms each).
    """
    values = base_values(Scenario(name='base', description='', phases=[], config=spec.config,
                                  bearing=spec.bearing, simulator=spec.simulator))
    seen = set()
    for case in cases:
        doc = case_scenario_doc(spec, case, values, seal_clearance=1e-3)
        kind = (case['fault'], case['condition'], case['from_start'])
        if kind not in seen:
            seen.add(kind)
            scenario_from_doc(doc, Path(f'{path}: case {case["case_id"]}'))
            continue
        body = doc['scenario']
        try:
            for k, v in body['simulator'].items():
                specs[k].validate(v)
            for ph in body['phases']:
                for k, v in ph['set'].items():
                    specs[k].validate(v)
        except ConfigError as exc:
            raise ScenarioError(f'{path}: case {case["case_id"]} ({case["fault"]}): '
                                f'{exc}') from exc


def scenario_of(doc: dict) -> Scenario:
    """A :class:`Scenario` from a case document already checked by :func:`_check_cases`
    (built directly: the loader's full check costs ~30 ms a case).
    """
    body = doc['scenario']
    phases = [Phase(label=p['label'], fault=p['fault'], set=dict(p['set']),
                    wait_speed=p['wait_speed'], hold_s=float(p['hold_s']))
              for p in body['phases']]
    return Scenario(name=body['name'], description=body['description'], phases=phases,
                    config=body['config'], bearing=body.get('bearing'),
                    simulator=dict(body['simulator']))


# ---------------------------------------------------------------------------- per revolution
class RevolutionCutter:
    """Cuts the core's waveform rows into whole revolutions, keyphasor-aligned.

    Revolution ``n`` spans shaft angles ``mark + 2 pi [n, n + 1)``; its ``samples_per_rev``
    samples lie at ``mark + 2 pi (n + k / S)``, linearly interpolated in angle from the core's
    waveform rows (256 per revolution, cubic from the integration steps).  The bearing probes
    are read through probe models of their own (the core's settings, streams of their own
    seeded from ``probes.seed``), at those samples: a gap change toward the probe [um] incl.
    runout, noise and glitches.
    """

    def __init__(self, core, samples_per_rev: int, log_t0: float = 0.0):
        from rod_rotor_sim.nodes.probes import ProbePair
        from rod_rotor_sim.nodes.sim_core import WAVEFORM_FIELDS
        self.core = core
        self.S = int(samples_per_rev)
        self.mark = math.radians(core.values['keyphasor.mark_deg'])
        self.cols = {n: WAVEFORM_FIELDS.index(n) for n in WAVEFORM_FIELDS}
        self.probes = {s: ProbePair.from_params(core.values, seed_offset=7919 + i)
                       for i, s in enumerate(('bearing_a', 'bearing_b'))}
        self._rows: list[np.ndarray] = []
        self._next: int | None = None
        self.keyphasors: dict[int, float] = {}
        self.revs: list[dict] = []      # per revolution: n, t, t_end, arrays
        self.t0 = log_t0

    def push(self, out) -> None:
        for t_key, n in out.keyphasors:
            self.keyphasors[int(n)] = float(t_key)
        if not out.waveform:
            return
        self._rows.extend(out.waveform)
        data = np.vstack(self._rows)
        ang = data[:, self.cols['angle']]
        if self._next is None:
            self._next = math.ceil((ang[0] - self.mark) / (2 * math.pi) - 1e-12)
        last = math.floor((ang[-1] - self.mark) / (2 * math.pi)) - 1
        if last < self._next:
            self._rows = [data]
            return
        ns = np.arange(self._next, last + 1)
        targets = (self.mark + 2 * math.pi * (ns[:, None] + np.arange(self.S)[None, :]
                                              / self.S)).ravel()
        keep = np.concatenate(([True], np.diff(ang) > 0))   # strictly increasing angles
        a, d = ang[keep], data[keep]

        def col(name):
            return np.interp(targets, a, d[:, self.cols[name]]).reshape(len(ns), self.S)

        t = col('t')
        # keyphasor times of each revolution's start and end (the rig's, from the steps)
        tk = np.array([self.keyphasors.get(int(n), np.nan) for n in ns])
        tk1 = np.array([self.keyphasors.get(int(n) + 1, np.nan) for n in ns])
        period = tk1 - tk
        rows = {'n': ns, 't': t, 'tk': tk, 'tk1': tk1}
        # sample spacing [s] for the glitch rate (spikes per second -> per sample)
        fin = period[np.isfinite(period)]
        dt = float(fin.mean()) / self.S if len(fin) else 0.0
        for s, (cx, cy) in (('bearing_a', ('xA', 'yA')), ('bearing_b', ('xB', 'yB'))):
            pp, live = self.probes[s], self.core.probes[s]
            pp.noise_v, pp.runout_pp = live.noise_v, live.runout_pp
            pp.glitch_rate, pp.glitch_v = live.glitch_rate, live.glitch_v
            x, y = col(cx), col(cy)
            vx, vy = pp.voltages(x.ravel(), y.ravel(), targets, dt)
            # gap change toward the probe [um]: (V - V0) / sensitivity
            rows[f'{s}_probe_x'] = ((vx - pp.zero_voltage) / pp.sensitivity * 1e6
                                    ).reshape(len(ns), self.S)
            rows[f'{s}_probe_y'] = ((vy - pp.zero_voltage) / pp.sensitivity * 1e6
                                    ).reshape(len(ns), self.S)
        for s, (cx, cy) in (('disk_1', ('xO1', 'yO1')), ('disk_2', ('xO2', 'yO2'))):
            rows[f'{s}_x'] = col(cx) * 1e6
            rows[f'{s}_y'] = col(cy) * 1e6
        rows['contact'] = col('contact').mean(axis=1)
        for i, n in enumerate(ns):
            self.revs.append({k: v[i] for k, v in rows.items()})
        self._next = last + 1
        cut = np.searchsorted(ang, self.mark + 2 * math.pi * self._next) - 2
        self._rows = [data[max(cut, 0):]]


def _array_backend(scenario: Scenario, values: dict, samples_per_rev: int):
    """An ``engine.Backend`` that steps the simulator core alone (no analyzer, no MCAP) and
    cuts its waveform into revolutions: the fast path.

    It is the offline back-end with its recording taken out -- the same stepping
    (``_advance_to``, ``hold``, ``wait_speed``, ``set`` are the offline back-end's own: chunks of
    ``CHUNK_S``, phase changes at the same steps), so its arrays equal those of the ``--mcap``
    path, whatever that stepping becomes.
    """
    from rod_rotor_sim.nodes.ros_params import simulator_specs
    from rod_rotor_sim.scenario.offline import OfflineBackend

    class ArrayBackend(OfflineBackend):
        def start(self):
            from rod_rotor_sim.nodes.sim_core import SimulatorCore
            self.specs = simulator_specs()
            self.labels = []
            self.core = SimulatorCore(values)
            self.cutter = RevolutionCutter(self.core, samples_per_rev)
            self._advance_to(0.0)

        def _record(self, out):
            self.cutter.push(out)

        def _simulator_diagnostics(self, only_contact=False):
            pass                    # nothing is recorded

        def _parameter_event(self, changes):
            pass

        def label(self, values):
            self.labels.append(dict(values))

        def stop(self):
            return 0

    return ArrayBackend(scenario, None, log=lambda m: None)


def _mcap_backend(scenario, mcap_path, samples_per_rev):
    """The offline back-end (analyzer + MCAP) with a :class:`RevolutionCutter` on the same
    core outputs (it overrides the back-end's per-chunk ``_record`` to also cut them).
    """
    from rod_rotor_sim.scenario.offline import OfflineBackend

    class McapArrayBackend(OfflineBackend):
        def start(self):
            self.cutter = None
            self.labels = []
            super().start()

        def _record(self, out):
            if self.cutter is None:
                self.cutter = RevolutionCutter(self.core, samples_per_rev)
            self.cutter.push(out)
            super()._record(out)

        def label(self, values):
            self.labels.append(dict(values))
            super().label(values)

    # cases are the parallel unit: the analyzer stays in the case's process
    return McapArrayBackend(scenario, mcap_path, log=lambda m: None, parallel=False)


def case_table(case: dict, revs: list[dict], records: list[dict], samples_per_rev: int):
    """The per-revolution Parquet table of one case (columns: docs/DATASETS.md).

    A revolution is labelled with the phase in force at its start (keyphasor) time;
    ``transition`` marks the one that a phase change falls into; revolutions before the first
    phase (the warm-up) are not written.
    """
    import pyarrow as pa
    starts = [(r['start_sim_s'], r['phase'], r['fault'], r['end_sim_s']) for r in records]
    t0 = starts[0][0]
    t_end_case = records[-1]['end_sim_s']
    sel = [r for r in revs if r['tk'] >= t0 - 1e-9 and r['tk1'] <= t_end_case + 1e-9]
    ph_start = np.array([s[0] for s in starts])
    n = len(sel)
    t_start = np.array([r['tk'] for r in sel], float)
    t_key_end = np.array([r['tk1'] for r in sel], float)
    idx = np.searchsorted(ph_start, t_start + 1e-9, side='right') - 1
    nxt = np.append(ph_start[1:], np.inf)
    period = t_key_end - t_start
    phase = np.array([starts[i][1] for i in idx], np.int16)
    fault = [starts[i][2] for i in idx]
    sev = np.array([case['severity'] if f != 'none' else 0.0 for f in fault], np.float32)
    cols = {
        'case_id': pa.array(np.full(n, case['case_id'], np.int32)),
        'rev': pa.array(np.array([r['n'] for r in sel], np.int32)),
        't_s': pa.array(t_start),
        'period_s': pa.array(period),
        'speed_rpm': pa.array((60.0 / period).astype(np.float32)),
        'phase': pa.array(phase),
        'fault': pa.array(fault, pa.string()).dictionary_encode(),
        'severity': pa.array(sev),
        't_in_phase_s': pa.array((t_start - ph_start[idx]).astype(np.float32)),
        'transition': pa.array(t_key_end > nxt[idx] + 1e-9),
        'split': pa.array([case['split']] * n, pa.string()).dictionary_encode(),
        'contact': pa.array(np.array([r['contact'] for r in sel], np.float32)),
    }
    for ch in CHANNELS:
        flat = (np.concatenate([r[ch] for r in sel]).astype(np.float32) if n
                else np.zeros(0, np.float32))
        cols[ch] = pa.FixedSizeListArray.from_arrays(pa.array(flat), samples_per_rev)
    return pa.table(cols)


def _parquet_bytes(table) -> bytes:
    import pyarrow as pa
    import pyarrow.parquet as pq
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression='zstd', compression_level=3)
    return sink.getvalue().to_pybytes()


def _rub_seal(scenario: Scenario, values: dict, spec_doc: dict, severity: float) -> float:
    """Seal clearance of a rub case: ``(1 - severity)`` x the largest disk orbit radius of a
    pre-run without the seal (warm-up + 0.5 s at the case's start speed) [m].
    """
    be = _array_backend(scenario, values, 16)
    be.start()
    be.hold(spec_doc['warmup_s'] + 0.5, 'pre-run')
    last = be.cutter.revs[-10:]
    if not last:
        raise RuntimeError('the rub pre-run made no revolution (speed 0?)')
    r = max(float(np.max(np.hypot(v[f'{d}_x'], v[f'{d}_y']))) for v in last
            for d in ('disk_1', 'disk_2'))
    return (1.0 - severity) * r * 1e-6


def run_case(spec_doc: dict, case: dict, mcap: bool = False) -> dict:
    """Play one case; return ``{'meta': ..., 'parquet': bytes, 'mcap': bytes | None}``.

    A pure function of its arguments (the same bytes on any worker); the callers write.
    """
    from rod_rotor_sim.scenario.engine import play
    t_wall, t_cpu = time.monotonic(), time.process_time()
    spec = spec_from_validated(spec_doc)
    base = Scenario(name='base', description='', phases=[], config=spec.config,
                    bearing=spec.bearing, simulator=spec.simulator)
    values0 = base_values(base)
    seal = None
    if case['fault'] == 'rub':
        pre = scenario_of(case_scenario_doc(spec, case, values0, seal_clearance=0.0))
        seal = _rub_seal(pre, base_values(pre), spec_doc, case['severity'])
    doc = case_scenario_doc(spec, case, values0, seal_clearance=seal)
    scenario = scenario_of(doc)
    values = base_values(scenario)
    mcap_bytes = None
    be = None
    try:
        if mcap:
            import tempfile
            with tempfile.TemporaryDirectory(prefix='rrs-case-') as tmp:
                path = Path(tmp) / 'case.mcap'
                be = _mcap_backend(scenario, path, spec.samples_per_rev)
                be.start()
                try:
                    be.hold(spec.warmup_s, 'warm-up')
                    records = play(be, scenario, log=lambda m: None)
                finally:
                    be.stop()
                mcap_bytes = path.read_bytes()
        else:
            be = _array_backend(scenario, values, spec.samples_per_rev)
            be.start()
            be.hold(spec.warmup_s, 'warm-up')
            records = play(be, scenario, log=lambda m: None)
    except RuntimeError as exc:
        # a case the rotor cannot run (e.g. an asymmetric shaft inside its unstable speed
        # band diverges beyond what the self-healing retries can heal): recorded as failed,
        # deterministically, so a rerun does not try it again
        meta = {'case': case, 'scenario': doc, 'status': 'failed', 'error': str(exc),
                'phases': [], 'revolutions': 0, 'sim_s': be.sim_t if be and be.core else 0.0,
                'seal_clearance_m': seal, 'wall_s': time.monotonic() - t_wall}
        return {'meta': meta, 'parquet': None, 'mcap': None, 'rss_mb': _rss_mb(),
                'pid': os.getpid()}
    table = case_table(case, be.cutter.revs, records, spec.samples_per_rev)
    meta = {'case': case, 'scenario': doc, 'status': 'ok', 'phases': records,
            'revolutions': table.num_rows,
            'sim_s': spec.warmup_s + records[-1]['end_sim_s'] - records[0]['start_sim_s'],
            'seal_clearance_m': seal, 'wall_s': time.monotonic() - t_wall,
            'cpu_s': time.process_time() - t_cpu, 'contact_events': be.core.contact_events,
            'retries': be.core.retries}
    return {'meta': meta, 'parquet': _parquet_bytes(table), 'mcap': mcap_bytes,
            'rss_mb': _rss_mb(), 'pid': os.getpid()}


def _rss_mb() -> float:
    try:
        import psutil
        return psutil.Process().memory_info().rss / 2**20
    except (ImportError, OSError):
        return math.nan


def spec_from_validated(doc: dict) -> DatasetSpec:
    """A :class:`DatasetSpec` from its validated document (in a worker: no re-validation)."""
    def tup(v):
        return tuple(v) if isinstance(v, list) else v
    return DatasetSpec(
        name=doc['name'], description=doc['description'], seed=doc['seed'],
        config=doc['config'], bearing=doc['bearing'], simulator=dict(doc['simulator']),
        duration_s=doc['duration_s'], warmup_s=doc['warmup_s'],
        samples_per_rev=doc['samples_per_rev'], baseline_fraction=tup(doc['baseline_fraction']),
        from_start_fraction=doc['from_start_fraction'],
        conditions={k: {kk: tup(vv) for kk, vv in v.items()} for k, v in
                    doc['conditions'].items()},
        probes={k: tup(v) for k, v in doc['probes'].items()},
        classes={k: {kk: tup(vv) for kk, vv in v.items()} for k, v in doc['classes'].items()},
        split={k: tup(v) for k, v in doc['split'].items()}, doc=doc)


# ---------------------------------------------------------------------------- files
def sha256_file(path) -> str:
    h = hashlib.sha256()
    with open(path, 'rb') as f:
        for block in iter(lambda: f.read(1 << 20), b''):
            h.update(block)
    return h.hexdigest()


def _write_atomic(path: Path, data: bytes) -> None:
    """Write to a temporary name in the same folder, then rename (a kill leaves no part)."""
    tmp = path.with_name(f'.{path.name}.tmp-{os.getpid()}')
    with open(tmp, 'wb') as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def case_stem(case_id: int) -> str:
    return f'case_{case_id:06d}'


def case_done(out: Path, case: dict, mcap: bool) -> dict | None:
    """The finished case's metadata if its files are there and match their checksums and the
    case is the one the spec draws now; else None (it runs again).
    """
    stem = out / 'cases' / case_stem(case['case_id'])
    meta_path = stem.with_suffix('.json')
    try:
        meta = json.loads(meta_path.read_text())
        if meta.get('case') != json.loads(json.dumps(case)):
            return None
        if meta.get('status') == 'failed':
            return meta             # it fails the same way again (deterministic)
        if sha256_file(stem.with_suffix('.parquet')) != meta['sha256']:
            return None
        if mcap:
            if not meta.get('mcap_sha256'):
                return None
            if sha256_file(stem.with_suffix('.mcap')) != meta['mcap_sha256']:
                return None
        return meta
    except (OSError, ValueError, KeyError):
        return None


def _store(out: Path, result: dict) -> dict:
    meta = dict(result['meta'])
    stem = out / 'cases' / case_stem(meta['case']['case_id'])
    meta['file'], meta['sha256'] = '', ''
    if result['parquet'] is not None:
        _write_atomic(stem.with_suffix('.parquet'), result['parquet'])
        meta['file'] = f'cases/{stem.name}.parquet'
        meta['sha256'] = hashlib.sha256(result['parquet']).hexdigest()
    if result.get('mcap') is not None:
        _write_atomic(stem.with_suffix('.mcap'), result['mcap'])
        meta['mcap_file'] = f'cases/{stem.name}.mcap'
        meta['mcap_sha256'] = hashlib.sha256(result['mcap']).hexdigest()
    # the metadata last: a case counts as done only once it is there
    _write_atomic(stem.with_suffix('.json'), json.dumps(meta, indent=1, sort_keys=True).encode())
    return meta


def project_version() -> str:
    import rod_rotor_sim
    return str(getattr(rod_rotor_sim, '__version__', 'unknown'))


def _prepare_out(spec: DatasetSpec, out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise ScenarioError(f'--out {out}: exists and is not a folder')
    (out / 'cases').mkdir(parents=True, exist_ok=True)
    info_path = out / 'dataset.json'
    if info_path.exists():
        try:
            old = json.loads(info_path.read_text()).get('spec_hash')
        except (OSError, ValueError):
            old = None
        if old != spec.spec_hash:
            raise ScenarioError(f'--out {out}: holds a data set of another spec (hash '
                                f'{str(old)[:12]}, this one {spec.spec_hash[:12]}); choose '
                                'another folder')
        return
    _write_atomic(info_path, json.dumps({
        'name': spec.name, 'format_version': FORMAT_VERSION, 'spec_hash': spec.spec_hash,
        'project_version': project_version(), 'spec': spec.doc,
        'samples_per_rev': spec.samples_per_rev, 'channels': list(CHANNELS),
        'n_cases': spec.n_cases}, indent=1, sort_keys=True).encode())


# ---------------------------------------------------------------------------- running
class Progress:
    """A tqdm bar on a terminal (cases, cases/s, ETA), else one plain line every ``every``
    cases.
    """

    def __init__(self, total: int, initial: int, every: int, tty: bool | None = None,
                 stream=None):
        self.stream = stream or sys.stderr
        self.total, self.done, self.every = total, initial, max(1, every)
        self.t0 = time.monotonic()
        self.started = initial
        tty = self.stream.isatty() if tty is None else tty
        self.bar = None
        if tty:
            from tqdm import tqdm
            self.bar = tqdm(total=total, initial=initial, unit='case', desc='dataset',
                            file=self.stream, smoothing=0.1)

    def update(self) -> None:
        self.done += 1
        if self.bar is not None:
            self.bar.update(1)
            return
        if (self.done - self.started) % self.every == 0 or self.done == self.total:
            dt = time.monotonic() - self.t0
            rate = (self.done - self.started) / dt if dt > 0 else math.inf
            eta = (self.total - self.done) / rate if rate > 0 else math.inf
            print(f'dataset: {self.done}/{self.total} cases, {rate:.2f} cases/s, ETA '
                  f'{eta:.0f} s', file=self.stream, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _client(workers: int, scheduler: str | None):
    """A Dask client: an existing cluster (``scheduler``), or a LocalCluster of ``workers``
    single-threaded worker processes (one native thread each) that ends with the run.

    Local workers are forked (Linux) from this process once it has loaded the compiled rotor
    kernels (the caller runs a first case here): a worker then starts in well under a second
    and its first case costs what any other does, instead of loading the kernels from numba's
    disk cache for several CPU seconds each (measured: first case 1.9 CPU s spawned, 0.06 s
    forked); they end with this process (PR_SET_PDEATHSIG, as the sweep's pool workers).
    """
    import multiprocessing as mp

    import dask.config
    from dask.distributed import Client, LocalCluster
    if scheduler:
        return Client(scheduler), None
    from rod_rotor_sim._threads import limit_native_threads
    limit_native_threads()          # inherited by the worker processes
    method = 'fork' if 'fork' in mp.get_all_start_methods() else 'spawn'
    # the worker's statistical profiler samples every thread's stack every 10 ms (holding
    # the GIL): a cost to a compute-bound task, and nobody reads it here; the event-loop
    # tick is relaxed for the same reason.  The nannies hand this config to their workers.
    with dask.config.set({'distributed.worker.profile.enabled': False,
                          'distributed.admin.tick.interval': '200ms',
                          'distributed.worker.multiprocessing-method': method}):
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=40)
    client = Client(cluster)
    from rod_rotor_sim.analysis.sweep import worker_init
    client.run(worker_init)
    return client, cluster


def build(spec: DatasetSpec, out, *, workers: int | None = None, scheduler: str | None = None,
          mcap: bool = False, report_every: int | None = None, tty: bool | None = None,
          log: Callable[[str], None] = print, max_cases: int | None = None) -> dict:
    """Generate (or resume) the data set of ``spec`` in ``out``; returns a summary.

    ``workers=1`` without ``scheduler`` runs in this process; otherwise the cases are Dask
    tasks on a LocalCluster of ``workers`` processes (default: the cores) or on the cluster at
    ``scheduler`` (its workers need this package; the results come back to this process,
    which writes every file, so the workers need no shared folder).  ``max_cases`` stops after
    that many new cases (tests: an interrupted run).
    """
    out = Path(out)
    _prepare_out(spec, out)
    for stale in (out / 'cases').glob('.*.tmp-*'):     # what a killed run was writing
        stale.unlink(missing_ok=True)
    cases = sample_cases(spec)
    done = {}
    for case in cases:
        meta = case_done(out, case, mcap)
        if meta is not None:
            done[case['case_id']] = meta
    todo = [c for c in cases if c['case_id'] not in done]
    n_verified = len(done)
    if max_cases is not None:
        todo = todo[:max_cases]
    workers = workers or os.cpu_count() or 1
    where = (f'cluster {scheduler}' if scheduler else
             'this process' if workers <= 1 else f'{workers} local Dask workers')
    log(f'dataset {spec.name}: {len(cases)} cases ({len(done)} done and verified, '
        f'{len(todo)} to run) on {where}{", with MCAP" if mcap else ""}; spec '
        f'{spec.spec_hash[:12]}')
    wall0 = time.monotonic()
    sim_s, rss = 0.0, []
    bar = None

    def finished(res):
        nonlocal sim_s
        meta = _store(out, res)
        done[meta['case']['case_id']] = meta
        sim_s += meta['sim_s']
        rss.append((res['pid'], res['rss_mb']))
        if bar is not None:
            bar.update()

    try:
        local = scheduler is None
        if todo and local:
            # the first case here: it loads the kernels that forked local workers inherit
            first = run_case(spec.doc, todo[0], mcap)
        # the bar (tqdm starts a monitor thread) only once the workers are forked
        if todo and local and workers <= 1:
            bar = Progress(len(cases), len(done), report_every or max(1, len(cases) // 20), tty)
            finished(first)
            for case in todo[1:]:
                finished(run_case(spec.doc, case, mcap))
        elif todo:
            from dask.distributed import as_completed
            client, cluster = _client(workers, scheduler)
            bar = Progress(len(cases), len(done), report_every or max(1, len(cases) // 20), tty)
            try:
                rest = todo
                if local:
                    finished(first)
                    rest = todo[1:]
                futs = [client.submit(run_case, spec.doc, c, mcap, pure=False,
                                      key=f'rrs-case-{spec.spec_hash[:12]}-{c["case_id"]}')
                        for c in rest]
                for fut in as_completed(futs):
                    try:
                        res = fut.result()
                    except Exception as exc:     # a worker died (KilledWorker), a lost cluster
                        raise RuntimeError(f'{fut.key}: {type(exc).__name__}: {exc} (the '
                                           'finished cases are kept: rerun to resume)') from exc
                    fut.release()
                    finished(res)
            finally:
                client.close()
                if cluster is not None:
                    cluster.close()
    finally:
        if bar is not None:
            bar.close()
    wall = time.monotonic() - wall0
    summary = {'cases': len(cases), 'ran': len(todo), 'verified': n_verified,
               'wall_s': wall, 'sim_s': sim_s,
               'rss_mb_max': max(r for _, r in rss) if rss else math.nan,
               'rss_mb': rss, 'complete': len(done) == len(cases)}
    if summary['complete']:
        write_manifest(spec, out, [done[c['case_id']] for c in cases])
        write_card(spec, out, [done[c['case_id']] for c in cases])
    ran = len(todo)
    failed = sorted(k for k, m in done.items() if m.get('status') == 'failed')
    summary['failed'] = failed
    if failed:
        log(f'dataset {spec.name}: {len(failed)} cases failed (diverged; kept in the manifest '
            f'with status failed): {failed[:20]}')
    log(f'dataset {spec.name}: ran {ran} cases, {sim_s:.1f} s simulated in {wall:.1f} s wall '
        f'({ran / wall if wall > 0 else 0:.2f} cases/s, '
        f'{sim_s / wall if wall > 0 else 0:.1f} simulated s per wall s); '
        + (f'manifest {out / "manifest.parquet"}' if summary['complete'] else
           f'{len(cases) - len(done)} cases still to run (rerun the command to resume)'))
    return summary


MANIFEST_FIELDS = ('case_id', 'fault', 'severity', 'severity_unit', 'split', 'unseen_by',
                   'condition', 'speed_start_rpm', 'speed_end_rpm', 'ramp_rpm_per_s',
                   'from_start', 'baseline_s', 'duration_s', 'warmup_s', 'probe_noise_v',
                   'probe_runout_um', 'probe_glitch_rate_hz', 'probe_seed', 'angle_deg',
                   'phase_shift_deg')


def write_manifest(spec: DatasetSpec, out: Path, metas: list[dict]) -> None:
    """``manifest.parquet`` and ``manifest.csv``: one row per case (docs/DATASETS.md)."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    cols: dict[str, list] = {k: [m['case'][k] for m in metas] for k in MANIFEST_FIELDS}
    cols['seed'] = [spec.seed] * len(metas)
    cols['status'] = [m.get('status', 'ok') for m in metas]
    cols['error'] = [m.get('error', '') for m in metas]
    cols['revolutions'] = [m['revolutions'] for m in metas]
    cols['seal_clearance_m'] = [m.get('seal_clearance_m') for m in metas]
    cols['file'] = [m['file'] for m in metas]
    cols['sha256'] = [m['sha256'] for m in metas]
    cols['mcap_file'] = [m.get('mcap_file', '') for m in metas]
    cols['mcap_sha256'] = [m.get('mcap_sha256', '') for m in metas]
    cols['parameters'] = [json.dumps(m['scenario']['scenario']['simulator'], sort_keys=True)
                          for m in metas]
    cols['phases'] = [json.dumps([{k: p[k] for k in ('phase', 'fault', 'changes',
                                                     'start_sim_s', 'end_sim_s')}
                                  for p in m['phases']], sort_keys=True) for m in metas]
    table = pa.table(cols)
    _write_atomic(out / 'manifest.parquet', _parquet_bytes(table))
    buf = io.BytesIO()
    pacsv.write_csv(table, buf)
    _write_atomic(out / 'manifest.csv', buf.getvalue())


CARD_COLUMNS = (
    ('case_id', '', 'the case (manifest row)'),
    ('rev', '', 'revolution number (keyphasor count since the start)'),
    ('t_s', 's', 'keyphasor time at the revolution start (simulation time)'),
    ('period_s', 's', 'to the next keyphasor'),
    ('speed_rpm', 'rpm', '60 / period_s'),
    ('phase', '', 'scenario phase in force at t_s (1, 2, ...)'),
    ('fault', '', "that phase's fault class: the label"),
    ('severity', 'class unit', 'the case severity in a fault phase, 0 in a healthy one'),
    ('t_in_phase_s', 's', 't_s minus the phase start'),
    ('transition', '', 'a phase change falls inside this revolution'),
    ('split', '', 'train, test or unseen (by case)'),
    ('contact', '', 'share of samples with a journal at the bearing wall'),
    ('bearing_{a,b}_probe_{x,y}', 'um', 'X/Y proximity probe reading, gap change toward the '
     'probe (45 deg either side of top), incl. runout, noise, glitches; samples_per_rev '
     'float32 at shaft angles mark + 2 pi (n + k / S)'),
    ('disk_{1,2}_{x,y}', 'um', 'disk centre displacement, x horizontal, y down (true motion); '
     'same samples'),
)


def write_card(spec: DatasetSpec, out: Path, metas: list[dict]) -> None:
    """``DATASET_CARD.md``: what the data set is (docs/DATASETS.md has the column tables)."""
    counts: dict = {}
    revs: dict = {}
    n_failed = sum(m.get('status') == 'failed' for m in metas)
    for m in metas:
        if m.get('status') == 'failed':
            continue
        k = (m['case']['fault'], m['case']['split'])
        counts[k] = counts.get(k, 0) + 1
        revs[k] = revs.get(k, 0) + m['revolutions']
    lines = [f'# Data set card: {spec.name}', '',
             spec.description or '(no description)', '',
             f'- generated by rod_rotor_sim {project_version()} (`rod-rotor-sim dataset '
             f'{spec.path.name if spec.path else spec.name} --out DIR`), format version '
             f'{FORMAT_VERSION}',
             f'- spec SHA-256 `{spec.spec_hash}`, seed {spec.seed}',
             f'- {len(metas)} cases of {spec.duration_s:g} s simulated (after a {spec.warmup_s:g}'
             f' s warm-up that is not written), {sum(m["revolutions"] for m in metas)} '
             f'revolutions, {spec.samples_per_rev} samples per revolution per channel; '
             f'{n_failed} cases failed (diverged: status failed in the manifest, no file)',
             f'- rotor: config `{spec.config}`, bearing `{spec.bearing or "(config)"}`, start '
             f'settings {json.dumps(spec.simulator, sort_keys=True)}',
             '- channels (float32, um): ' + ', '.join(CHANNELS),
             '- files: `cases/case_NNNNNN.parquet` (one row per revolution), `manifest.parquet` '
             '/ `manifest.csv` (one row per case), `dataset.json` (the spec)',
             '- columns, units, label definitions and splits: docs/DATASETS.md of the project',
             '', '| class | severity (unit) | train | test | unseen | revolutions |',
             '|---|---|---|---|---|---|']
    for cname in spec.classes:
        fc = FAULTS[cname]
        rng = spec.classes[cname].get('severity')
        sev = f'{rng[0]:g} .. {rng[1]:g} ({fc.unit})' if rng else '-'
        lines.append(f'| {cname} | {sev} | ' + ' | '.join(str(counts.get((cname, s), 0))
                                                          for s in SPLITS)
                     + f' | {sum(revs.get((cname, s), 0) for s in SPLITS)} |')
    lines += ['', '## Columns of a case file (one row per revolution)', '',
              '| column | unit | meaning |', '|---|---|---|']
    lines += [f'| `{k}` | {u} | {d} |' for k, u, d in CARD_COLUMNS]
    lines += ['', 'Labels: a revolution carries the phase in force at its keyphasor time '
              '(`t_s`); `transition` marks the revolution a phase change falls into.']
    lines += ['', '## Severity definitions', '']
    lines += [f'- `{c}`: {FAULTS[c].severity}' for c in spec.classes]
    band = spec.split['unseen_speed_rpm']
    lines += ['', '## Splits', '',
              f'By case, never by revolution. `unseen`: {spec.split["unseen_fraction"]:g} of '
              'each class, held-out speeds ' + (f'{band[0]:g} .. {band[1]:g} rpm'
                                                if band else '(none)')
              + f' or the top {spec.split["unseen_severity_top"]:g} of the severity range; '
              f'`test`: {spec.split["test_fraction"]:g} of the rest; train and test never '
              'draw a held-out speed or severity.', '']
    _write_atomic(out / 'DATASET_CARD.md', '\n'.join(lines).encode())
