"""Spectra of rotor signals as condition monitoring uses them.

* :func:`amplitude_spectrum` -- single-sided *peak* amplitude spectrum (a sinusoid of amplitude A
  shows as A at its line) by a windowed FFT or by Welch averaging; frequency axis in Hz and in
  orders of the running speed (0.5X, 1X, 2X ...).
* :func:`full_spectrum` -- the full (two-sided) spectrum of an XY orbit: positive frequencies are
  **forward** whirl (in the direction of rotation), negative are reverse whirl.  For an ellipse
  with semi-axes a >= b the forward line is (a + b)/2, the reverse line (a - b)/2.
* :func:`order_amplitude_phase` -- amplitude and phase of chosen orders relative to the
  keyphasor, by least squares in the shaft-angle domain (robust to slow speed drift).

Direction of rotation (docs/MODEL.md section 0): the shaft turns from +y towards +x, so the
forward complex orbit is ``z = y + i x``.  ``rotation='x_to_y'`` selects ``z = x + i y`` for
rigs with the other convention.

Windows: ``hann`` (default) is exact for lines on a bin (an integer number of cycles in the
record, which holds for all orders when the record spans an even number of revolutions);
``flattop`` keeps the amplitude of off-bin lines within ~0.1 % at the cost of resolution.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np


@dataclass(frozen=True)
class Spectrum:
    """A spectrum: ``freq_hz`` [Hz], ``orders`` (freq / running speed; None without a running
    speed), ``amp`` peak amplitude in the signal's unit (same length as ``freq_hz``).
    """

    freq_hz: np.ndarray
    orders: np.ndarray | None
    amp: np.ndarray

    def at_order(self, order: float, width: float = 0.02) -> float:
        """Largest amplitude within ``order +- width`` (signal unit); 0 if none."""
        if self.orders is None:
            raise ValueError('spectrum has no running speed: pass running_hz')
        sel = np.abs(self.orders - order) <= width
        return float(self.amp[sel].max()) if sel.any() else 0.0

    def peak(self, min_hz: float = 0.0) -> tuple[float, float]:
        """(frequency [Hz], amplitude) of the largest line at |f| > ``min_hz``."""
        sel = np.abs(self.freq_hz) > min_hz
        if not sel.any():
            return 0.0, 0.0
        k = np.argmax(np.where(sel, self.amp, -np.inf))
        return float(self.freq_hz[k]), float(self.amp[k])


def hann_periodic(n: int) -> np.ndarray:
    """The periodic ("DFT-even") Hann window of ``n`` points, computed as SciPy's
    ``get_window('hann', n, fftbins=True)`` does, bit for bit (test_spectra_window): importing
    ``scipy.signal`` for it costs about a second of every process start.
    """
    if n <= 1:
        return np.ones(max(int(n), 0))
    fac = np.linspace(-np.pi, np.pi, n + 1)
    w = np.zeros(n + 1)
    for k, a in enumerate((0.5, 0.5)):      # general cosine window, as SciPy sums it
        w += a * np.cos(k * fac)
    return w[:-1]


def _get_window(name, n: int) -> np.ndarray:
    if isinstance(name, str) and name in ('hann', 'hanning'):
        return hann_periodic(n)
    from scipy import signal as sps
    return sps.get_window(name, n, fftbins=True)


def _window(name: str, n: int) -> np.ndarray:
    # the analyzer asks for the same few windows at every spectrum: SciPy builds each anew
    # (6 % of the analyzer's time, measured); the cached array is read-only
    try:
        return _cached_window(name, int(n))
    except TypeError:                   # an unhashable window spec (a list): not cached
        return _get_window(name, n)


@lru_cache(maxsize=32)
def _cached_window(name: str, n: int) -> np.ndarray:
    w = _get_window(name, n)
    w.setflags(write=False)
    return w


def amplitude_spectrum(x, fs: float, running_hz: float | None = None, *, window: str = 'hann',
                       method: str = 'fft', nperseg: int | None = None,
                       detrend: str | bool = 'constant') -> Spectrum:
    """Single-sided peak-amplitude spectrum of a real signal.

    Parameters
    ----------
    x : (n,) array
        Signal (any unit; the amplitudes come out in it).
    fs : float, Hz
        Sample rate.
    running_hz : float, Hz, optional
        Shaft speed; fills ``orders = freq_hz / running_hz``.
    window : str
        Any SciPy window name.  Amplitudes are corrected by the window's coherent gain.
    method : 'fft' | 'welch'
        One windowed FFT of the whole record (best resolution) or Welch averaging of
        ``nperseg``-sample segments with 50 % overlap (less variance on noisy streams).
    detrend : 'constant' | 'linear' | False
        Removed before the transform (the static journal position would otherwise leak).
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    if n < 2:
        raise ValueError('need at least two samples')
    if method == 'welch':
        seg = min(n, nperseg or max(n // 4, 16))
        from scipy import signal as sps
        f, pxx = sps.welch(x, fs=fs, window=window, nperseg=seg, detrend=detrend,
                           scaling='spectrum')
        amp = np.sqrt(2.0 * pxx)                   # 'spectrum' scaling gives A^2/2 per line
        amp[0] = math.sqrt(pxx[0])
    elif method == 'fft':
        if detrend == 'constant':
            x = x - np.mean(x, axis=-1, keepdims=True)      # as scipy.signal.detrend does
        elif detrend:
            from scipy import signal as sps
            x = sps.detrend(x, type=detrend)
        w = _window(window, n)
        spec = np.fft.rfft(x * w)
        amp = 2.0 * np.abs(spec) / w.sum()
        amp[0] *= 0.5
        if n % 2 == 0:
            amp[-1] *= 0.5
        f = np.fft.rfftfreq(n, 1.0 / fs)
    else:
        raise ValueError(f'method must be fft or welch, not {method!r}')
    orders = f / running_hz if running_hz else None
    return Spectrum(np.asarray(f), orders, amp)


def full_spectrum(x, y, fs: float, running_hz: float | None = None, *, window: str = 'hann',
                  rotation: str = 'y_to_x', detrend: bool = True) -> Spectrum:
    """Full spectrum of an orbit ``(x(t), y(t))``: ``freq_hz`` runs from negative (reverse whirl)
    to positive (forward whirl); ``amp`` is the radius of each whirl component (signal unit).

    ``rotation`` is the direction of rotation in the x-y frame: ``'y_to_x'`` (this rotor,
    docs/MODEL.md
    section 0) or ``'x_to_y'``.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.shape != y.shape:
        raise ValueError('x and y must have the same length')
    if detrend:
        x = x - x.mean()
        y = y - y.mean()
    z = y + 1j * x if rotation == 'y_to_x' else x + 1j * y
    if rotation not in ('y_to_x', 'x_to_y'):
        raise ValueError("rotation must be 'y_to_x' or 'x_to_y'")
    w = _window(window, x.size)
    spec = np.fft.fftshift(np.fft.fft(z * w)) / w.sum()
    f = np.fft.fftshift(np.fft.fftfreq(x.size, 1.0 / fs))
    orders = f / running_hz if running_hz else None
    return Spectrum(f, orders, np.abs(spec))


@dataclass(frozen=True)
class OrderComponents:
    """Order-tracked components: ``orders``, ``amp`` (signal unit), ``phase_deg`` (phase lag
    behind the keyphasor: ``x = amp cos(order * theta - phase)``, theta = 0 at a key pulse).
    """

    orders: np.ndarray
    amp: np.ndarray
    phase_deg: np.ndarray
    mean: float

    def as_dict(self) -> dict[float, tuple[float, float]]:
        return {float(o): (float(a), float(p))
                for o, a, p in zip(self.orders, self.amp, self.phase_deg)}


def order_amplitude_phase(t, x, t_keys, orders=(0.5, 1.0, 2.0)) -> OrderComponents:
    """Amplitude and phase of the given orders of ``x`` relative to the keyphasor.

    The shaft angle is reconstructed as ``2 pi k`` at key ``k`` and linearly in between, so slow
    speed changes are tracked.  Only the samples between the first and last key are used; for the
    0.5X line the record should span an even number of revolutions (the phase of a subharmonic is
    defined relative to the first key of the record).  Least squares with a constant term; the
    fit is exact for signals composed of the requested orders.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    keys = np.asarray(t_keys, dtype=float)
    keys = keys[(keys >= t[0]) & (keys <= t[-1])]
    if keys.size < 2:
        raise ValueError('need at least two keyphasor pulses inside the record')
    sel = (t >= keys[0]) & (t < keys[-1])
    ts, xs = t[sel], x[sel]
    theta = 2.0 * math.pi * np.interp(ts, keys, np.arange(keys.size, dtype=float))
    orders = np.asarray(orders, dtype=float)
    cols = [np.ones_like(theta)]
    for o in orders:
        cols += [np.cos(o * theta), np.sin(o * theta)]
    coef, *_ = np.linalg.lstsq(np.stack(cols, axis=1), xs, rcond=None)
    a, b = coef[1::2], coef[2::2]
    return OrderComponents(orders, np.hypot(a, b), np.degrees(np.arctan2(b, a)), float(coef[0]))
