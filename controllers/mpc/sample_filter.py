"""Low-pass filter of the defect network's training samples (frequency-weighted learning).

``SampleLowpass(corner, order)``: a Butterworth low-pass (``scipy.signal.butter``, corner rad/s,
bilinear discretisation at the sample step h) applied column by column to the training pairs
(I, T) of successive steering windows, its state carried from window to window
(``scipy.signal.lfilter`` with ``zi``), so that the concatenated output equals one ``lfilter``
pass over the whole run.  The first sample starts the filter at rest at that sample (the
steady-state ``lfilter_zi`` scaled by it).

Start-up: that initial state is a guess (the samples before the first are unknown), and it
treats the first sample as the whole past, so whatever that one sample holds above the corner
(the peak of an oscillation, an estimator's start-up rate) passes at DC gain 1 and decays only
with the filter's own modes.  ``settle_samples``: the number of samples after which the
response to the initial state alone (a held unit sample, then zeros) stays below ``SETTLE`` =
2 % of it (0.5 rad/s, 2nd order, h = 0.05 s: 238 samples, 11.9 s); ``settled`` marks the rows of
the last call that come after it.  ``NMPCController`` trains on settled rows only.

Why: the same linear filter on inputs and targets keeps a static linear relation T = J I
(filt T = J filt I), so the network still learns the quasi-steady defect, but content above the
corner -- closed-loop oscillations, rotational sampling, unmodelled structural modes that a
static map of the reduced state cannot represent -- no longer enters the fit.
"""
from __future__ import annotations

import numpy as np

#: fraction of the initial state's response below which the filter counts as settled
SETTLE = 0.02


class SampleLowpass:
    """Butterworth low-pass (corner rad/s, ``order``) on rows of samples taken every h s."""

    def __init__(self, corner: float, order: int = 2):
        if corner <= 0 or order < 1:
            raise ValueError(f"SampleLowpass: corner must be > 0 rad/s and order >= 1, "
                             f"got {corner}, {order}")
        self.corner, self.order = float(corner), int(order)
        self._h: float | None = None
        self._zi: np.ndarray | None = None
        self.n_filtered = 0                  # rows filtered so far
        self.settle_samples: int | None = None
        self.settled = np.zeros(0, bool)     # rows of the last call after settle_samples

    def __call__(self, *blocks: np.ndarray, h: float):
        """Filter the row-aligned blocks (each (M, n_k), one row per sample) with step h (s);
        returns the filtered blocks."""
        from scipy import signal  # here: scipy.signal costs ~1 s to import

        Y = np.hstack([np.atleast_2d(b) for b in blocks])
        if Y.shape[0] == 0:
            return blocks
        if self._h is None:
            if self.corner >= np.pi / h:   # corner at or above the Nyquist frequency pi / h
                raise ValueError(f"SampleLowpass: corner {self.corner} rad/s is above the "
                                 f"Nyquist frequency {np.pi / h:.4g} rad/s of the step {h} s")
            self._h = float(h)
            self.b, self.a = signal.butter(self.order, self.corner / (2 * np.pi),
                                           fs=1.0 / h)
            self.settle_samples = settle_samples(self.b, self.a)
        elif not np.isclose(h, self._h, rtol=1e-9):
            raise ValueError(f"SampleLowpass: the sample step changed ({self._h} -> {h} s)")
        if self._zi is None:
            self._zi = np.outer(signal.lfilter_zi(self.b, self.a), Y[0])
        out, self._zi = signal.lfilter(self.b, self.a, Y, axis=0, zi=self._zi)
        rows = self.n_filtered + np.arange(Y.shape[0])
        self.settled = rows >= self.settle_samples
        self.n_filtered += Y.shape[0]
        sizes = np.cumsum([np.atleast_2d(b).shape[1] for b in blocks])[:-1]
        return tuple(np.split(out, sizes, axis=1))


def settle_samples(b, a, fraction: float = SETTLE) -> int:
    """Samples after which the response of the filter (b, a) to its at-rest initial state for a
    unit sample, with zero input afterwards, stays below ``fraction`` in magnitude."""
    from scipy import signal

    r = float(np.max(np.abs(np.roots(a)))) if len(a) > 1 else 0.0
    n = 1 if r == 0.0 else int(np.ceil(np.log(fraction * 1e-3) / np.log(r))) + 1
    y = signal.lfilter(b, a, np.zeros(n), zi=signal.lfilter_zi(b, a))[0]
    above = np.flatnonzero(np.abs(y) > fraction)
    return int(above[-1] + 1) if above.size else 0
