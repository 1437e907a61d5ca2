"""Compiled kernels of :mod:`mm_phri_env.metrics` (numba), each tested against its numpy reference."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def recurring_peak(high: np.ndarray, w: int, L: int) -> np.ndarray:  # pragma: no cover - compiled
    """metrics._recurring_peak_reference, compiled.

    Per step, how much of ``high`` (T, d) recurs one period and two periods later: the windowed
    autocorrelation's peak past its first fall to zero (lags up to L), and its largest value near
    twice that lag (up to 2L); the smaller of the two (-inf where it never falls to zero).

    One lag at a time, without keeping the (2L + 1, T) table of R: each step's peak so far, its
    lag τ₁ and the largest R so far in τ₁'s second-period window are updated as the lags go up.
    The window [2τ₁ − slack, 2τ₁ + slack] of a peak found at lag τ starts at τ or later, so no
    value it needs has passed when the peak moves there (the same values as the table's, in the
    same arithmetic: the results are bit for bit the reference's).
    """
    T, d = high.shape
    L2 = min(2 * L, T - 1)
    near = min(L, L2)
    total = np.zeros(T + 1)
    lo = np.empty(T, dtype=np.int64)
    hi = np.empty(T, dtype=np.int64)
    for k in range(T):
        lo[k] = min(max(k - w // 2, 0), T)
        hi[k] = min(max(k - w // 2 + w, 0), T)
    crossed = np.zeros(T, dtype=np.bool_)
    best = np.full(T, -np.inf)
    second = np.full(T, -np.inf)
    at = np.full(T, -1, dtype=np.int64)
    wlo = np.zeros(T, dtype=np.int64)  # the current peak's second-period window
    whi = np.full(T, -1, dtype=np.int64)
    for tau in range(L2 + 1):
        for t in range(tau):
            total[t + 1] = 0.0
        for t in range(tau, T):
            p = 0.0
            for j in range(d):
                p += high[t, j] * high[t - tau, j]
            total[t + 1] = total[t] + p
        for k in range(T):
            first = min(max(lo[k], tau), hi[k])
            r = (total[hi[k]] - total[first]) / max(hi[k] - lo[k], 1)
            if tau <= near:
                if r <= 0.0:
                    crossed[k] = True
                if crossed[k] and r > best[k]:  # a new peak: its own window from here on
                    best[k], at[k] = r, tau
                    slack = max(1, (tau + 5) // 10)
                    wlo[k] = max(2 * tau - slack, 0)
                    whi[k] = min(2 * tau + slack, L2)
                    second[k] = -np.inf
            if wlo[k] <= tau <= whi[k] and r > second[k]:
                second[k] = r
    out = np.full(T, -np.inf)
    for k in range(T):
        if at[k] >= 0:
            out[k] = min(best[k], second[k])
    return out
