"""Classical flutter solvers (V-g, p-k) against references independent of the code under test.

Reference kinds used here:

* PUBLISHED: a number printed in a cited source.
* DETERMINANT: the classical flutter determinant written out in this file in the
  form of Bisplinghoff, Ashley & Halfman (1955, Sec. 9-6; the Smilg-Wasserman
  coefficients L_h, L_alpha, M_h, M_alpha, also Zhao & Hu 2004 Eqs. B.3-B.4),
  with Theodorsen's C(k) from scipy.special.hankel2 directly (or Jones' C
  written here), solved for its neutral points by a 2-D Newton root find
  (scipy.optimize.fsolve) in (k, X = (omega_alpha/omega)^2) from a grid of 196
  starts: no eigenproblem, no mode tracking, no code of airfoil_rom. The
  flutter speed is the lowest U = 1/(k sqrt X) among the roots found.

The V-g and p-k solvers and the determinant solve the same equation at g = 0 /
Re p = 0 with different algorithms, so they must agree to the root-finding
tolerances: fsolve xtol 1e-13, V-g brentq xtol 1e-13 in k, p-k brentq xtol 1e-11
in U. The tolerance rel = 1e-8 used below leaves a margin of more than 1e4 over
the largest disagreement measured over the 80 sections of the sweep (mu 5-100,
omega_h/omega_alpha 0.2-0.8, a = -0.5/-0.2, x_alpha = 0.1/0.25): 1.2e-12.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import fsolve
from scipy.special import hankel2

import airfoil_rom as ar
from airfoil_rom.flutter import sign_changes
from airfoil_rom.flutter_equation import NoFlutterCrossing
from airfoil_rom.parameters import SectionParams
from airfoil_rom.pk_method import pk_curves, pk_flutter
from airfoil_rom.vg_method import vg_curves, vg_flutter

REL = 1e-8  # see the module docstring: measured worst case 1.2e-12


# ----------------------------------------------------------------------------- the independent reference


def C_hankel(k):
    """Theodorsen's C(k) = H1(2) / (H1(2) + i H0(2)) (NACA Rep. 496), straight from its definition."""
    H1, H0 = hankel2(1, k), hankel2(0, k)
    return H1 / (H1 + 1j * H0)


def C_jones_ref(k):
    """R. T. Jones' approximation (NACA Rep. 681), as used by Lee, Price & Wong (1999)."""
    ik = 1j * k
    return 1 - 0.165 * ik / (ik + 0.0455) - 0.335 * ik / (ik + 0.3)


def flutter_determinant(k, X, mu, a, x_a, r_a, sigma, Cfun):
    """The classical typical-section flutter determinant (Bisplinghoff, Ashley & Halfman 1955, Sec. 9-6).

    h positive down, alpha nose up, harmonic motion at omega, X = (omega_alpha/omega)^2 (1 + i g)
    with g = 0 here:

        | mu (1 - sigma^2 X) + L_h          mu x_a + L_a - L_h (1/2 + a)                         |
        | mu x_a + M_h - L_h (1/2 + a)      mu r^2 (1 - X) + M_a - (L_a + M_h)(1/2 + a)
                                                           + L_h (1/2 + a)^2                     |

    L_h = 1 - 2iC/k, L_a = 1/2 - i(1 + 2C)/k - 2C/k^2, M_h = 1/2, M_a = 3/8 - i/k.
    """
    C = Cfun(k)
    Lh = 1 - 2j * C / k
    La = 0.5 - 1j * (1 + 2 * C) / k - 2 * C / k**2
    Mh, Ma = 0.5, 0.375 - 1j / k
    e = 0.5 + a
    d11 = mu * (1 - sigma**2 * X) + Lh
    d12 = mu * x_a + La - Lh * e
    d21 = mu * x_a + Mh - Lh * e
    d22 = mu * r_a**2 * (1 - X) + Ma - (La + Mh) * e + Lh * e**2
    return d11 * d22 - d12 * d21


def reference_flutter(sec: SectionParams, Cfun=C_hankel):
    """Lowest-speed neutral point (U, omega/omega_alpha, k) of the determinant, from 196 Newton starts."""
    mu, a, x_a, r_a, sigma = sec.mu, sec.a, sec.x_alpha, sec.r_alpha, sec.omega_ratio
    lo, hi = np.log(1e-3), np.log(10.0)

    def F(z):
        if not (lo < z[0] < hi and 0.0 < z[1] < 1e4):
            return [1e3, 1e3]
        D = flutter_determinant(np.exp(z[0]), z[1], mu, a, x_a, r_a, sigma, Cfun)
        s = mu * mu * r_a**2 * max(1.0, z[1] ** 2)
        return [D.real / s, D.imag / s]

    roots = []
    for k0 in np.geomspace(0.01, 2.0, 14):
        for w0 in np.linspace(0.1, 1.6, 14):
            z, _, ier, _ = fsolve(F, [np.log(k0), 1 / w0**2], full_output=True, xtol=1e-13)
            if ier != 1 or not (lo < z[0] < hi and 0.0 < z[1] < 1e4):
                continue
            k, X = np.exp(z[0]), z[1]
            if abs(flutter_determinant(k, X, mu, a, x_a, r_a, sigma, Cfun)) > 1e-9 * mu**2 * max(1, X**2):
                continue
            roots.append((1 / (k * np.sqrt(X)), 1 / np.sqrt(X), k))
    assert roots, "the reference found no neutral point"
    return min(roots)


# ----------------------------------------------------------------------------- the sections

# name -> (section, kind of reference, note)
SECTIONS = {
    # the paper's section with omega_h/omega_alpha = 0.4 and 0.6: the cases that failed before
    # (U is not monotone along the V-g branch at the zero of g); brief: p-k ~ 5.20 and ~ 4.40.
    "paper_sigma_0.4": SectionParams(omega_ratio=0.4),
    "paper_sigma_0.6": SectionParams(omega_ratio=0.6),
    # Hodges & Pierce, Introduction to Structural Dynamics and Aeroelasticity (2nd ed. 2011),
    # Sec. 5.5: mu = 20, a = -1/5, e = -1/10 (x_alpha = 0.1), r^2 = 6/25, sigma = 2/5. The book's
    # figure gives U_F/(b omega_theta) of about 2.17 from p-k; not asserted (read from a plot, and
    # secondary sources quote 2.165 from Peters' finite-state aerodynamics, not Theodorsen's).
    "hodges_pierce": SectionParams(mu=20.0, a=-0.2, x_alpha=0.1, r_alpha=np.sqrt(6 / 25), omega_ratio=0.4),
    # low mass ratio, high frequency ratio: the V-g branches exchange their frequency order
    # (sorting by frequency would swap them; see test_low_mu_branches_cross_without_swapping)
    "low_mu_5_sigma_0.8": SectionParams(mu=5.0, a=-0.5, x_alpha=0.25, r_alpha=0.5, omega_ratio=0.8),
    "mu_10_sigma_0.6_a_-0.2": SectionParams(mu=10.0, a=-0.2, x_alpha=0.25, r_alpha=0.5, omega_ratio=0.6),
    "mu_50_other": SectionParams(mu=50.0, a=-0.3, x_alpha=0.2, r_alpha=0.5, omega_ratio=0.5),
}


@pytest.fixture(scope="module")
def references():
    return {
        name: {"exact": reference_flutter(sec, C_hankel), "jones": reference_flutter(sec, C_jones_ref)}
        for name, sec in SECTIONS.items()
    }


@pytest.mark.parametrize("name", list(SECTIONS))
def test_vg_and_pk_match_the_flutter_determinant(name, references):
    # Reference: DETERMINANT (module docstring); tolerance REL (same equation, root-finder tolerances).
    sec = SECTIONS[name]
    lines = []
    for C in ("exact", "jones"):
        U_ref, w_ref, _ = references[name][C]
        vg = vg_flutter(sec, C)
        pk = pk_flutter(sec, C)
        lines.append(
            f"{name} C={C}: ref U={U_ref:.6f} w={w_ref:.6f} | V-g U={vg['speed']:.6f} w={vg['frequency']:.6f}"
            f" ({vg['speed'] / U_ref - 1:+.1e}) | p-k U={pk['speed']:.6f} w={pk['frequency']:.6f}"
            f" ({pk['speed'] / U_ref - 1:+.1e})"
        )
        print("\n" + lines[-1])
        for res in (vg, pk):
            assert res["speed"] == pytest.approx(U_ref, rel=REL), lines[-1]
            assert res["frequency"] == pytest.approx(w_ref, rel=REL), lines[-1]


def test_omega_ratio_0p4_and_0p6_flutter_near_the_quoted_speeds(references):
    # The brief quotes exact p-k "about 5.20" (sigma = 0.4) and "about 4.40" (sigma = 0.6); the
    # DETERMINANT reference decides, the quoted values are checked to their two decimals.
    assert references["paper_sigma_0.4"]["exact"][0] == pytest.approx(5.20, abs=0.005)
    assert references["paper_sigma_0.6"]["exact"][0] == pytest.approx(4.40, abs=0.005)
    assert vg_flutter(SECTIONS["paper_sigma_0.4"], "jones")["speed"] > 0  # no longer raises


def test_paper_section_reference_reproduces_the_pinned_values():
    # PUBLISHED: Lee, Price & Wong (1999) U_L = 6.2851 with Jones' C (4 decimals, so |dU| < 1e-3 is
    # generous); the DETERMINANT with the exact C gives the library's pin 6.256624 (6 decimals).
    sec = SectionParams()
    assert reference_flutter(sec, C_jones_ref)[0] == pytest.approx(6.2851, abs=1e-3)
    assert reference_flutter(sec, C_hankel)[0] == pytest.approx(6.256624, abs=5e-7)
    assert vg_flutter(sec, "jones")["speed"] == pytest.approx(6.285092, abs=5e-7)
    assert vg_flutter(sec, "exact")["speed"] == pytest.approx(6.256624, abs=5e-7)
    assert pk_flutter(sec, "exact")["speed"] == pytest.approx(6.256624, abs=5e-7)


@pytest.mark.parametrize("mu", [5.0, 100.0])
@pytest.mark.parametrize("sigma", [0.2, 0.5, 0.8])
def test_sweep_over_the_user_range(mu, sigma):
    # DETERMINANT reference at the corners and middle of the user range mu 5-100,
    # omega_h/omega_alpha 0.2-0.8 (exact C; mu = 20 is the Hodges & Pierce case above).
    sec = SectionParams(mu=mu, a=-0.4, x_alpha=0.2, r_alpha=0.5, omega_ratio=sigma)
    U_ref = reference_flutter(sec)[0]
    vg, pk = vg_flutter(sec), pk_flutter(sec)
    print(f"\nmu={mu} sigma={sigma}: ref {U_ref:.6f} V-g {vg['speed']:.6f} p-k {pk['speed']:.6f}")
    assert vg["speed"] == pytest.approx(U_ref, rel=REL)
    assert pk["speed"] == pytest.approx(U_ref, rel=REL)


def test_low_mu_branches_cross_without_swapping():
    # At mu = 5, sigma = 0.8 the frequency order of the two V-g branches changes (at k ~ 0.139): a
    # tracker that sorted by frequency would exchange them there, and its lambda would jump by a
    # factor (measured 8.0 relative for a frequency sort, 6.5 for a sort by Re lambda). The tracked
    # branches must be continuous instead: between neighbouring grid points (log-k step 0.0066)
    # lambda moves by less than 5 % of its size (measured max 0.71 %).
    sec = SECTIONS["low_mu_5_sigma_0.8"]
    k = np.geomspace(2.0, 0.01, 800)
    c = vg_curves(sec, "exact", k)
    f = c["frequency"]
    assert (f[:, 0] > f[:, 1]).any() and (f[:, 0] < f[:, 1]).any()  # the frequencies cross
    lam = c["lambda"]
    jump = np.abs(np.diff(lam, axis=0)) / np.abs(lam[1:])
    assert jump.max() < 0.05, jump.max()
    by_freq = np.take_along_axis(lam, np.argsort(np.nan_to_num(f), axis=1), 1)
    assert (np.abs(np.diff(by_freq, axis=0)) / np.abs(by_freq[1:])).max() > 1.0  # sorting would swap
    # p-k loci of the same section are continuous as well (speed step 0.02; measured max |dp| 0.0125)
    U = np.linspace(0.1, 1.3, 61)
    P = pk_curves(sec, "exact", U)["p"]
    assert np.abs(np.diff(P, axis=0)).max() < 0.05


# ----------------------------------------------------------------------------- no crossing, errors


def test_section_with_mass_centre_ahead_of_the_axis_has_no_flutter():
    # The mass-balance rule: with the mass centre ahead of the elastic axis (x_alpha < 0) bending-
    # torsion flutter does not occur. The reference is the DETERMINANT: no neutral point from any of
    # its 196 starts; both solvers must then raise NoFlutterCrossing naming method and range.
    sec = SectionParams(mu=100.0, a=-0.5, x_alpha=-0.1, r_alpha=0.5, omega_ratio=0.2)
    with pytest.raises(AssertionError, match="no neutral point"):
        reference_flutter(sec)
    with pytest.raises(
        NoFlutterCrossing, match=r"^V-g \(C = exact\): no flutter crossing for k in \[0.002, 4\]"
    ):
        vg_flutter(sec)
    with pytest.raises(
        NoFlutterCrossing, match=r"^p-k \(C = exact\): no flutter crossing for U in \[0.05, 20\]"
    ):
        pk_flutter(sec)
    assert issubclass(ar.NoFlutterCrossing, RuntimeError) and ar.NoFlutterCrossing is NoFlutterCrossing


def test_sign_changes_is_lazy_and_skips_nan():
    assert list(sign_changes([-1.0, 1.0, -1.0, 0.0, 2.0])) == [0, 3]
    assert list(sign_changes([-1.0, np.nan, 1.0])) == []
    assert list(sign_changes([1.0, -1.0])) == []
    assert list(sign_changes(-np.array([1.0, -1.0]))) == [0]  # + to - is found on the negated values
    seen = []

    def values():
        for v in (-2.0, -1.0, 3.0, 4.0, 5.0):
            seen.append(v)
            yield v

    assert next(sign_changes(values())) == 1
    assert seen == [-2.0, -1.0, 3.0]  # stopped at the first change


def test_each_classical_solver_is_defined_once_and_exported_by_no_other_module():
    """No shim: each solver is defined in the module named after it and no module of the family lists
    another's name in its ``__all__`` (a re-export); the reference functions' module holds none."""
    import importlib

    home = {
        "aero_matrix": "flutter_equation",
        "structural_matrices": "flutter_equation",
        "NoFlutterCrossing": "flutter_equation",
        "track_eigenvalues": "branch_tracking",
        "vg_curves": "vg_method",
        "vg_flutter": "vg_method",
        "pk_eigenvalue": "pk_method",
        "pk_curves": "pk_method",
        "pk_flutter": "pk_method",
        "flutter_summary": "classical_flutter",
    }
    modules = {m: importlib.import_module(f"airfoil_rom.{m}") for m in set(home.values()) | {"theodorsen"}}
    for name, owner in home.items():
        assert getattr(modules[owner], name).__module__ == f"airfoil_rom.{owner}", name
        assert not hasattr(modules["theodorsen"], name), name
    for m, module in modules.items():
        for name in module.__all__:
            value = getattr(module, name)
            if callable(value):  # constants (ACCEPT, JONES_A, ...) carry no module
                assert value.__module__ == f"airfoil_rom.{m}", f"airfoil_rom.{m} re-exports {name}"
