"""Pseudo-arclength continuation of the LCOs: agreement with time simulations and a describing function.

Independent references: the library's time integrator (a different code path from the
shooting propagator), bisection on time simulations for a fold, and the describing function
of the freeplay spring (an approximate, first-harmonic method written separately here).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import airfoil_rom as ar
from airfoil_rom import branch_switching, describing_function
from airfoil_rom import continuation as co
from airfoil_rom import periodic_orbits as po


@pytest.fixture(scope="module")
def to_fold(U_L):
    """The stable asymmetric LCO at 0.72 U_L (reached from alpha(0) = 3 deg) continued upwards
    until its fold."""
    fam = co.SystemFamily(speed_ratio=0.72, U_L=U_L)
    orb = po.find_periodic_orbit(fam.system(0.72))
    assert not orb.symmetric and orb.stable
    return co.continue_branch(fam, orb, 0.8, ds=0.05, stop_at=("fold",), max_steps=30)


def _simulated(system, y0, T, n_periods, h=0.01):
    """Period (mean spacing of the returns to the section value) and pitch extremes of a library
    time simulation from y0; extremes on the Hermite of (alpha, alpha') between outputs."""
    res = ar.simulate(system, y0, t_end=round(n_periods * T + 1.0, 2), dt_out=h, h_max=h)
    tmax, amax, _, amin = ar.local_extrema(res.t, res.alpha, res.alphadot)
    t_ret = tmax[np.abs(amax - y0[system.i_alpha]) < 1e-7]
    return (t_ret[-1] - t_ret[0]) / (len(t_ret) - 1), amax.max(), amin.min()


def test_continued_stable_points_equal_time_simulation(to_fold):
    """Every stable point of the branch (three checked): the library integrator started on it
    keeps the period to 1e-6 (relative) and the pitch extremes to 1e-4 deg."""
    stable = [p for p in to_fold.points if p.stable]
    assert len(stable) >= 3
    fam = to_fold.family
    for p in stable[:: max(1, len(stable) // 3)][:3]:
        T, amax, amin = _simulated(fam.system(p.p), p.y0, p.T, 4)
        assert abs(T - p.T) <= 1e-6 * p.T, (p.p, T, p.T)
        assert abs(math.degrees(amax - p.alpha_max)) < 1e-4
        assert abs(math.degrees(amin - p.alpha_min)) < 1e-4


def _stays_asymmetric(system, y0, t_end=1500.0) -> bool:
    """Time simulation from y0: True if the last 150 tau are still asymmetric (the mean of the
    pitch extremes off zero by more than 0.05 deg; on the asymmetric LCO near the fold it is
    ~0.14 deg, on the symmetric LCO it is 0)."""
    res = ar.simulate(system, y0, t_end=t_end, dt_out=0.1)
    a = np.degrees(res.alpha[res.t > t_end - 150.0])
    return abs(0.5 * (a.max() + a.min())) > 0.05


def test_fold_agrees_with_bisection_on_time_simulations(to_fold):
    """Above the fold the asymmetric LCO no longer exists and a simulation started on it ends on
    the symmetric LCO. Bisection to 1e-4 in U/U_L (7 halvings of 0.01) on 1500-tau runs from the
    last stable point; the fold must lie within 1e-3 of the bisection (its resolution plus the
    delay near the fold, where the escape from the ghost of the orbit takes ~1/sqrt(distance)
    periods: a run of 1500 tau resolves distances down to a few 1e-4; measured difference 4e-5)."""
    folds = [b for b in to_fold.bifurcations if b.type == "fold"]
    assert len(folds) == 1
    p_fold = folds[0].p
    start = [p for p in to_fold.points if p.stable and p.p < p_fold][-1]
    fam = to_fold.family
    lo, hi = start.p, p_fold + 0.01
    assert _stays_asymmetric(fam.system(lo), start.y0)
    assert not _stays_asymmetric(fam.system(hi), start.y0)
    while hi - lo > 1e-4:
        mid = 0.5 * (lo + hi)
        if _stays_asymmetric(fam.system(mid), start.y0):
            lo = mid
        else:
            hi = mid
    assert abs(p_fold - 0.5 * (lo + hi)) < 1e-3, (p_fold, lo, hi)


def _describing_function_amplitude(system, d):
    """Pitch amplitude of the freeplay LCO by the describing function, written here from scratch:
    N(A) = 1 - (2/pi)(asin(d/A) + (d/A) sqrt(1 - (d/A)^2)), and the linear system with pitch
    stiffness N k_alpha must be at its flutter boundary (an eigenvalue pair on the imaginary axis)."""
    from scipy.optimize import brentq

    def growth(N):
        A = system.A0.copy()
        A[:, system.i_alpha] += N * system.e
        ev = np.linalg.eigvals(A)
        return ev[np.abs(ev.imag) > 1e-9].real.max()

    # the flutter boundary of the equivalent linear system: the largest N at which the
    # oscillatory growth rate changes sign (scanned down from N = 1)
    Ns = np.linspace(1.0, 0.01, 100)
    g = [growth(N) for N in Ns]
    i = next(k for k in range(len(Ns) - 1) if g[k] < 0 <= g[k + 1])
    Nc = brentq(growth, Ns[i + 1], Ns[i])

    def N_of(A):
        x = d / A
        return 1 - (2 / math.pi) * (math.asin(x) + x * math.sqrt(1 - x * x))

    return brentq(lambda A: N_of(A) - Nc, d * 1.000001, 1000 * d)


def test_freeplay_lco_amplitude_agrees_with_describing_function(U_L):
    """eta_k = 0 at 0.9 U_L: the stable symmetric LCO against the describing function. The
    describing function keeps only the first harmonic; tolerance 8 % (measured 4.3 %), and the
    library's describing-function routine must equal the one written here."""
    st = ar.PitchStiffness(alpha_s=math.radians(0.5), eta_k=0.0)
    s = ar.aeroelastic_system(0.9 * U_L, stiffness=st)
    orb = po.find_periodic_orbit(s)
    assert orb.symmetric and orb.stable
    A_lco = 0.5 * (orb.alpha_max - orb.alpha_min)
    A_df = _describing_function_amplitude(s, st.alpha_s)
    assert abs(A_df - A_lco) < 0.08 * A_lco, (math.degrees(A_df), math.degrees(A_lco))
    lib = describing_function.describing_function_amplitude(0.9, co.SystemFamily(eta_k=0.0, U_L=U_L))
    assert math.isclose(lib, A_df, rel_tol=1e-9)


def test_the_typed_entry_point_ends_at_to_exactly_with_every_point_between():
    """speed_ratio_branch (the continuation command's library call) from 0.8 to 0.78: the last
    point is corrected at 0.78 itself, none lies beyond it."""
    lco, br = co.speed_ratio_branch(0.8, 0.78, ds=0.05)
    assert br.reached and br.end == "reached"
    assert br.points[-1].p == pytest.approx(0.78, abs=1e-12)
    assert all(0.78 - 1e-12 <= p.p <= 0.8 + 1e-12 for p in br.points)
    assert all(p.stable for p in br.points)  # the symmetric LCO is stable down to ~0.737
    assert lco.speed_ratio == pytest.approx(0.8, rel=1e-12) and lco.dominant_harmonic == 1


@pytest.mark.parametrize(
    "kw, name",
    [
        ({"start_ratio": 7.0, "to_ratio": 0.5}, "speed_ratio"),
        ({"start_ratio": 0.8, "to_ratio": -1.0}, "to"),
        ({"start_ratio": 0.8, "to_ratio": 0.7, "ds": -1}, "ds"),
    ],
)
def test_the_typed_entry_point_refuses_bad_input_naming_the_parameter(kw, name):
    with pytest.raises(ar.parameters.ParameterRangeError) as exc:
        co.speed_ratio_branch(**kw)
    assert exc.value.name == name


def test_the_pure_cubic_branch_ends_at_the_hopf_point_of_the_linear_system(U_L):
    """alpha_s = 0: the orbit shrinks as sqrt(U - U_H) to the Hopf point U_H = U_L of the linear
    system (the cubic term vanishes at the equilibrium). The library ends the branch there with a
    ``hopf`` bifurcation at p = 1 to 1e-9 (its root of the linear growth rate); an independent
    estimate extrapolates the last two amplitudes' squares linearly to zero (the normal form
    A^2 ~ U - U_H; within 2e-3 of 1 measured on this branch: its steps are 0.02-0.03 apart)."""
    st = ar.PitchStiffness(alpha_s=0.0, eta_k=3.0)
    _, br = co.speed_ratio_branch(1.1, 0.9, stiffness=st, U_L=U_L)
    assert br.end == "hopf" and not br.reached
    (hopf,) = [b for b in br.bifurcations if b.type == "hopf"]
    assert abs(hopf.p - 1.0) < 1e-9
    (p1, a1), (p2, a2) = [(pt.p, pt.alpha_max**2) for pt in br.points[-2:]]
    assert abs(p2 - a2 * (p1 - p2) / (a1 - a2) - 1.0) < 2e-3
    assert abs(hopf.point.T - 2 * math.pi / ar.flutter_speed().frequency) < 1e-6 * hopf.point.T


def test_family_rejects_unknown_parameter():
    with pytest.raises(ValueError, match="param"):
        co.SystemFamily(param="mu")


def test_period_doubling_switches_onto_the_doubled_branch(U_L):
    """The asymmetric LCO continued down from 0.72 U_L loses stability at a period doubling (a
    real multiplier through -1); the branch born there has twice the period and is a genuine
    period-2 orbit (its state after one old period differs from its start), and a library time
    simulation started on its first point keeps it (period to 1e-6, extremes to 1e-4 deg) if it
    is stable."""
    fam = co.SystemFamily(speed_ratio=0.72, U_L=U_L)
    orb = po.find_periodic_orbit(fam.system(0.72))
    br = co.continue_branch(fam, orb, 0.3, stop_at=("period_doubling",), max_steps=40)
    pd = [b for b in br.bifurcations if b.type == "period_doubling"]
    assert pd, br.stop_reason
    assert abs(pd[0].critical + 1.0) < 1e-3  # located where the multiplier is -1
    new = branch_switching.switch_branch(br, pd[0], 0.3, max_steps=2)
    p = new.points[0]
    T1 = pd[0].point.T
    assert abs(p.T - 2 * T1) < 0.05 * T1, (p.T, T1)
    flow = fam.flow(p.p) if p.p in fam._cache else co.SystemFamily(speed_ratio=p.p, U_L=U_L).flow(p.p)
    y_half = flow.propagate(p.y0, 0.5 * p.T, jac=False)[0]
    assert np.abs(y_half - p.y0).max() > 1e-4 * np.abs(p.y0).max()
    if p.stable:
        T, amax, amin = _simulated(flow.system, p.y0, p.T, 3)
        assert abs(T - p.T) <= 1e-6 * p.T
        assert abs(math.degrees(amax - p.alpha_max)) < 1e-4
