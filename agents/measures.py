"""Measures of how a simulated person moves, for comparison with published human data.

Each takes the traces of one episode (per control step) and returns plain numbers; they are what
``scripts/human_profiles.py`` tabulates and docs/humans.md sets beside the published bands.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import welch


def peak_over_mean_speed(speed: np.ndarray, reach: np.ndarray, threshold: float = 0.02,
                         min_steps: int = 50) -> np.ndarray:
    """Peak over mean speed of each reach, between its onset and offset.

    ``reach`` is the index of the corner the person heads for at each step. A reach's movement
    runs from the last step before its peak speed, and to the first step after it, at which the
    speed is below ``threshold`` × the peak (a minimum-jerk reach reads 1.739 with 2 %, 1.875 over
    its whole duration). A reach whose speed never falls that low again (the episode ended on
    success while the hand still slowed down) is left out, as are reaches of fewer than ``min_steps`` steps.
    """
    out = []
    for k in np.unique(reach):
        idx = np.flatnonzero(reach == k)
        if idx.size < min_steps:
            continue
        peak = int(idx[np.argmax(speed[idx])])
        low = speed < threshold * speed[peak]
        before = np.flatnonzero(low[:peak])
        after = np.flatnonzero(low[peak:])
        if speed[peak] <= 0.0 or after.size == 0:
            continue
        on = int(before[-1]) if before.size else 0
        moving = speed[on: peak + int(after[0]) + 1]
        out.append(float(moving.max() / moving.mean()))
    return np.asarray(out)


def tremor_band(force: np.ndarray, dt: float, f0: float) -> tuple[float, float]:
    """The tremor in the applied force: its amplitude [N] and how far its band stands out.

    Welch's power spectrum of each axis (10 s windows), summed over the axes; the amplitude is
    √(2 P) of the power P inside f0 ± 1 Hz (a sine's amplitude), the ratio is the band's mean
    power density over that of the bands beside it (1–3 Hz away on either side).
    """
    n = min(force.shape[0], round(10.0 / dt))
    hz, psd = welch(force, fs=1.0 / dt, nperseg=n, axis=0, detrend="linear")
    psd = psd.sum(axis=1)
    band = np.abs(hz - f0) <= 1.0
    near = (np.abs(hz - f0) > 1.0) & (np.abs(hz - f0) <= 3.0)
    df = hz[1] - hz[0]
    return float(np.sqrt(2.0 * psd[band].sum() * df)), float(psd[band].mean() / psd[near].mean())


def overshoot(points: np.ndarray, path: np.ndarray) -> float:
    """How far the end effector went past the path's farthest point from its start [m].

    Measured along the line from the start to that point; negative where it stopped short.
    """
    reach = np.linalg.norm(path - path[0], axis=1)
    u = (path[np.argmax(reach)] - path[0]) / max(reach.max(), 1e-12)
    return float(max((points - path[0]) @ u) - reach.max()) if reach.max() > 0 else 0.0
