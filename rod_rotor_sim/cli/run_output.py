"""Streamed output of ``rod-rotor-sim simulate``: the per-step history goes to disk block by
block, so memory stays flat however long the run (only one block of the simulation's buffers
and a few scalars per column are held).

Layout written (unchanged from the in-memory writer): ``.npz`` with one array per column
``t, angle, speed_rpm, <DOF> [m / rad], <DOF>_dimless`` plus ``events`` (structured); ``.csv``
with the contact events as ``# event ...`` comment lines, one header line and the table.

How: every column is appended to its own raw spool file in a hidden temporary folder next to
the output (same file system, sequential writes); :meth:`RunWriter.close` then copies each
spool into its ``.npy`` member of the zip (``ZIP_STORED`` by default: writing is a copy;
``compress=True`` deflates like ``np.savez_compressed``).  ``float32=True`` stores the
displacement and speed columns as float32 (``t`` and ``angle`` stay float64: a float32 time
loses the step resolution after ~10^5 steps); it halves the file.  CSV is text at 10
significant digits either way.

The run summary (peak-to-peak over the last half, the largest journal eccentricities) is
accumulated on the fly by :class:`RunSummary`, exactly as the in-memory version computed it
for a complete run.
"""
from __future__ import annotations

import os
import shutil
import tempfile
import zipfile
from pathlib import Path

import numpy as np

EVENT_DTYPE = [('time', 'f8'), ('station', 'U1'), ('kind', 'U5'), ('eps', 'f8'),
               ('penetration_m', 'f8'), ('normal_force_n', 'f8')]
#: granularity of the summary's min/max bookkeeping for runs that end early (divergence)
CHUNK = 1024


def columns(dof_names) -> list[str]:
    """Column names in file order."""
    return (['t', 'angle', 'speed_rpm'] + list(dof_names)
            + [name + '_dimless' for name in dof_names])


class RunSummary:
    """Peak-to-peak [m] of the station columns over the rows ``>= n_total // 2`` and the
    running maximum journal eccentricities, accumulated block by block.

    ``stations``: {name: (ix, iy)} DOF indices (SI columns); ``journals``: ((ix, iy), ...) of
    the dimensionless journal DOFs.  If the run stops early (``done < n_total``) the last half
    is taken from the chunk of :data:`CHUNK` rows that contains ``done // 2``.
    """

    def __init__(self, n_total: int, stations: dict, journals):
        self.n_total = int(n_total)
        self.stations = dict(stations)
        self.journals = tuple(journals)
        self._cols = sorted({i for ij in self.stations.values() for i in ij})
        k = len(self._cols)
        self._lo = np.full(k, np.inf)          # exact over rows >= n_total // 2
        self._hi = np.full(k, -np.inf)
        self._chunks_lo: list = []              # per-CHUNK min/max (early-stop fallback)
        self._chunks_hi: list = []
        self.eps_max = np.zeros(len(self.journals))
        self.done = 0

    def add(self, q_si: np.ndarray, q_dimless: np.ndarray) -> None:
        n = len(q_si)
        if n == 0:
            return
        sub = q_si[:, self._cols]
        start = max(0, self.n_total // 2 - self.done)
        if start < n:
            np.minimum(self._lo, sub[start:].min(axis=0), out=self._lo)
            np.maximum(self._hi, sub[start:].max(axis=0), out=self._hi)
        # chunk bookkeeping aligned to absolute row numbers
        r = self.done
        while r < self.done + n:
            c_end = min((r // CHUNK + 1) * CHUNK, self.done + n)
            part = sub[r - self.done:c_end - self.done]
            if r % CHUNK == 0:
                self._chunks_lo.append(part.min(axis=0))
                self._chunks_hi.append(part.max(axis=0))
            else:
                np.minimum(self._chunks_lo[-1], part.min(axis=0), out=self._chunks_lo[-1])
                np.maximum(self._chunks_hi[-1], part.max(axis=0), out=self._chunks_hi[-1])
            r = c_end
        for j, (ix, iy) in enumerate(self.journals):
            e = np.hypot(q_dimless[:, ix], q_dimless[:, iy]).max()
            if e > self.eps_max[j]:
                self.eps_max[j] = e
        self.done += n

    def peak_to_peak(self) -> dict:
        """{station: (p-p x, p-p y)} [m] over the last half (empty if no rows)."""
        if self.done == 0:
            return {}
        if self.done >= self.n_total:
            lo, hi = self._lo, self._hi
        else:
            c0 = (self.done // 2) // CHUNK
            lo = np.min(self._chunks_lo[c0:], axis=0)
            hi = np.max(self._chunks_hi[c0:], axis=0)
        pos = {c: i for i, c in enumerate(self._cols)}
        return {st: (hi[pos[ix]] - lo[pos[ix]], hi[pos[iy]] - lo[pos[iy]])
                for st, (ix, iy) in self.stations.items()}


class RunWriter:
    """Stream blocks of a run to ``path`` (.npz or .csv); see the module docstring."""

    def __init__(self, path, dof_names, *, compress: bool = False, float32: bool = False):
        self.path = Path(path)
        if self.path.suffix not in ('.npz', '.csv'):
            raise ValueError(f'{path}: use a .npz or .csv file name')
        self.names = columns(dof_names)
        self.n_dof = len(dof_names)
        self.compress = bool(compress)
        lo = np.float32 if float32 and self.path.suffix == '.npz' else np.float64
        self.dtypes = {c: (np.float64 if c in ('t', 'angle') else lo) for c in self.names}
        parent = self.path.parent if str(self.path.parent) else Path('.')
        self._dir = tempfile.mkdtemp(prefix=f'.{self.path.name}.', dir=parent)
        self.rows = 0
        if self.path.suffix == '.npz':
            self._fh = {c: open(os.path.join(self._dir, c), 'wb') for c in self.names}
        else:
            self._fh = {'table': open(os.path.join(self._dir, 'table'), 'w')}

    def append(self, t, angle, speed_rpm, q_si, q_dimless) -> None:
        """Append one block (arrays may be views: they are written before returning)."""
        n = len(t)
        if n == 0:
            return
        if self.path.suffix == '.npz':
            arrays = [t, angle, speed_rpm] + [q_si[:, i] for i in range(self.n_dof)] \
                + [q_dimless[:, i] for i in range(self.n_dof)]
            for c, a in zip(self.names, arrays):
                np.ascontiguousarray(a, dtype=self.dtypes[c]).tofile(self._fh[c])
        else:
            table = np.column_stack([t, angle, speed_rpm, q_si, q_dimless])
            np.savetxt(self._fh['table'], table, delimiter=',', fmt='%.10g')
        self.rows += n

    def close(self, events) -> Path:
        """Assemble the output file from the spools and remove them."""
        try:
            for fh in self._fh.values():
                fh.close()
            if self.path.suffix == '.npz':
                self._write_npz(events)
            else:
                self._write_csv(events)
        finally:
            self.discard()
        return self.path

    def discard(self) -> None:
        for fh in self._fh.values():
            if not fh.closed:
                fh.close()
        shutil.rmtree(self._dir, ignore_errors=True)

    def _write_npz(self, events) -> None:
        ev = np.array([(e.time, e.station, e.kind, e.eps, e.penetration_m, e.normal_force_n)
                       for e in events], dtype=EVENT_DTYPE)
        mode = zipfile.ZIP_DEFLATED if self.compress else zipfile.ZIP_STORED
        with zipfile.ZipFile(self.path, 'w', compression=mode, allowZip64=True) as zf:
            with zf.open('events.npy', 'w', force_zip64=True) as fh:
                np.lib.format.write_array(fh, ev, allow_pickle=False)
            for c in self.names:
                header = {'descr': np.lib.format.dtype_to_descr(np.dtype(self.dtypes[c])),
                          'fortran_order': False, 'shape': (self.rows,)}
                with zf.open(c + '.npy', 'w', force_zip64=True) as fh:
                    np.lib.format.write_array_header_1_0(fh, header)
                    with open(os.path.join(self._dir, c), 'rb') as src:
                        shutil.copyfileobj(src, fh, 1 << 22)

    def _write_csv(self, events) -> None:
        with open(self.path, 'w') as fh:
            for e in events:      # contact events as comment lines: the table stays numeric
                fh.write(f'# event time={e.time:.9g} station={e.station} kind={e.kind} '
                         f'eps={e.eps:.6g} penetration_m={e.penetration_m:.6g} '
                         f'normal_force_n={e.normal_force_n:.6g}\n')
            fh.write(','.join(self.names) + '\n')
            with open(os.path.join(self._dir, 'table')) as src:
                shutil.copyfileobj(src, fh, 1 << 22)
