"""Branch switching: the branch of periodic orbits born at a period doubling or a pitchfork.

:func:`switch_branch` starts the new branch at a bifurcation that
:func:`airfoil_rom.continuation.continue_branch` located (period 2T at a period doubling, T at
a pitchfork) and continues it. It finds the new orbit by a time simulation from the old orbit
displaced along the critical eigenvector (supercritical case) or else by Newton's method with
the old orbit deflated (Farrell, Birkisson & Funke 2015), so that the iteration cannot fall
back onto it.

References
----------
Farrell, P.E., Birkisson, A., Funke, S.W., 2015. Deflation techniques for finding distinct
solutions of nonlinear partial differential equations. SIAM J. Sci. Comput. 37, A2026-A2045.
Seydel, R., 2010. Practical Bifurcation and Stability Analysis, 3rd ed. Springer.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .arclength import BranchPoint
from .bifurcation_events import Bifurcation
from .continuation import PARAMETERS, Branch, continue_branch
from .periodic_orbits import ShootingError, floquet, newton_orbit, settle_guess

__all__ = ["switch_branch"]


def _deflated_newton(flow, y_guess, T_guess, known, tol=1e-10, max_iter=25):
    """Shooting Newton at fixed parameter with the known solutions deflated (Farrell, Birkisson
    & Funke 2015): F_d = m(u) F with m(u) = prod_k (1/|u - u_k|^2 + 1) over the known (y0, T),
    so that Newton cannot return to them. Returns (y0, T, M) or raises ShootingError."""
    n, iad = flow.n, flow.iad
    u = np.concatenate([y_guess, [T_guess]])
    sc = np.concatenate([np.full(n, np.max(np.abs(y_guess))), [T_guess]])
    for _ in range(max_iter):
        y0, T = u[:n], u[n]
        yT, M, _ = flow.propagate(y0, T)
        F = np.concatenate([yT - y0, [y0[iad]]])
        if np.max(np.abs(F[:n])) / np.max(np.abs(y0)) < tol:
            return y0, T, M
        J = np.zeros((n + 1, n + 1))
        J[:n, :n] = M - np.eye(n)
        J[:n, n] = flow.rhs(yT)
        J[n, iad] = 1.0
        m, grad = 1.0, np.zeros(n + 1)
        for uk in known:
            d = (u - uk) / sc
            r2 = float(d @ d)
            mk = 1.0 / r2 + 1.0
            gk = -2.0 * d / sc / r2**2
            grad = grad * mk + m * gk
            m *= mk
        Jd = m * J + np.outer(F, grad)
        du = np.linalg.solve(Jd, -m * F)
        lam = 1.0
        while abs(lam * du[n]) > 0.3 * T:
            lam *= 0.5
        u = u + lam * du
        if not np.all(np.isfinite(u)) or u[n] <= 0:
            break
    raise ShootingError("deflated Newton did not converge")


def switch_branch(
    branch: Branch,
    bif: Bifurcation,
    p_end: float,
    deltas=(2e-3, 1e-2, 3e-2),
    eps=(0.02, 0.1, 0.3),
    **kw,
) -> Branch:
    """Start the branch born at a period doubling (period 2T) or a pitchfork (period T) and
    continue it towards p_end.

    First (supercritical bifurcation) on the side where the old orbit is unstable, at p* +- 0.01
    to 0.02 of the parameter scale: a time simulation from the old orbit displaced along the
    critical eigenvector v settles on the new, stable orbit, which shooting converges. Otherwise
    the new orbit is sought at fixed parameter p* +- delta (both sides), from the old orbit
    displaced along v by eps max|y0|, by Newton's method with the old orbit deflated (taken
    once and twice for the period doubling), so that the iteration cannot fall back onto it.
    """
    if bif.type not in ("period_doubling", "pitchfork", "branch_point"):
        raise ValueError(f"branch switching needs a period doubling or a pitchfork, got {bif.type!r}")
    fam = branch.family
    pt = bif.point
    k = 2 if bif.type == "period_doubling" else 1
    v = bif.eigenvector / np.max(np.abs(bif.eigenvector))
    scale = float(np.max(np.abs(pt.y0)))
    iad = fam.flow(pt.p).iad
    lo, hi = PARAMETERS[fam.param][1]
    last = None

    def nearby(ds):
        """(p, its flow) at p* +- delta of the parameter's scale for each delta, inside its range."""
        for delta in ds:
            for side in (1.0, -1.0):
                p = pt.p + side * delta * PARAMETERS[fam.param][0]
                if lo <= p <= hi:
                    yield p, fam.flow(p)

    def new_branch(y, T, p):
        """Continue the new orbit (y, T) found at parameter p, in a family set at p."""
        fam2 = dataclasses.replace(fam, **{fam.param: float(p)})
        label = f"{bif.type} branch at {fam.param} = {pt.p:.4f}"
        return continue_branch(fam2, (y, T, p), p_end, label=label, symmetric=False, **kw)

    # 1. supercritical case: where the old orbit is unstable the new one is stable, and a time
    # simulation from the old orbit displaced along v settles on it (robust: no guess of its size)
    for p, flow in nearby((0.1, 0.2, 0.05, 0.02)):
        try:
            ys, Ts, Ms, _, _ = newton_orbit(flow, pt.y0, pt.T)
            if not _same_orbit(ys, Ts, pt, scale):
                continue  # Newton went to another orbit (e.g. of half the period)
            if max(abs(floquet(Ms, flow.rhs(ys))[1])) <= 1.0:
                continue  # the old orbit is stable here: the new one (if any) is not
            yg, Tg, _ = settle_guess(
                flow.system,
                ys + 0.02 * scale * v,
                t_settle=60 * k * Ts,
                t_record=12 * k * Ts,
                max_period_count=4 * k,
            )
            y, T, _, _, _ = newton_orbit(flow, yg, Tg)
        except (ShootingError, np.linalg.LinAlgError, ValueError) as exc:
            last = exc
            continue
        if abs(T - k * Ts) > 0.05 * k * Ts:
            continue
        if k == 2 and np.max(np.abs(flow.propagate(y, T / 2, jac=False)[0] - y)) < 1e-4 * scale:
            continue  # the old orbit again
        if k == 1 and np.max(np.abs(y - ys)) < 1e-4 * scale:
            continue
        return new_branch(y, T, p)
    # 2. otherwise: Newton with the old orbit deflated, close to the bifurcation
    for p, flow in nearby(deltas):
        # the old orbit at p (a polished copy, to deflate)
        try:
            ys, Ts, _, _, _ = newton_orbit(flow, pt.y0, pt.T)
        except ShootingError as exc:
            last = exc
            continue
        if not _same_orbit(ys, Ts, pt, scale):
            continue
        # the old orbit taken k times, and (for the doubling) once: both deflated
        known = [np.concatenate([ys, [k * Ts]])] + ([np.concatenate([ys, [Ts]])] if k == 2 else [])
        for e in eps:
            for sg in (1.0, -1.0):
                y0 = ys + sg * e * scale * v
                y0[iad] = 0.0
                try:
                    y, T, M = _deflated_newton(flow, y0, k * Ts, known)
                except (ShootingError, np.linalg.LinAlgError) as exc:
                    last = exc
                    continue
                # a genuine new orbit: period near k T*, not the old one (nor at another phase)
                # born at the bifurcation: near the old orbit and its period k T* (within 2 %;
                # deflation may also find unrelated orbits far away)
                if abs(T - k * Ts) > 0.02 * k * Ts or np.max(np.abs(y - ys)) > 0.3 * scale:
                    continue
                yT2 = flow.propagate(y, T / k, jac=False)[0] if k == 2 else None
                if k == 2 and np.max(np.abs(yT2 - y)) < 1e-4 * scale:
                    continue  # the period-1 orbit again
                if k == 1 and np.max(np.abs(y - ys)) < 1e-4 * scale:
                    continue
                return new_branch(y, T, p)
    raise ShootingError(f"branch switching at {fam.param} = {pt.p:.6g} failed: {last}")


def _same_orbit(ys, Ts, pt: BranchPoint, scale: float) -> bool:
    """The old orbit, polished at a nearby parameter: same period (5 %) and nearby section point."""
    return abs(Ts - pt.T) < 0.05 * pt.T and float(np.max(np.abs(ys - pt.y0))) < 0.3 * scale
