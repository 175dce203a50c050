"""The analyzer's Hann window is SciPy's, bit for bit, without importing scipy.signal."""
import numpy as np
import pytest
from scipy import signal as sps

from rod_rotor_sim.analysis import spectra


@pytest.mark.parametrize('n', list(range(1, 70)) + [255, 256, 1000, 2049, 8192, 16385])
def test_hann_periodic_is_scipys_window(n):
    assert np.array_equal(spectra.hann_periodic(n), sps.get_window('hann', n, fftbins=True))


def test_constant_detrend_is_scipys():
    x = np.random.default_rng(2).normal(size=777) + 3.0
    a = spectra.amplitude_spectrum(x, 1000.0, 10.0)
    w = sps.get_window('hann', x.size, fftbins=True)
    ref = 2.0 * np.abs(np.fft.rfft(sps.detrend(x, type='constant') * w)) / w.sum()
    ref[0] *= 0.5
    assert np.array_equal(a.amp, ref)
