"""The report: ``REPRODUCTION.md`` from the claims, and :func:`reproduce`, the driver."""
from __future__ import annotations

import datetime as _dt
import json
import math
import os
import time
from pathlib import Path

import numpy as np

from .claims import ABBREV, Claim, short_label
from .jobs import SECTIONS, Settings, VARIANTS, run_jobs
from .sections import BUILDS, DIRECT, PLANS


def _esc(text: str) -> str:
    """A table cell: pipes escaped."""
    return str(text).replace('|', '\\|')


# --------------------------------------------------------------------------------------------
# The saved runs: a data format (JSON), never an executable one (no pickle)

RUNS_FILE = 'runs.json'
RUNS_FORMAT = 'rod_rotor_sim.reproduce.runs'
RUNS_VERSION = 1
_ARRAY = '__ndarray__'
_FLOAT = '__float__'                 # NaN / inf, which strict JSON cannot hold
_DTYPES = ('float64', 'float32', 'int64', 'int32', 'bool')
_MAX_RUNS_BYTES = 1 << 30


class RunsFileError(ValueError):
    """A ``--from-runs`` file that is not a saved-runs file of this version (says why)."""


def _encode(obj):
    if isinstance(obj, np.ndarray):
        if obj.dtype.name not in _DTYPES:
            raise TypeError(f'cannot save an array of dtype {obj.dtype}')
        return {_ARRAY: obj.dtype.name, 'shape': list(obj.shape),
                'data': [_encode(v) for v in obj.ravel().tolist()]}
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else {_FLOAT: repr(v)}
    if isinstance(obj, dict):
        return {str(k): _encode(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_encode(v) for v in obj]
    if obj is None or isinstance(obj, str):
        return obj
    raise TypeError(f'cannot save a {type(obj).__name__} in the runs file')


def _decode(obj):
    if isinstance(obj, dict):
        if _ARRAY in obj:
            dtype = obj[_ARRAY]
            if dtype not in _DTYPES or set(obj) != {_ARRAY, 'shape', 'data'}:
                raise RunsFileError(f'unsupported array entry (dtype {dtype!r})')
            return np.array([_decode(v) for v in obj['data']], dtype=dtype).reshape(
                [int(n) for n in obj['shape']])
        if _FLOAT in obj:
            if obj[_FLOAT] not in ('nan', 'inf', '-inf'):
                raise RunsFileError(f'bad float entry {obj[_FLOAT]!r}')
            return float(obj[_FLOAT])
        return {k: _decode(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_decode(v) for v in obj]
    return obj


def save_runs(path, runs: dict, meta: dict) -> Path:
    """Write ``{'runs': {key: records}, 'meta': ...}`` as versioned JSON (temp file + rename)."""
    path = Path(path)
    doc = {'format': RUNS_FORMAT, 'version': RUNS_VERSION, 'meta': _encode(meta),
           'runs': _encode(runs)}
    tmp = path.with_name(f'.{path.name}.{os.getpid()}.tmp')
    tmp.write_text(json.dumps(doc, allow_nan=False, separators=(',', ':')))
    os.replace(tmp, path)
    return path


def load_runs(path) -> dict:
    """Read a saved-runs file; :class:`RunsFileError` for anything but this format/version.

    Only JSON is parsed (no pickle, no code): a crafted file can at worst be refused.
    """
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > _MAX_RUNS_BYTES:
            raise RunsFileError(f'{path}: {size} bytes is too large for a saved-runs file')
        with open(path, 'rb') as fh:
            head = fh.read(1)
            if head == b'\x80':
                raise RunsFileError(f'{path}: is a pickle; pickles are not loaded (they can run '
                                    'code). Re-run `rod-rotor-sim reproduce` to save runs.json')
            text = (head + fh.read()).decode('utf-8')
        doc = json.loads(text)
    except OSError as exc:
        raise RunsFileError(f'{path}: cannot read ({exc.strerror or exc})') from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunsFileError(f'{path}: not a saved-runs JSON file ({exc})') from None
    if not isinstance(doc, dict) or doc.get('format') != RUNS_FORMAT:
        raise RunsFileError(f'{path}: not a saved-runs file (no "format": "{RUNS_FORMAT}")')
    if doc.get('version') != RUNS_VERSION:
        raise RunsFileError(f'{path}: saved-runs version {doc.get("version")!r} is not '
                            f'supported (this version reads {RUNS_VERSION})')
    runs, meta = doc.get('runs'), doc.get('meta', {})
    if not isinstance(runs, dict) or not isinstance(meta, dict) or not all(
            isinstance(v, list) and all(isinstance(r, dict) for r in v) for v in runs.values()):
        raise RunsFileError(f'{path}: "runs" must map job keys to lists of records')
    return {'runs': _decode(runs), 'meta': _decode(meta)}


def _cells(c: Claim, label: str) -> str:
    got = c.computed.get(label)
    if not got:
        return 'not run'
    hits = sum(1 for v, m in c.expected.items()
               if got.get(v, '').startswith(ABBREV.get(m, m)))
    return (f'{hits}/{len(c.expected)}: '
            + ', '.join(f'{v:g} {short_label(got.get(v, "?"))}' for v in c.expected))


def _summary_cells(c: Claim) -> tuple[str, str, str]:
    if c.expected:
        full = [lab for lab, got in c.computed.items()
                if all(got.get(v, '').startswith(ABBREV.get(m, m))
                       for v, m in c.expected.items())]
        return (_cells(c, 'paper, shipped'), _cells(c, 'fast, shipped'),
                ', '.join(f'`{x}`' for x in full) if full else
                'none (' + c.verdict.split('; ', 1)[-1] + ')')
    s = c.summary or {}
    return (s.get('paper', 'see verdict'), s.get('fast', 'see verdict'),
            s.get('option', c.verdict))


def write_report(claims, out: Path, st: Settings, meta: dict, n_runs: int = 0) -> Path:
    cmd = meta.get('command') or ('rod-rotor-sim reproduce --out ' + str(out)
                                  + (' --quick' if st.quick else ''))
    wall = meta.get('total_wall_s', 0.0)
    lines = ['# Reproduction of Hei & Zheng (2021) with rod_rotor_sim', '',
             f'Generated by `{cmd}` (started {meta.get("date", "?")} UTC) in {wall / 60:.1f} min '
             f'wall time ({n_runs} continuation runs, 2 CPU cores shared with other jobs).', '']
    if meta.get('rendered_from'):
        lines += [f'Text and figures re-rendered from the saved runs `{meta["rendered_from"]}` '
                  '(`--from-runs`); the `bearing` and `integrator` sections, which keep no '
                  'saved runs, were recomputed.', '']
    lines += [f'Settings: {st.describe()}.', '']
    if st.quick:
        lines += ['**Quick mode**: coarse grids and short transients for CI. Verdicts are '
                  'indicative only; run without `--quick` for the evidence.', '']
    lines += [
        'How to read this report:',
        '- Rows `fast, <variant>` are dense continuation sweeps with the accurate `fast` '
        'bearing (tabulated converged FDM, docs/BEARING.md); rows `paper, <variant>` use the '
        'paper\'s own oil-film solution (config as shipped) only at the paper\'s sample values, '
        'continuing through those values alone (the `paper` model is ~30x slower). The '
        '`dynamic`/`gumbel` pressure zones exist only in the `paper` model.',
        '- Variants: ' + '; '.join(f'`{k}` = {v or "config as shipped"}'
                                   for k, v in VARIANTS.items()) + '.',
        '- Every run starts from the static equilibrium of its first point plus an '
        'antisymmetric disk offset of 1e-3 c (seed 0), then continues point to point '
        '(docs/ANALYSIS.md). Motion is classified at bearing A: Poincaré return test at 1 % of '
        'the orbit size, spectrum, 0-1 test; `rub(...)` = journal-wall contact, the regime in '
        'brackets. The sample-value figures show orbit, Poincaré map and spectrum; their '
        'titles give an independent cluster count and the 0.5X/1X ratio, and disagreements with '
        'the label are listed as "classifier cross-check". A `?` after a label: confidence '
        '< 0.6 (the return test passed while the clusters drift, or lines off the k/n grid).',
        '',
        '', '## Summary', '',
        '| claim (paper) | `paper` model, shipped config | `fast` model, shipped config | '
        'documented option that reproduces it |', '|---|---|---|---|']
    for c in claims:
        pm, fm, opt = (_esc(x) for x in _summary_cells(c))
        lines.append(f'| **{c.figure}** {c.statement} | {pm} | {fm} | {opt} |')
    lines += ['', 'Verdicts per claim:', '', '| claim | verdict |', '|---|---|']
    for c in claims:
        lines.append(f'| {c.figure} | {_esc(c.verdict)} |')
    lines.append('')
    for c in claims:
        lines += [f'## {c.figure}: {c.key}', '', f'Paper: {c.statement}.', '',
                  f'**Verdict: {c.verdict}.**', '']
        if c.expected and c.computed:
            vals = list(c.expected)
            lines.append('| model, variant | ' + ' | '.join(f'{v:g} (paper {c.expected[v]})'
                                                            for v in vals) + ' |')
            lines.append('|---' * (len(vals) + 1) + '|')
            for var, got in c.computed.items():
                lines.append(f'| {var} | ' + ' | '.join(short_label(got.get(v, '?'))
                                                        for v in vals) + ' |')
            lines.append('')
        lines += [f'- {n}' for n in c.notes]
        if c.figures:
            lines += ['', 'Figures: ' + ', '.join(f'[{f}]({f})' for f in c.figures)]
            lines += [''] + [f'![{f}]({f})' for f in c.figures if f.endswith('.png')]
        lines.append('')
    path = out / 'REPRODUCTION.md'
    path.write_text('\n'.join(lines))
    return path


def reproduce(out_dir, quick: bool = False, only=None, settings: Settings | None = None,
              log=print, command: str | None = None,
              runs=None) -> tuple[Path, list[Claim]]:
    """Run the sections (all by default) and write the PNGs and ``REPRODUCTION.md``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    st = settings or (Settings.quick_settings() if quick else Settings())
    only = tuple(only or SECTIONS)
    unknown = set(only) - set(SECTIONS)
    if unknown:
        raise ValueError(f'unknown sections {sorted(unknown)}; choose from {SECTIONS}')
    t0 = time.perf_counter()
    jobs = [j for name in SECTIONS if name in only and name in PLANS for j in PLANS[name](st)]
    log(f'reproduce: {len(jobs)} continuation runs on {st.workers} worker(s)')
    meta = {'command': command, 'date': _dt.datetime.now().isoformat(timespec='minutes')}
    if runs is not None:                               # re-render the report from saved runs
        saved = load_runs(runs)
        missing = [j.key for j in jobs if j.key not in saved['runs']]
        if missing:
            raise RunsFileError(f'{runs}: no saved runs for {len(missing)} job(s) of the '
                                f'selected sections (e.g. {missing[0]!r}); re-run without '
                                '--from-runs or select the sections it holds with --only')
        res = {j.key: saved['runs'][j.key] for j in jobs}
        meta = dict(saved['meta'], rendered_from=str(runs))
    else:
        res = run_jobs(jobs, st, log=log) if jobs else {}
        meta['runs_wall_s'] = time.perf_counter() - t0
    log(f'reproduce: runs done in {time.perf_counter() - t0:.0f} s')
    if res and runs is None:
        save_runs(out / RUNS_FILE, res, meta)          # every record, for inspection
    claims: list[Claim] = []
    for name in SECTIONS:
        if name not in only:
            continue
        t1 = time.perf_counter()
        claims += DIRECT[name](st, out) if name in DIRECT else BUILDS[name](st, res, out)
        log(f'reproduce: {name} done in {time.perf_counter() - t1:.0f} s')
    if runs is None:
        meta['total_wall_s'] = time.perf_counter() - t0
        if res:
            save_runs(out / RUNS_FILE, res, meta)
    path = write_report(claims, out, st, meta, len(jobs))
    return path, claims
