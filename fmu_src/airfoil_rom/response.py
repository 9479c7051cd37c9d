"""Post-processing of time histories: extremes, amplitudes, dominant frequency.

Extremes are located between output samples on the cubic Hermite interpolant
of (x, x'), so they do not depend on the output grid to first order: for an
LCO of frequency omega sampled every dt the error is O((omega dt)^4).
"""

from __future__ import annotations

import numpy as np

from .hermite import hermite_stationary_point

__all__ = ["SAMPLES_PER_PERIOD", "local_extrema", "response_summary", "dominant_frequency"]

#: Output samples per shortest structural period (:func:`airfoil_rom.structure.shortest_period`)
#: below which ``airfoil-rom simulate --dt-out`` and an lco sweep refuse the output step. The
#: extremes are read off the cubic Hermite interpolant of (x, x'), whose error for a sinusoid of
#: frequency omega sampled every dt is at most (omega dt)^4/384 of its amplitude: 8 samples per
#: period (omega dt = pi/4) bound it by 1e-3 (measured at 0.3 U_L: alpha_max 0.918087 deg at
#: dt_out 0.1, 0.918061 at 2.0, 0.929 at 5, 1.121 and a frequency of 0.069 instead of 0.244 at 20).
SAMPLES_PER_PERIOD = 8


def local_extrema(t, x, xdot) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Local maxima and minima of x(t) from samples of x and x'.

    Returns (t_max, x_max, t_min, x_min). Between consecutive samples where x'
    changes sign, the stationary point of the cubic Hermite interpolant is
    found in closed form and evaluated.
    """
    t, x, xd = (np.asarray(v, dtype=float) for v in (t, x, xdot))
    dt = np.diff(t)
    s0, s1 = xd[:-1], xd[1:]
    idx = np.flatnonzero((s0 > 0) & (s1 <= 0) | (s0 < 0) & (s1 >= 0))
    tm, xm, kind = [], [], []
    for i in idx:
        h = dt[i]
        th, val = hermite_stationary_point(x[i], x[i + 1], s0[i] * h, s1[i] * h)
        tm.append(t[i] + th * h)
        xm.append(val)
        kind.append(s0[i] > 0)
    tm, xm, kind = np.array(tm), np.array(xm), np.array(kind, dtype=bool)
    return tm[kind], xm[kind], tm[~kind], xm[~kind]


def dominant_frequency(t, x) -> float:
    """Angular frequency (rad per unit t) of the largest spectral peak of x - mean(x).

    Hann window, zero padding to 8x, parabolic interpolation of the log magnitude.
    Returns 0.0 for a constant signal.
    """
    t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
    x = x - x.mean()
    if not np.any(x):
        return 0.0
    dt = t[1] - t[0]
    n = x.size
    nfft = 1 << int(np.ceil(np.log2(8 * n)))
    X = np.abs(np.fft.rfft(x * np.hanning(n), nfft))
    X[0] = 0.0
    j = int(np.argmax(X))
    if 0 < j < X.size - 1:
        a, b, c = np.log(X[j - 1 : j + 2] + 1e-300)
        den = a - 2 * b + c
        j = j + (0.5 * (a - c) / den if den != 0 else 0.0)
    return float(2 * np.pi * j / (nfft * dt))


def response_summary(t, h, alpha, hdot, alphadot, transient: float | None = None) -> dict:
    """Extremes of plunge and pitch (pitch in degrees) and the pitch frequency after ``transient``.

    ``transient`` defaults to half the record. Keys: ``alpha_min_deg``,
    ``alpha_max_deg``, ``h_min``, ``h_max``, ``dominant_frequency`` (omega/omega_alpha
    of pitch), ``n_alpha_maxima`` and the window ``tau_from``, ``tau_to``.
    """
    t = np.asarray(t, dtype=float)
    transient = 0.5 * (t[-1] - t[0]) + t[0] if transient is None else float(transient)
    m = t >= transient
    if m.sum() < 4:
        raise ValueError("transient leaves fewer than 4 samples to analyse")
    tw = t[m]
    out = {"tau_from": float(tw[0]), "tau_to": float(tw[-1])}
    for name, x, xd, scale in (("alpha", alpha, alphadot, 180 / np.pi), ("h", h, hdot, 1.0)):
        x, xd = np.asarray(x)[m], np.asarray(xd)[m]
        _, xmax, _, xmin = local_extrema(tw, x, xd)
        hi = max(x.max(), xmax.max()) if xmax.size else x.max()
        lo = min(x.min(), xmin.min()) if xmin.size else x.min()
        suffix = "_deg" if name == "alpha" else ""
        out[f"{name}_min{suffix}"] = float(lo * scale)
        out[f"{name}_max{suffix}"] = float(hi * scale)
        if name == "alpha":
            out["n_alpha_maxima"] = int(xmax.size)
    out["dominant_frequency"] = dominant_frequency(tw, np.asarray(alpha)[m])
    return out
