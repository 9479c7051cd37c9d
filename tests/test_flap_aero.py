"""Trailing-edge flap aerodynamics in the frequency domain against Theodorsen (NACA Report 496).

Conventions (the project's, and the ones the time-domain flap input must use): h positive down,
alpha nose up about the elastic axis a, beta trailing edge down about the hinge c (semichords from
mid-chord), lift up, c_l = L/(1/2 rho U^2 c), c_m about the elastic axis nose up and c_h about the
hinge trailing edge down, both M/(1/2 rho U^2 c^2); time tau' = U t / b, inputs ~ e^{i k tau'}.

References, each independent of the code under test:

* Steady limit (k = 0): thin-airfoil theory, derived here. With x = -cos(theta) and the hinge at
  cos(theta_h) = -c, a flap beta adds the local incidence beta aft of the hinge; Glauert's series
  sums to gamma/(U beta) = 2 [(pi - theta_h)/pi cot(theta/2)
  + (1/pi) ln|sin((theta + theta_h)/2) / sin((theta - theta_h)/2)|] (the series' sine terms are
  A_n = 2 sin(n theta_h)/(n pi), and sum sin(n t) sin(n t_h)/n = (1/2) ln|...|). c_l, c_m and c_h
  are integrated here from this gamma by quadrature: Delta p = rho U gamma,
  c_m = -(1/2) int (x - a) gamma/U dx, c_h = -(1/2) int_c^1 (x - c) gamma/U dx.
* The circulatory terms: Theodorsen's Q is the downwash weighted by sqrt((1 + x)/(1 - x))/pi;
  for the flap that weight integrates to T10/pi and T11/(2 pi), checked here by quadrature.
* The apparent-mass (k^2) terms are the fluid's kinetic energy: the matrix of the k^2
  coefficients of the generalised forces (-L, M_alpha, M_beta) on (h, alpha, beta) is symmetric.
* Unsteady: the discrete vortex lattice (Eq. 14), which converges at first order in dx to
  Theodorsen when the T-function terms are right (checked at M = 40, 80, 160 with a separately
  written frequency-domain lattice here). A sign error in a T-function term would leave an O(1)
  gap that does not fall with M.

Tolerances: the lattice bounds are 1.5 x the complex relative error |c - c_T|/|c_T| measured on
the paper's lattice (M = 40, 200 wake elements, w = 0.996; ROM R = 20 without the static
correction, as in Section 5), listed in MEASURED; the convergence ratios e(2M)/e(M) must lie in
[0.4, 0.65] around the first-order 0.5 (measured 0.49-0.55; at k = 0.1 the 10-semichord wake's
truncation floor of ~1.3 % dominates, as for plunge and pitch, so k = 0, 1, 2 are used).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import quad

import airfoil_rom as ar
from airfoil_rom import theodorsen
from airfoil_rom.coupling import downwash_matrices, load_vectors
from airfoil_rom.flap import flap_downwash, hinge_load_vectors
from airfoil_rom.lift_response import flap_transfer, load_transfer
from airfoil_rom.parameters import FlapParams
from airfoil_rom.vortex_lattice import discrete_matrices, kernel_matrices

A = -0.5
HINGE = 0.6
KS = (0.0, 0.1, 0.5, 1.0, 2.0)
MARGIN = 1.5

#: Measured |c - c_T| / |c_T| on the paper's lattice, rounded up at the 4th decimal, at KS
#: (flap) or KS[1:] (the hinge moment of plunge and pitch), a = -0.5, hinge 0.6.
MEASURED = {
    ("flap", "discrete", "cl"): (0.0144, 0.0239, 0.0063, 0.0105, 0.0415),
    ("flap", "discrete", "cm"): (0.0041, 0.0040, 0.0040, 0.0169, 0.0419),
    ("flap", "discrete", "ch"): (0.0260, 0.0263, 0.0432, 0.0568, 0.0751),
    ("flap", "rom", "cl"): (0.0144, 0.0355, 0.0507, 0.0890, 0.1960),
    ("flap", "rom", "cm"): (0.0041, 0.0047, 0.0243, 0.0597, 0.1369),
    ("flap", "rom", "ch"): (0.0260, 0.0244, 0.0478, 0.0763, 0.1191),
    ("plunge", "discrete", "ch"): (0.0102, 0.0621, 0.0974, 0.1329),
    ("plunge", "rom", "ch"): (0.0282, 0.0962, 0.1439, 0.2026),
    ("pitch", "discrete", "ch"): (0.0104, 0.0344, 0.0579, 0.1005),
    ("pitch", "rom", "ch"): (0.0280, 0.0570, 0.0900, 0.1603),
}


def _rel(c, ref) -> float:
    return float(abs(c - ref) / abs(ref))


# --------------------------------------------------------------------------- analytic checks
def glauert_steady(c: float, a: float) -> tuple[float, float, float]:
    """(c_l, c_m about a, c_h) per unit steady flap angle from thin-airfoil theory (quadrature)."""
    th = math.acos(-c)

    def gamma(t):
        return 2.0 * (
            (math.pi - th) / math.pi * (1.0 + math.cos(t)) / math.sin(t)
            + math.log(abs(math.sin((t + th) / 2) / math.sin((t - th) / 2))) / math.pi
        )

    def integral(f, lo=0.0):
        pts = [th] if lo < th else None
        return quad(lambda t: f(t) * gamma(t) * math.sin(t), lo, math.pi, points=pts, limit=400)[0]

    cl = integral(lambda t: 1.0)
    cm = -0.5 * integral(lambda t: -math.cos(t) - a)
    ch = -0.5 * integral(lambda t: -math.cos(t) - c, th)
    return cl, cm, ch


@pytest.mark.parametrize("c", [-0.2, 0.2, 0.6, 0.9])
@pytest.mark.parametrize("a", [-0.5, 0.0, 0.3])
def test_theodorsen_flap_loads_have_the_thin_airfoil_steady_limit(c, a):
    """2 T10, a T10 - T4/2 and -(T5 - T4 T10 + T10 T12)/(2 pi) against quadrature (agreement
    measured 1e-12; 2e-9 at c = 0.9, the quadrature's; bound 1e-7)."""
    ref = glauert_steady(c, a)
    got = theodorsen.theodorsen_loads(0.0, "flap", a, c)
    for key, r in zip(("cl", "cm", "ch"), ref, strict=True):
        assert got[key].imag == 0.0
        assert got[key].real == pytest.approx(r, rel=1e-7, abs=1e-9), key
    T = theodorsen.flap_t_functions(c, a)
    assert got["cl"].real == pytest.approx(2 * T["T10"], rel=1e-14)


@pytest.mark.parametrize("c", [0.2, 0.6])
def test_steady_hinge_moment_of_pitch_is_the_flat_plates(c):
    """alpha = 1 rad: gamma/U = 2 cot(theta/2), so c_h = -int_c^1 (x - c) (1 + cos)/sin ... dx."""
    th = math.acos(-c)
    ref = -0.5 * quad(lambda t: (-math.cos(t) - c) * 2.0 * (1.0 + math.cos(t)), th, math.pi)[0]
    got = theodorsen.theodorsen_loads(0.0, "pitch", A, c)["ch"]
    assert got.real == pytest.approx(ref, rel=1e-10)


@pytest.mark.parametrize("c", [-0.3, 0.6])
def test_flap_circulation_terms_are_the_weighted_flap_downwash(c):
    """Q = (1/pi) int w(x) sqrt((1 + x)/(1 - x)) dx with w = beta + (x - c) beta' on the flap."""
    wgt = lambda x: math.sqrt((1 + x) / (1 - x)) / math.pi  # noqa: E731
    q0 = quad(wgt, c, 1.0, limit=200)[0]
    q1 = quad(lambda x: (x - c) * wgt(x), c, 1.0, limit=200)[0]
    T = theodorsen.flap_t_functions(c)
    assert T["T10"] / math.pi == pytest.approx(q0, rel=1e-9)
    assert T["T11"] / (2 * math.pi) == pytest.approx(q1, rel=1e-9)


@pytest.mark.parametrize("a", [-0.5, 0.2])
def test_apparent_mass_matrix_is_symmetric(a):
    """With C = 0 the loads are non-circulatory; their k^2 parts form a symmetric mass matrix."""
    motions = ("plunge", "pitch", "flap")
    M = np.zeros((3, 3))
    for j, m in enumerate(motions):
        k1, k2 = 1.0, 2.0
        r1 = theodorsen.theodorsen_loads(k1, m, a, HINGE, C=0.0)
        r2 = theodorsen.theodorsen_loads(k2, m, a, HINGE, C=0.0)
        # Re = K - A k^2 (stiffness K, s^2 coefficient A) of [-L, M_alpha = 2 c_m, M_beta = 2 c_h]
        for i, (key, f) in enumerate((("cl", -1.0), ("cm", 2.0), ("ch", 2.0))):
            M[i, j] = f * (r2[key] - r1[key]).real / (k1**2 - k2**2)
    assert np.allclose(M, M.T, rtol=1e-12, atol=1e-14), M
    assert M[0, 0] == pytest.approx(-np.pi)  # the plunge apparent mass, -pi rho b^2


@pytest.mark.parametrize("motion", ["plunge", "pitch"])
def test_plunge_and_pitch_lift_is_appendix_b(motion):
    k = np.array([0.1, 0.5, 1.0, 2.0])
    got = theodorsen.theodorsen_loads(k, motion, A, HINGE)["cl"]
    ref = (
        theodorsen.lift_coefficient_plunge(k)
        if motion == "plunge"
        else theodorsen.lift_coefficient_pitch(k, A)
    )
    assert np.allclose(got, ref, rtol=1e-13)


# --------------------------------------------------------------------------- the lattice
@pytest.mark.parametrize("model", ["discrete", "rom"])
def test_flap_loads_against_theodorsen(model):
    res = flap_transfer(np.array(KS), model, A, HINGE)
    ref = theodorsen.theodorsen_loads(np.array(KS), "flap", A, HINGE)
    for q in ("cl", "cm", "ch"):
        for i, k in enumerate(KS):
            e = _rel(res[q][i], ref[q][i])
            print(f"flap {model} {q} k={k}: {100 * e:.2f} %")
            assert e < MARGIN * MEASURED[("flap", model, q)][i], (q, k, e)


@pytest.mark.parametrize("model", ["discrete", "rom"])
@pytest.mark.parametrize("motion", ["plunge", "pitch"])
def test_hinge_moment_of_plunge_and_pitch_against_theodorsen(model, motion):
    ks = np.array(KS[1:])
    ch = load_transfer(ks, motion, A, model, hinge=HINGE)["ch"]
    ref = theodorsen.theodorsen_loads(ks, motion, A, HINGE)["ch"]
    for i, k in enumerate(ks):
        e = _rel(ch[i], ref[i])
        assert e < MARGIN * MEASURED[(motion, model, "ch")][i], (k, e)


def test_lift_transfer_flap_is_load_transfers_lift():
    k = np.array([0.3, 1.0])
    for model in ("rom", "full", "discrete"):
        cl = ar.lift_transfer(k, "flap", A, model, hinge=HINGE)
        assert np.array_equal(cl, load_transfer(k, "flap", A, model, hinge=HINGE)["cl"])


def _lattice(M: int) -> ar.LatticeParams:
    return ar.LatticeParams() if M == 40 else ar.LatticeParams.from_wake_length(M, 10.0, 0.996)


def discrete_loads(k: float, lat: ar.LatticeParams, motion: str) -> dict[str, complex]:
    """The discrete lattice (Eq. 14) for harmonic input written from the matrices: A_d Gw^{n+1} =
    B_d Gw^n + G (W^{n+1} - W^n), K_a Gamma_a = W - K_w Gw, central difference for Gamma_a'."""
    d = discrete_matrices(lat)
    Ka, Kw = kernel_matrices(lat)
    dx = lat.dx
    s = 1j * k
    z = np.exp(s * dx)
    if motion == "flap":
        E1f, E2f = flap_downwash(lat, HINGE)
        W = E1f * s + E2f
    else:
        E1, E2 = downwash_matrices(lat, A)
        W = (E1 * s + E2) @ (np.array([1.0, 0.0]) if motion == "plunge" else np.array([0.0, 1.0]))
    Gw = np.linalg.solve(z * d["Ad"] - d["Bd"], d["G"] @ W) * (z - 1.0)
    Ga = np.linalg.solve(Ka, W - Kw @ Gw)
    dt = (np.sqrt(z) - 1.0 / np.sqrt(z)) / dx
    F1, F2, G1, G2 = load_vectors(lat, A)
    H1, H2 = hinge_load_vectors(lat, HINGE)
    return {
        "cl": complex((F1 + dt * F2) @ Ga),
        "cm": complex(0.5 * (G1 + dt * G2) @ Ga),
        "ch": complex(0.5 * (H1 + dt * H2) @ Ga),
    }


def test_separately_written_lattice_equals_the_library():
    lat = _lattice(40)
    for motion in ("flap", "pitch"):
        lib = load_transfer(np.array([0.0, 1.0]), motion, A, "discrete", lat, hinge=HINGE)
        for i, k in enumerate((0.0, 1.0)):
            own = discrete_loads(k, lat, motion)
            for q in ("cl", "cm", "ch"):
                assert abs(lib[q][i] - own[q]) < 1e-10 * max(abs(own[q]), 1.0), (motion, k, q)


@pytest.mark.parametrize(
    ("motion", "ks", "loads"),
    [
        ("flap", (0.0, 1.0, 2.0), ("cl", "cm", "ch")),
        ("plunge", (1.0, 2.0), ("ch",)),
        ("pitch", (1.0, 2.0), ("ch",)),
    ],
)
def test_lattice_converges_to_theodorsen_at_first_order_in_M(motion, ks, loads):
    """Measured (flap, k = 1): c_l 1.04, 0.55, 0.30 %; c_m 1.69, 0.88, 0.46 %; c_h 5.68, 2.94,
    1.50 % at M = 40, 80, 160 (the wake kept at 10 semichords, w rescaled)."""
    errs = {}
    for M in (40, 80, 160):
        lat = _lattice(M)
        for k in ks:
            ref = theodorsen.theodorsen_loads(k, motion, A, HINGE)
            got = discrete_loads(k, lat, motion)
            for q in loads:
                errs[(M, k, q)] = _rel(got[q], ref[q])
    for k in ks:
        for q in loads:
            r1 = errs[(80, k, q)] / errs[(40, k, q)]
            r2 = errs[(160, k, q)] / errs[(80, k, q)]
            assert 0.4 < r1 < 0.65 and 0.4 < r2 < 0.65, (k, q, r1, r2)


@pytest.mark.parametrize("motion", ["flap", "plunge", "pitch"])
def test_coupled_systems_loads_equal_the_frequency_domain_rom(motion):
    """The time-domain system's loads (``AeroelasticSystem.loads``: the integrator's and the FMU's
    path, written separately in aeroelastic.py) for the prescribed harmonic motion at U = 1, with
    the ROM states of Eq. (38b), (s - Lam/dx) q = Bq s W, equal :func:`load_transfer`'s ROM (no
    static correction, whose dropped third derivative would differ): the same sign conventions
    for beta, c_m and c_h. Agreement measured 1e-14; bound 1e-11."""
    lat = ar.LatticeParams()
    flap = FlapParams(hinge=HINGE) if motion == "flap" else None
    system = ar.aeroelastic_system(
        1.0, section=ar.SectionParams(a=A), lattice=lat, rom=ar.RomParams(20, False), flap=flap
    )
    aero = system.aero
    for k in (0.3, 1.0):
        s = 1j * k
        if motion == "flap":
            E1f, E2f = flap_downwash(lat, HINGE)
            W, u = E1f * s + E2f, np.array([0.0, 0.0, 1.0])
        else:
            E1, E2 = downwash_matrices(lat, A)
            u = np.array([1.0, 0.0]) if motion == "plunge" else np.array([0.0, 1.0])
            W = (E1 * s + E2) @ u
        q = np.linalg.solve(s * np.eye(aero.n_states) - aero.Lam / lat.dx, aero.Bq @ (s * W))
        y = np.concatenate([q, u, s * u])
        re, im = system.loads(y.real, (s * y).real), system.loads(y.imag, (s * y).imag)
        ref = load_transfer(k, motion, A, "rom", lat, ar.RomParams(20, False), hinge=HINGE)
        for key in ("cl", "cm", "ch"):
            got = re[key] + 1j * im[key]
            assert abs(got - ref[key]) < 1e-11 * abs(ref[key]), (k, key, got, ref[key])


# --------------------------------------------------------------------------- CLI
def _cli(*argv):
    return subprocess.run(
        [sys.executable, "-m", "airfoil_rom.cli", *argv], capture_output=True, text=True, timeout=300
    )


def test_cli_lift_flap_json_matches_the_library():
    p = _cli("lift", "--motion", "flap", "--k", "0.5", "--flap-hinge", "0.6", "--json")
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr
    out = json.loads(p.stdout)
    for key in ("rom", "discrete", "full", "theodorsen"):
        assert set(out[key]) >= {"amplitude", "phase_deg"}
        assert set(out["hinge"][key]) >= {"amplitude", "phase_deg"}
        assert set(out["moment"][key]) >= {"amplitude", "phase_deg"}
    lib = {
        "rom": flap_transfer(0.5, "rom", A, HINGE),
        "discrete": flap_transfer(0.5, "discrete", A, HINGE),
        "theodorsen": theodorsen.theodorsen_loads(0.5, "flap", A, HINGE),
    }
    for key, r in lib.items():
        assert out[key]["amplitude"] == pytest.approx(abs(r["cl"]), rel=1e-12)
        assert out[key]["phase_deg"] == pytest.approx(math.degrees(np.angle(r["cl"])), abs=1e-10)
        assert out["hinge"][key]["amplitude"] == pytest.approx(abs(r["ch"]), rel=1e-12)
        assert out["hinge"][key]["phase_deg"] == pytest.approx(math.degrees(np.angle(r["ch"])), abs=1e-10)
    assert out["flap"] == {"hinge": pytest.approx(0.6, abs=1e-14), "requested_hinge": 0.6, "panels": 8}


@pytest.mark.parametrize("hinge", ["1.5", "0.99"])
def test_cli_lift_refuses_a_hinge_without_a_flap_naming_the_option(hinge):
    p = _cli("lift", "--motion", "flap", "--flap-hinge", hinge)
    assert p.returncode == 2 and p.stdout == ""
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"airfoil-rom: error: --flap-hinge {hinge}")
    assert "range" in lines[0]


def test_cli_lift_warns_when_the_hinge_moves_to_a_panel_edge(capsys):
    from airfoil_rom.cli import main

    assert main(["lift", "--motion", "flap", "--flap-hinge", "0.61", "--json"]) == 0
    cap = capsys.readouterr()
    out = json.loads(cap.out)
    assert out["flap"]["hinge"] == pytest.approx(0.6) and out["flap"]["requested_hinge"] == 0.61
    assert "--flap-hinge 0.61 is not a panel edge" in cap.err
