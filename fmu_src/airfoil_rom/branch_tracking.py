"""Mode tracking: eigenvalue branches followed by continuity along a parameter, not by sorting.

The classical flutter solvers (:mod:`airfoil_rom.vg_method`, :mod:`airfoil_rom.pk_method`)
follow their two branches this way. From a prediction (:func:`extrapolate`: linear
extrapolation of the last two points) each branch takes the nearest eigenvalue, and a step
is accepted only if every branch's new value is clearly nearer its own prediction than any
other root (less than :data:`ACCEPT` of the distance, :func:`assign_nearest`); otherwise the
step is halved. Near a mode crossing or frequency coalescence, where sorting by frequency
would swap the branches, the steps shrink until the branches are resolved; if they cannot be
(an exact double root) the eigenvectors decide (the modal assurance criterion,
:func:`modal_assurance`). :func:`track_eigenvalues` does this for an eigenproblem given as a
function; the nonlinear branches (p-k, damped V-g) use the same prediction, acceptance ratio
and smallest step in trackers of their own.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

__all__ = [
    "ACCEPT",
    "MIN_STEP",
    "modal_assurance",
    "assign_nearest",
    "extrapolate",
    "march",
    "track_eigenvalues",
]

# A step of the tracker is accepted when each branch's new value is nearer its
# prediction than ACCEPT times the distance to any other root.
ACCEPT = 0.3
MIN_STEP = 1e-9  # smallest tracker step, relative to the span of the parameter


def modal_assurance(V0: np.ndarray, V1: np.ndarray) -> np.ndarray:
    """Modal assurance criterion |v0_i^H v1_j|^2 / (|v0_i|^2 |v1_j|^2) between the columns."""
    n0 = np.sum(np.abs(V0) ** 2, axis=0)
    n1 = np.sum(np.abs(V1) ** 2, axis=0)
    return np.abs(V0.conj().T @ V1) ** 2 / np.outer(n0, n1)


def assign_nearest(pred: np.ndarray, lam: np.ndarray) -> tuple[np.ndarray, bool]:
    """Eigenvalue index for each branch (nearest to its prediction) and whether that is unambiguous."""
    cost = np.abs(lam[:, None] - pred[None, :])  # (eigenvalue, branch)
    rows, cols = linear_sum_assignment(cost)
    idx = np.empty(pred.size, dtype=int)
    idx[cols] = rows
    ok = True
    for j in range(pred.size):
        others = np.delete(cost[:, j], idx[j])
        if others.size and not cost[idx[j], j] < ACCEPT * others.min():
            ok = False
    return idx, ok


def extrapolate(xs: list, ys: list, x: float):
    """Linear extrapolation of ys (arrays) at x from the last two points (constant from one)."""
    if len(xs) < 2:
        return ys[-1]
    return ys[-1] + (ys[-1] - ys[-2]) * ((x - xs[-1]) / (xs[-1] - xs[-2]))


def march(grid, xs: list, values: list, at: list, step, h_min: float, h_lost: float, lost: list, lost_at):
    """The adaptive steps of the nonlinear trackers (p-k, damped V-g) through ``grid[1:]`` from
    ``xs[-1]``, appending to ``xs``, ``values`` and ``at`` (the index in ``xs`` of each grid point).

    ``step(xn, small)`` gives (the branches' values at xn, ok, the index of a branch whose iteration
    failed or None); ``small`` says the step is at most ``h_lost``. A branch that fails on such a step
    is given up (``lost[j] = lost_at(xs[-1])``, the last parameter it was converged at) and the step
    is retried without it; a step that is not ok is halved down to ``h_min``; after an accepted step
    the next is twice as long."""
    for target in grid[1:]:
        target = float(target)
        h = target - xs[-1]
        while True:
            last = abs(h) >= abs(target - xs[-1])
            xn = target if last else xs[-1] + h
            small = abs(xn - xs[-1]) <= h_lost
            value, ok, failed = step(xn, small)
            if failed is not None and small:
                lost[failed] = lost_at(xs[-1])  # give this branch up and retry the step without it
                continue
            if not ok and (failed is not None or abs(xn - xs[-1]) > h_min):
                h = 0.5 * (xn - xs[-1])
                continue
            xs.append(xn)
            values.append(value)
            if last:
                break
            h = 2.0 * (xn - xs[-2])
        at.append(len(xs) - 1)


def track_eigenvalues(eig, x: np.ndarray):
    """Follow the eigenvalues of ``eig(x, pred) -> (lam, V)`` by continuity along the monotone grid ``x``.

    ``pred`` is the prediction of the branches at x (None at x[0]); an
    eigenproblem that depends on the branch (the V-g problem with viscous
    damping) starts its iteration from it, a linear one ignores it.

    Between grid points the step is halved while the nearest-eigenvalue
    assignment is ambiguous (:func:`assign_nearest`); at the smallest step the
    eigenvectors decide. Returns (x_fine, lam_fine (n_fine, m), at) with
    ``at`` the indices of the grid points in the fine track. The branches are
    ordered at x[0] by decreasing Re lambda.
    """
    lam, V = eig(x[0], None)
    order = np.argsort(-lam.real)
    xs, L, Vs, at = [float(x[0])], [lam[order]], [V[:, order]], [0]
    h_min = MIN_STEP * abs(x[-1] - x[0])
    for target in x[1:]:
        h = float(target) - xs[-1]
        while True:
            remaining = float(target) - xs[-1]
            last = abs(h) >= abs(remaining)
            xn = float(target) if last else xs[-1] + h
            pred = extrapolate(xs, L, xn)
            lam, V = eig(xn, pred)
            idx, ok = assign_nearest(pred, lam)
            if not ok and abs(xn - xs[-1]) > h_min:
                h = 0.5 * (xn - xs[-1])
                continue
            if not ok:  # an (almost) exact double root: continuity of the eigenvectors decides
                r, c = linear_sum_assignment(-modal_assurance(Vs[-1], V))
                idx = c[np.argsort(r)]
            xs.append(xn)
            L.append(lam[idx])
            Vs.append(V[:, idx])
            if last:
                break
            h = 2.0 * (xn - xs[-2])
        at.append(len(xs) - 1)
    return np.array(xs), np.array(L), np.array(at)
