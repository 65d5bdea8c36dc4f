"""A localised rolling-bearing defect as an equipment accelerometer sees it, streamed block by block.

Each pass of a rolling element over the defect is an impact that rings a structural resonance of the
housing (a decaying sinusoid of ``resonance_hz`` and damping ratio ``damping``). The impacts repeat at the
defect frequency with a random slip of ``slip`` (the rolling elements slide: each interval varies by about
1 %, so the train is cyclostationary, not periodic — P. D. McFadden and J. D. Smith, "Model for the
vibration produced by a single point defect in a rolling element bearing", J. Sound Vib. 96 (1984) 69–82;
Randall & Antoni, MSSP 25 (2011) §2). An inner-race defect turns with the shaft through the load zone, so
its impacts are amplitude-modulated at the shaft frequency; a rolling-element defect at the cage frequency.

:class:`BearingFault` keeps the tails of the impacts that ring into the next block, so blocks of any size join
into one signal.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


class BearingFault:
    """Impacts of one defect at ``defect_hz`` (Hz) ringing a resonance, peak ``amplitude`` m/s² per impact.

    Parameters
    ----------
    fs : float
        Sample rate (Hz).
    defect_hz : float
        Mean impact rate (the defect frequency at the running shaft speed).
    modulation_hz : float
        Frequency of the load-zone modulation (the shaft for an inner race, the cage for a rolling element;
        0: none, an outer race stays in the load zone).
    resonance_hz, damping : float
        The housing resonance the impacts excite.
    slip : float
        Standard deviation of each interval relative to the mean.
    seed : int
    """

    def __init__(
        self, fs: float, defect_hz: float, modulation_hz: float = 0.0, resonance_hz: float = 3000.0,
        damping: float = 0.05, slip: float = 0.01, seed: int = 1,
    ) -> None:
        if not (0 < resonance_hz < fs / 2):
            raise ValueError(f"resonance_hz = {resonance_hz:g} Hz must lie below the Nyquist frequency {fs / 2:g} Hz")
        self.fs = fs
        self.defect_hz = defect_hz
        self.modulation_hz = modulation_hz
        self.slip = slip
        self.rng = np.random.default_rng(seed)
        wn = 2 * math.pi * resonance_hz
        n = math.ceil(8.0 / (damping * wn) * fs)  # the ring-down to e^-8
        t = np.arange(n) / fs
        self.response = np.exp(-damping * wn * t) * np.sin(wn * math.sqrt(1 - damping**2) * t)
        self.response /= np.max(np.abs(self.response))
        self.tail = np.zeros(0)
        self.next_impact = 0.0  # time of the next impact (s)
        self.s = 0  # sample index of the next block's first sample

    def block(self, n: int, amplitude: float) -> Array:
        """The next ``n`` samples (m/s²) at ``amplitude`` m/s² per impact (0: the defect is not there yet)."""
        out = np.zeros(n + self.response.size)
        out[: self.tail.size] += self.tail
        end = self.s + n
        while (k_abs := round(self.next_impact * self.fs)) < end:
            k = k_abs - self.s
            if amplitude > 0 and k >= 0:
                mod = 1.0
                if self.modulation_hz > 0:
                    mod = 0.5 * (1 + math.cos(2 * math.pi * self.modulation_hz * self.next_impact))
                out[k : k + self.response.size] += amplitude * mod * self.response
            self.next_impact += (1.0 + self.slip * float(self.rng.standard_normal())) / self.defect_hz
        self.tail = out[n:].copy()
        self.s = end
        return out[:n]
