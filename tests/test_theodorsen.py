"""Tests of airfoil_rom.theodorsen: C(k), Wagner, Appendix B and the V-g / p-k flutter solvers."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate
from scipy.special import hankel2

from airfoil_rom.classical_flutter import flutter_summary
from airfoil_rom.flutter_equation import aero_matrix, aero_matrix_parts
from airfoil_rom.parameters import SectionParams
from airfoil_rom.pk_method import pk_curves, pk_eigenvalue, pk_flutter
from airfoil_rom.structure import linear_stiffness_matrix, mass_matrix
from airfoil_rom.theodorsen import (
    jones_function,
    lift_coefficient_pitch,
    lift_coefficient_plunge,
    theodorsen_function,
    wagner_function,
)
from airfoil_rom.vg_method import vg_curves, vg_flutter

PAPER = SectionParams()  # mu=100, a=-0.5, x_alpha=0.25, r_alpha=0.5, omega_ratio=0.2


def direct_lm(s, U, a, C, h, alpha):
    """Theodorsen's l, m in tau form, written out independently of the module."""
    w = s * h + U * alpha + (0.5 - a) * s * alpha  # 3/4-chord downwash / b omega_alpha
    l = np.pi * (s**2 * h + U * s * alpha - a * s**2 * alpha + 2 * U * C * w)
    m = np.pi * (
        a * s**2 * h - U * (0.5 - a) * s * alpha - (0.125 + a**2) * s**2 * alpha + 2 * U * (a + 0.5) * C * w
    )
    return l, m


@pytest.fixture(scope="module")
def summary():
    return flutter_summary(PAPER)


# ----------------------------------------------------------------------------- C(k)


def test_theodorsen_matches_hankel_definition():
    # The module uses K1(ik)/(K0(ik)+K1(ik)) (series above k = 1e4); the definition
    # is in Hankel functions.
    # Tolerance: both are ~1e-15 accurate AMOS evaluations; 1e-12 leaves margin.
    k = np.geomspace(1e-4, 1e6, 60)  # crosses the k = 1e4 switch to the series
    H1, H0 = hankel2(1, k), hankel2(0, k)
    ref = H1 / (H1 + 1j * H0)
    np.testing.assert_allclose(theodorsen_function(k), ref, rtol=1e-12, atol=0)


def test_theodorsen_limits():
    # k -> 0: C = 1 - pi k/2 + i k (ln(k/2) + gamma) + O(k^2 ln k), so at k = 1e-6
    # |C - 1| ~ 1.6e-5; tolerance 1e-4.
    c0 = theodorsen_function(1e-6)
    assert abs(c0.real - 1) < 1e-4 and abs(c0.imag) < 1e-4
    # below 1e-100 the expansion is used; it must still be ~1 and finite
    assert abs(theodorsen_function(1e-200) - 1) < 1e-12
    # k -> inf: C = 1/2 - i/(8k) + O(k^-2); at k = 1e6 |C - 1/2| ~ 1.25e-7, tol 1e-6
    assert abs(theodorsen_function(1e6) - 0.5) < 1e-6
    assert np.isfinite(theodorsen_function(1e12))
    # monotone approach: F decreasing from 1 to 1/2, G negative
    k = np.geomspace(1e-3, 1e3, 200)
    C = theodorsen_function(k)
    assert np.all(np.diff(C.real) < 0)
    assert np.all(C.imag < 0)
    assert theodorsen_function(k.reshape(20, 10)).shape == (20, 10)


def test_theodorsen_tabulated_values():
    # Theodorsen (1935) / Bisplinghoff, Ashley & Halfman tables, 4 decimals:
    # F(0.5)=0.5979, G(0.5)=-0.1507, F(1)=0.5394, G(1)=-0.1003 (own computation:
    # 0.597936, -0.150710, 0.539435, -0.100273). Tolerance 1e-4 = table rounding.
    c = theodorsen_function([0.5, 1.0])
    assert abs(c[0].real - 0.5979) < 1e-4
    assert abs(c[0].imag + 0.1507) < 1e-4
    assert abs(c[1].real - 0.5394) < 1e-4
    assert abs(c[1].imag + 0.1003) < 1e-4


def test_jones_close_to_exact():
    k = np.geomspace(0.01, 2.0, 400)
    err = np.abs(theodorsen_function(k) - jones_function(k))
    # Jones' fit is quoted as accurate to a couple of percent; observed max 0.0145.
    assert err.max() < 0.02, err.max()
    assert abs(jones_function(1e-9) - 1) < 1e-6
    assert abs(jones_function(1e9) - 0.5) < 1e-6


# ----------------------------------------------------------------------------- Wagner


def test_wagner_jones_form():
    s = np.array([0.0, 1.0, 10.0])
    ref = 1 - 0.165 * np.exp(-0.0455 * s) - 0.335 * np.exp(-0.3 * s)
    np.testing.assert_allclose(wagner_function(s), ref, rtol=0, atol=1e-15)
    assert wagner_function(0.0) == pytest.approx(0.5, abs=1e-15)


def test_wagner_exact():
    s = np.array([0.0, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 30.0])
    phi = wagner_function(s, exact=True)
    print("\nexact Wagner:", dict(zip(s.tolist(), np.round(phi, 6).tolist(), strict=True)))
    assert phi[0] == 0.5
    assert np.all(np.diff(phi) > 0)
    # independent inverse formula phi = 1 + (2/pi) int G(k) cos(ks)/k dk
    # (sine/cosine forms agree to ~2e-10 in quadrature; tolerance 1e-8)
    for si in (1.0, 10.0):
        f = lambda k: theodorsen_function(k).imag / k if k > 0 else 0.0  # noqa: E731
        i1, _ = scipy.integrate.quad(f, 0, 50, weight="cos", wvar=si, limit=400)
        i2, _ = scipy.integrate.quad(f, 50, np.inf, weight="cos", wvar=si, limlst=100)
        assert wagner_function(si, exact=True) == pytest.approx(1 + 2 / np.pi * (i1 + i2), abs=1e-8)
    # Jones' fit vs exact: observed max 0.0066 (at s ~ 6.5) on [0, 30]; tolerance 0.007.
    # (The brief's "~0.005" does not hold; for large s the exact phi ~ 1 - 1/s
    # while Jones' tends to 1 exponentially, so the gap grows to ~0.0096 at s ~ 90.)
    err = np.abs(phi - wagner_function(s))
    assert err.max() < 0.007, err.max()
    # large-s asymptote from C(p) ~ 1 + p (ln(p/2) + gamma): phi ~ 1 - 1/s + O(ln s/s^2)
    assert wagner_function(200.0, exact=True) == pytest.approx(1 - 1 / 200, abs=1e-3)


# ----------------------------------------------------------------------------- Appendix B


@pytest.mark.parametrize("a", [-0.5, 0.3])
@pytest.mark.parametrize("C", [None, "jones"])
def test_appendix_b_equals_theodorsen(a, C):
    # Appendix B with tau' = U_inf t / b: lift coefficient = l at U = 1, s = ik.
    # Tolerance 1e-12 relative: same arithmetic up to rounding.
    k = np.array([0.01, 0.05, 0.1, 0.3, 0.5, 1.0, 2.0, 5.0])
    Ck = theodorsen_function(k) if C is None else jones_function(k)
    l_h, _ = direct_lm(1j * k, 1.0, a, Ck, 1.0, 0.0)
    l_a, _ = direct_lm(1j * k, 1.0, a, Ck, 0.0, 1.0)
    np.testing.assert_allclose(lift_coefficient_plunge(k, C), l_h, rtol=1e-12, atol=0)
    np.testing.assert_allclose(lift_coefficient_pitch(k, a, C), l_a, rtol=1e-12, atol=0)
    # a callable or constant C is accepted too
    np.testing.assert_allclose(
        lift_coefficient_pitch(k, a, lambda kk: 0.5 + 0 * kk),
        direct_lm(1j * k, 1, a, 0.5, 0, 1)[0],
        rtol=1e-12,
    )


def test_quasi_steady_lift_slope():
    # k -> 0: C_alpha -> 2 pi C(0) = 2 pi; at k = 1e-6 the error is O(k ln k) ~ 1e-4 * 2pi.
    for a in (-0.5, 0.0, 0.3):
        assert abs(lift_coefficient_pitch(1e-6, a) - 2 * np.pi) < 1e-3
    assert abs(lift_coefficient_plunge(1e-6)) < 1e-4  # ~ 2 pi i k


# ----------------------------------------------------------------------------- aero matrix


def test_aero_matrix_generalised_forces():
    rng = np.random.default_rng(1)
    for sec in (PAPER, SectionParams(mu=20, a=0.2, x_alpha=0.1, r_alpha=0.4, omega_ratio=0.7)):
        for _ in range(5):
            s = complex(*rng.normal(size=2))
            U = float(rng.uniform(0.2, 8))
            C = complex(rng.uniform(0.5, 1), -rng.uniform(0, 0.2))
            h, al = rng.normal(size=2)
            l, m = direct_lm(s, U, sec.a, C, h, al)
            ref = np.array([-l, m]) / (np.pi * sec.mu * sec.r_alpha**2)
            Q = aero_matrix(s, U, sec, C)
            np.testing.assert_allclose(Q @ [h, al], ref, rtol=1e-12, atol=1e-15)
            Q2, Q1, Q0 = aero_matrix_parts(sec, C)
            np.testing.assert_allclose(s * s * Q2 + U * s * Q1 + U * U * Q0, Q, rtol=1e-14)
    # steady flow: moment about the EA = lift at the quarter chord times (a + 1/2) b
    l, m = direct_lm(0.0, 3.0, 0.3, 1.0, 0.0, 1.0)
    assert l == pytest.approx(2 * np.pi * 9) and m == pytest.approx(0.8 * l)


# ----------------------------------------------------------------------------- flutter


def _residual(sec, U, p, C):
    """Smallest singular value ratio of p^2 M + K - Q(p, U, C) (zero at a root)."""
    D = p * p * mass_matrix(sec) + linear_stiffness_matrix(sec) - aero_matrix(p, U, sec, C)
    sv = np.linalg.svd(D, compute_uv=False)
    return sv[-1] / sv[0]


def test_vg_and_pk_agree_exact(summary):
    vg, pk = summary["vg"], summary["pk"]
    print(f"\nV-g exact: U_F = {vg['speed']:.10f}, omega_F = {vg['frequency']:.10f}")
    print(f"p-k exact: U_F = {pk['speed']:.10f}, omega_F = {pk['frequency']:.10f}")
    # Both solve the same equation at g = 0 / Re p = 0; 1e-4 relative is the requirement
    # (observed ~1e-13).
    assert pk["speed"] == pytest.approx(vg["speed"], rel=1e-4)
    assert pk["frequency"] == pytest.approx(vg["frequency"], rel=1e-4)
    # the flutter point is a root of the flutter determinant with C(k_F)
    kF = vg["frequency"] / vg["speed"]
    CF = complex(theodorsen_function(kF))
    assert _residual(PAPER, vg["speed"], 1j * vg["frequency"], CF) < 1e-10


def test_vg_jones_matches_lee_price_wong(summary):
    vj, vg = summary["vg_jones"], summary["vg"]
    print(f"\nV-g Jones: U_F = {vj['speed']:.10f}, omega_F = {vj['frequency']:.10f}")
    # Lee, Price & Wong (1999): U_L = 6.2851 (4 decimals given, so |dU| < 1e-3 is generous)
    assert abs(vj["speed"] - 6.2851) < 1e-3, vj["speed"]
    # exact C gives a slightly lower speed (observed -0.45 %); only the sign and
    # rough size are asserted, not tuned.
    rel = (vg["speed"] - vj["speed"]) / vj["speed"]
    print(f"exact vs Jones: {100 * rel:+.3f} %")
    assert -0.01 < rel < 0


def test_pk_jones_agrees_with_vg_jones():
    vj = vg_flutter(PAPER, "jones")
    pj = pk_flutter(PAPER, "jones")
    assert pj["speed"] == pytest.approx(vj["speed"], rel=1e-8)  # same equation, ~1e-13 observed
    assert pj["frequency"] == pytest.approx(vj["frequency"], rel=1e-8)


def test_pk_curves_behaviour():
    U = np.array([1.0, 3.0, 6.0, 6.5, 8.0])
    c = pk_curves(PAPER, "exact", U)
    assert c["p"].shape == (5, 2)
    # below flutter both modes are damped; just above it the pitch mode (1) is not
    assert np.all(c["damping"][:3] < 0)
    assert c["damping"][3, 1] > 0 and c["damping"][4, 1] > 0
    # each point is a converged p-k root: determinant residual with C(Im p / U)
    for i, u in enumerate(U):
        for j in range(2):
            p = c["p"][i, j]
            assert _residual(PAPER, u, p, complex(theodorsen_function(p.imag / u))) < 1e-10
    # a single eigenvalue from a nearby guess reproduces the curve
    p = pk_eigenvalue(PAPER, 3.0, c["p"][1, 1] + 0.01j)
    assert abs(p - c["p"][1, 1]) < 1e-10


def test_vg_curves_shape_and_crossing():
    k = np.geomspace(2.0, 0.02, 50)
    c = vg_curves(PAPER, "exact", k)
    assert c["U"].shape == c["damping"].shape == c["frequency"].shape == (50, 2)
    np.testing.assert_allclose(c["U"], c["frequency"] / k[:, None])
    g = c["damping"][:, 1]
    assert g[0] < 0 and g[-1] > 0  # pitch mode goes unstable


def test_other_section_vg_pk_agree():
    sec = SectionParams(mu=50.0, a=-0.3, x_alpha=0.2, r_alpha=0.5, omega_ratio=0.5)
    vg = vg_flutter(sec, "exact")
    pk = pk_flutter(sec, "exact", U_range=(0.5, 10.0))
    assert pk["speed"] == pytest.approx(vg["speed"], rel=1e-8)
    assert pk["frequency"] == pytest.approx(vg["frequency"], rel=1e-8)


def test_no_crossing_raises():
    with pytest.raises(RuntimeError):
        vg_flutter(PAPER, "exact", k_range=(2.0, 0.5))
    with pytest.raises(RuntimeError):
        pk_flutter(PAPER, "exact", U_range=(0.5, 3.0), n_U=5)


# ----------------------------------------------------------------------------- validation


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, [0.5, 0.0]])
def test_invalid_k(bad):
    for f in (theodorsen_function, jones_function, lift_coefficient_plunge):
        with pytest.raises(ValueError, match=r"^k "):
            f(bad)
    with pytest.raises(ValueError, match=r"^k "):
        lift_coefficient_pitch(bad, -0.5)
    with pytest.raises(ValueError, match=r"^k "):
        vg_curves(PAPER, "exact", bad)


@pytest.mark.parametrize("bad", [0.0, -2.0, math.nan])
def test_invalid_U(bad):
    with pytest.raises(ValueError, match=r"^U "):
        aero_matrix(1j, bad, PAPER, 1.0)
    with pytest.raises(ValueError, match=r"^U "):
        pk_eigenvalue(PAPER, bad, 0.5j)
    with pytest.raises(ValueError, match=r"^U "):
        pk_curves(PAPER, "exact", [1.0, bad])


def test_invalid_other():
    with pytest.raises(ValueError, match=r"^a "):
        lift_coefficient_pitch(0.5, 1.5)
    with pytest.raises(ValueError, match=r"^s "):
        wagner_function(-1.0)
    with pytest.raises(ValueError, match=r"^C "):
        vg_flutter(PAPER, "bogus")
    with pytest.raises(ValueError, match=r"^U_range"):
        pk_flutter(PAPER, "exact", U_range=(0.0, 5.0))
    with pytest.raises(ValueError, match=r"^s "):
        aero_matrix(complex(math.nan, 0), 1.0, PAPER, 1.0)
