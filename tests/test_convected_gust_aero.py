"""Convected (frozen) vertical gust: Sears' function and Kussner's function against the lattice.

The gust g = w_g/U_inf (positive up) is given at the leading edge x = -1 and convected with the
flow: it reaches the collocation point x_i after (x_i + 1) in tau' = U t / b, so the harmonic
gust g = e^{i k tau'} at the leading edge is W_i = e^{-i k (x_i + 1)} (e^{+i k tau'} time
dependence: the later a point is reached, the more its phase lags). The reference is Sears'
function referred to the leading edge, C_L/g = 2 pi S(k) e^{-i k} (Sears' own S(k) refers the
gust to the mid-chord); its step response is Kussner's function, C_L = 2 pi psi(tau').

References, independent of the lattice and written in the tests (test_gust_loads_references.py:
S_LE and psi with their own quadrature); the library's functions are checked here too:

* S(k) = C(k) (J0 - i J1) + i J1 (the library) equals 2 / (pi k (H0^(2)(k) - i H1^(2)(k))), the
  closed form of Sears (1941), written here from scipy's Hankel functions; |S| -> 1/sqrt(2 pi k)
  and arg(S e^{-ik}) -> -pi/4 as k -> infinity.
* psi(s) by the library's inversion of the real part of S e^{-ik} is checked against the
  inversion of the imaginary part, psi(s) = -(2/pi) int Im[S e^{-ik}] (1 - cos ks)/k dk,
  written here (the two agree only if the transform is causal and correctly signed).

Tolerances: lattice bounds are 1.5 x the errors measured on the paper's lattice (M = 40, 200 wake
elements, w = 0.996; ROM R = 20 without static correction), listed below. The Kussner comparison
leaves out |tau' - 2| < 0.25, where the gust front passes the trailing edge: there the lattice has
a transient of about one element's width whose peak does not fall with M (0.061, 0.057, 0.057 of
psi at M = 40, 80, 160 for the library's front spread over one element, 0.079, 0.075, 0.072 for
the sharp front) but whose area halves (2.1e-3, 1.1e-3, 5.7e-4 spread; 4.7e-3, 2.4e-3, 1.2e-3
sharp): a first-order error of an impulse, not of the lift history. The ROM's transient there is
larger (peak 0.54): the continuous conversion's input term is least accurate at high frequency.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import hankel2
from test_gust_loads_references import kussner, sears_le

import airfoil_rom as ar
from airfoil_rom import theodorsen
from airfoil_rom.coupling import load_vectors
from airfoil_rom.lift_response import gust_step_response
from airfoil_rom.vortex_lattice import discrete_matrices, kernel_matrices, lattice_geometry

KS = (0.05, 0.1, 0.25, 0.5, 1.0, 1.5, 2.0)
MARGIN = 1.5
#: |C_L|/|C_L,Sears| - 1 (absolute value, rounded up at the 4th decimal) and the phase error in
#: degrees (absolute, rounded up at the 2nd decimal), measured at KS. Signed, discrete:
#: +0.50 -0.97 +0.73 +0.92 +1.28 -1.96 -6.49 %, -0.88 -0.18 +0.33 -0.04 -1.38 -2.53 -0.71 deg;
#: ROM: +0.18 -1.69 -0.89 -2.40 -7.04 -17.16 -23.30 %, -1.45 -1.06 -1.26 -2.59 -4.91 -3.92 +7.00 deg.
SEARS_MEASURED = {
    "discrete": (
        (0.0050, 0.0097, 0.0073, 0.0093, 0.0129, 0.0197, 0.0650),
        (0.89, 0.18, 0.34, 0.05, 1.39, 2.54, 0.72),
    ),
    "rom": (
        (0.0018, 0.0170, 0.0090, 0.0240, 0.0704, 0.1716, 0.2330),
        (1.45, 1.07, 1.27, 2.60, 4.92, 3.93, 7.00),
    ),
}
#: max |C_L/(2 pi) - psi| over TAU outside the trailing-edge window, measured (rounded up)
KUSSNER_MEASURED = {"discrete": 0.0126, "rom": 0.0535}
TAU = np.linspace(0.1, 20.0, 200)
AWAY = np.abs(TAU - 2.0) >= 0.25


S_GRID = np.concatenate([np.linspace(0.1, 1.9, 37), np.linspace(2.0, 10.0, 41), np.linspace(11.0, 50.0, 40)])


@pytest.fixture(scope="module")
def psi_exact():
    return kussner(TAU)  # the exact function written in the tests (test_gust_loads_references.py)


@pytest.fixture(scope="module")
def psi_grid():
    return kussner(S_GRID)


# --------------------------------------------------------------------------- Sears
def test_sears_function_equals_its_hankel_form():
    k = np.array([0.01, 0.1, 0.5, 1.0, 2.0, 5.0, 20.0])
    ref = 2.0 / (np.pi * k * (hankel2(0, k) - 1j * hankel2(1, k)))
    assert np.allclose(theodorsen.sears_function(k), ref, rtol=1e-12)
    assert theodorsen.sears_function(0.0) == 1.0


def test_sears_function_tends_to_its_high_frequency_form():
    # |S| sqrt(2 pi k) = 1 - O(1/k) and arg(S e^{-ik}) = -pi/4 + O(1/k): measured 3.1e-6 and
    # 1.2e-3 at k = 100, so the bounds 1e-5 and 3e-3
    k = 100.0
    S = theodorsen.sears_function(k)
    assert abs(abs(S) * math.sqrt(2 * math.pi * k) - 1) < 1e-5
    assert abs(np.angle(S * np.exp(-1j * k)) + math.pi / 4) < 3e-3


def test_leading_edge_and_mid_chord_references_differ_by_the_convection_delay():
    k = np.array([0.2, 1.0])
    le = theodorsen.lift_coefficient_sears(k, "leading_edge")
    mid = theodorsen.lift_coefficient_sears(k, "mid_chord")
    assert np.allclose(le, mid * np.exp(-1j * k), rtol=1e-14)


@pytest.mark.parametrize("model", ["discrete", "rom"])
def test_convected_gust_lift_against_sears(model):
    ks = np.array(KS)
    C = ar.lift_transfer(ks, "sears", -0.5, model)
    ref = 2 * np.pi * sears_le(ks)
    amp_m, ph_m = SEARS_MEASURED[model]
    for i, k in enumerate(KS):
        e = ar.lift_errors(C[i], ref[i])
        print(f"Sears {model} k={k}: {100 * e['amplitude_error']:+.2f} %, {e['phase_error_deg']:+.2f} deg")
        assert abs(e["amplitude_error"]) < MARGIN * amp_m[i], (k, e)
        assert abs(e["phase_error_deg"]) < MARGIN * ph_m[i], (k, e)


def _discrete_sears(k: float, lat: ar.LatticeParams) -> complex:
    """Eq. (14) for W_i = e^{-ik(x_i + 1)}, written from the lattice matrices."""
    d = discrete_matrices(lat)
    Ka, Kw = kernel_matrices(lat)
    _, xc = lattice_geometry(lat)
    dx = lat.dx
    z = np.exp(1j * k * dx)
    W = np.exp(-1j * k * (xc + 1.0))
    Gw = np.linalg.solve(z * d["Ad"] - d["Bd"], d["G"] @ W) * (z - 1.0)
    Ga = np.linalg.solve(Ka, W - Kw @ Gw)
    F1, F2, _, _ = load_vectors(lat, 0.0)
    return complex((F1 + (np.sqrt(z) - 1 / np.sqrt(z)) / dx * F2) @ Ga)


def _lattice(M: int) -> ar.LatticeParams:
    return ar.LatticeParams() if M == 40 else ar.LatticeParams.from_wake_length(M, 10.0, 0.996)


def test_separately_written_lattice_equals_the_library_for_the_convected_gust():
    lib = ar.lift_transfer(np.array([0.5, 2.0]), "sears", -0.5, "discrete")
    own = [_discrete_sears(k, _lattice(40)) for k in (0.5, 2.0)]
    assert np.allclose(lib, own, rtol=1e-12)


@pytest.mark.parametrize("k", [1.0, 2.0])
def test_convected_gust_lift_converges_at_first_order_in_M(k):
    """Measured |C - C_S|/|C_S|: 1.1e-2, 5.5e-3, 2.7e-3 (k = 1) and 6.5e-2, 3.2e-2, 1.6e-2 (k = 2)
    at M = 40, 80, 160 (wake 10 semichords): ratios 0.45-0.52, bound [0.4, 0.65]. At k <= 0.1 the
    wake's truncation floor (0.5 %, 0.9 deg at k = 0.05) dominates and does not fall with M."""
    ref = 2 * np.pi * sears_le(k)
    e = [abs(_discrete_sears(k, _lattice(M)) / ref - 1) for M in (40, 80, 160)]
    assert 0.4 < e[1] / e[0] < 0.65 and 0.4 < e[2] / e[1] < 0.65, e


# --------------------------------------------------------------------------- Kussner
def test_exact_kussner_function_by_two_inversions(psi_exact):
    """The library inverts Re[S e^{-ik}]; here the imaginary part is inverted (agreement measured
    2e-8 or better at these s; bound 1e-6)."""

    def im(k):  # ~ ln k near 0 (integrable), ~ k^-3/2 at infinity
        return (theodorsen.sears_function(k) * np.exp(-1j * k)).imag / k

    a = quad(im, 0.0, 1.0, limit=200)[0] + quad(im, 1.0, 200.0, limit=2000)[0] + quad(im, 200.0, np.inf)[0]
    for s in (0.5, 2.0, 8.0):
        b0 = quad(lambda k, s=s: im(k) * math.cos(k * s), 0.0, 1.0, limit=200)[0]
        b1 = quad(im, 1.0, 50.0, weight="cos", wvar=s, limit=400)[0]
        b2 = quad(im, 50.0, np.inf, weight="cos", wvar=s, limlst=100)[0]
        ref = -(2.0 / np.pi) * (a - b0 - b1 - b2)
        assert theodorsen.kussner_function(s) == pytest.approx(ref, abs=1e-6)
    assert np.all(np.diff(psi_exact) > 0) and 0.0 < psi_exact[0] < psi_exact[-1] < 1.0


@pytest.mark.parametrize(("approximation", "measured"), [("sears_sparks", 0.0946), ("three_term", 0.0153)])
def test_kussner_approximations_are_as_accurate_as_measured(approximation, measured, psi_grid):
    """Max |psi_approx - psi| for s in [0.1, 50]: Sears & Sparks 0.0946 (at s = 0.2: the
    exponentials miss the sqrt(s) start), the three-term fit 0.0153 (at s = 0.3); measured on this
    grid, rounded up, bound 1.1 x (both are fixed formulas)."""
    e = np.abs(theodorsen.kussner_function(S_GRID, approximation) - psi_grid).max()
    print(f"Kussner {approximation}: max error {e:.4f}")
    assert 0.5 * measured < e < 1.1 * measured


@pytest.mark.parametrize("model", ["discrete", "rom"])
def test_sharp_edged_gust_lift_follows_kussner(model, psi_exact):
    cl = gust_step_response(TAU, model, convected=True) / (2 * np.pi)
    e = np.abs(cl - psi_exact)
    print(f"Kussner {model}: max error {e[AWAY].max():.4f} (|tau - 2| >= 0.25), {e[~AWAY].max():.4f} inside")
    assert e[AWAY].max() < MARGIN * KUSSNER_MEASURED[model]
    # the late lift: the frozen-structure lift tends to 2 pi like psi
    late = gust_step_response(np.array([200.0]), model, convected=True)[0] / (2 * np.pi)
    assert late == pytest.approx(1.0, abs=2e-3)  # as the uniform gust's (tests/test_gust.py)


def _sharp_gust_march(lat: ar.LatticeParams, tau_end: float):
    """Eq. (14) marched with the sharp front sampled (W_i^n = 1 once n dx >= x_i + 1), written here."""
    d = discrete_matrices(lat)
    Ka, Kw = kernel_matrices(lat)
    _, xc = lattice_geometry(lat)
    P, Adi, dx = np.linalg.inv(Ka), np.linalg.inv(d["Ad"]), lat.dx
    n_end = int(np.ceil(tau_end / dx)) + 2
    t = dx * np.arange(n_end + 1)
    W = (t[:, None] >= xc[None, :] + 1.0 - 1e-12).astype(float)
    Gw = np.zeros(lat.n_wake)
    Ga = np.zeros((n_end + 1, lat.n_chord))
    for n in range(1, n_end + 1):
        Gw = Adi @ (d["Bd"] @ Gw + d["G"] @ (W[n] - W[n - 1]))
        Ga[n] = P @ (W[n] - Kw @ Gw)
    F1, F2, _, _ = load_vectors(lat, 0.0)
    cl = Ga[1:-1] @ F1 + ((Ga[2:] - Ga[:-2]) / (2 * dx)) @ F2
    return t[1:-1], cl / (2 * np.pi)


def test_sharp_edged_gust_lift_converges_at_first_order_in_M(psi_exact):
    """Max error outside the trailing-edge window, measured 0.0132, 0.0065, 0.0033 at M = 40, 80,
    160 (ratios 0.50); the library's spread front (M = 40) is within it."""
    errs = []
    sel = AWAY & (TAU <= 10.0)  # the largest errors are at tau' < 3
    for M in (40, 80, 160):
        t, c = _sharp_gust_march(_lattice(M), 10.5)
        errs.append(np.abs(np.interp(TAU[sel], t, c) - psi_exact[sel]).max())
    assert 0.4 < errs[1] / errs[0] < 0.65 and 0.4 < errs[2] / errs[1] < 0.65, errs
    lib = gust_step_response(TAU, "discrete", convected=True) / (2 * np.pi)
    assert np.abs(lib - psi_exact)[AWAY].max() < errs[0]


def test_convected_and_uniform_steps_agree_once_the_gust_covers_the_chord():
    # after the front has passed (tau' > 2) both lifts approach 2 pi; the convected one lags
    # Wagner's by about the chord's transit time, so psi(tau) < phi(tau)
    tau = np.array([4.0, 10.0, 40.0])
    conv = gust_step_response(tau, "discrete", convected=True)
    unif = gust_step_response(tau, "discrete")
    assert np.all(conv < unif)
    assert abs(conv[-1] / unif[-1] - 1) < 0.01  # exact psi(40) = 0.9690, phi(40) = 0.9703


def test_cli_lift_sears_json_matches_the_library(capsys):
    import json

    from airfoil_rom.cli import main

    assert main(["lift", "--motion", "sears", "--k", "0.5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    lib = {
        "rom": ar.lift_transfer(0.5, "sears", -0.5, "rom"),
        "discrete": ar.lift_transfer(0.5, "sears", -0.5, "discrete"),
        "theodorsen": theodorsen.lift_coefficient_sears(0.5),
    }
    for key, C in lib.items():
        assert out[key]["amplitude"] == pytest.approx(abs(C), rel=1e-12)
        assert out[key]["phase_deg"] == pytest.approx(math.degrees(np.angle(C)), abs=1e-10)
    assert "hinge" not in out and "leading edge" in out["gust_reference"]
