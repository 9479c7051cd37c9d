"""Flutter with viscous structural damping (zeta_h, zeta_alpha): V-g, p-k and the ROM root locus.

Reference (DETERMINANT, independent of airfoil_rom): the typical-section flutter determinant of
Bisplinghoff, Ashley & Halfman (1955, Sec. 9-6) as written in tests/test_classical_flutter.py
(Theodorsen's C(k) from scipy.special.hankel2 there), extended here with the viscous damping. For
harmonic motion at omega the damping forces are i omega c_h h and i omega c_alpha alpha, with
c_h = 2 zeta_h m omega_h and c_alpha = 2 zeta_alpha I_alpha omega_alpha (Lee, Price & Wong 1999).
The determinant's rows are the equations divided by -omega^2 (and pi rho b^4 etc.), so the
structural entries mu (1 - sigma^2 X) and mu r^2 (1 - X), X = (omega_alpha/omega)^2, become

    mu (1 - sigma^2 X - 2 i zeta_h sigma sqrt(X))   and   mu r^2 (1 - X - 2 i zeta_alpha sqrt(X)).

At the neutral point p = i omega this is the viscous damping exactly (no hysteretic
approximation). The neutral points are found by a 2-D Newton root find in (k, X) from 196 starts,
as in the undamped reference: no eigenproblem, no tracking, no code of airfoil_rom.

Tolerances: V-g and p-k solve the same equation at g = 0 / Re p = 0 (the V-g with the viscous
term at the root's own frequency, which is exact at g = 0), so they must agree with the
determinant to the root-finding tolerances (fsolve xtol 1e-13, V-g brentq xtol 1e-13 in k, p-k
brentq xtol 1e-11 in U): REL = 1e-8, as in tests/test_classical_flutter.py; the largest
disagreement measured over the cases below is 3.6e-13 (p-k speed). The ROM (vortex lattice, R = 20,
its own time-domain model with C_bar) is held to the lattice's aerodynamic error: 1 %, the bound
tests/test_flutter.py uses for the paper's section against Theodorsen; measured over the damped
cases below at most 0.61 % (0.47 % undamped for the paper's section), except with heavy damping
(zeta = 0.5), where it is 1.27 % (zeta_alpha = 0.5: the flutter frequency falls to 0.333 omega_alpha,
the lowest of all cases) and 0.83 % (zeta_h = 0.5); these are held to 1.5 %, the upper end of the
lattice's percent-level error against Theodorsen (README).

No published damped flutter speed is asserted: Lee, Price & Wong (1999) use zeta_h = zeta_alpha = 0
for their flutter speed U* = 6.2851 (checked in tests/test_classical_flutter.py), and no damped
value for this section is known to us reliably.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from scipy.optimize import fsolve
from test_classical_flutter import C_hankel, flutter_determinant

import airfoil_rom as ar
from airfoil_rom.flutter_equation import structural_matrices
from airfoil_rom.parameters import SectionParams
from airfoil_rom.pk_method import pk_curves, pk_flutter
from airfoil_rom.vg_method import vg_flutter

REL = 1e-8  # root-finding tolerances (module docstring); measured worst case 3.6e-13
ROM_REL = 0.01  # lattice aerodynamic error (module docstring); measured worst case 0.61 %
ROM_REL_HEAVY = 0.015  # the zeta = 0.5 cases (module docstring); measured worst case 1.27 %


# ----------------------------------------------------------------------------- the independent reference


def damped_determinant(k, X, sec: SectionParams, Cfun=C_hankel):
    """Flutter determinant of Bisplinghoff, Ashley & Halfman (Sec. 9-6) with viscous damping i omega c.

    Same entries as tests/test_classical_flutter.flutter_determinant (L_h, L_a, M_h, M_a with
    C(k)), the structural diagonal with the damping (module docstring); sqrt(X) = omega_alpha/omega.
    """
    mu, a, x_a, r_a, sigma = sec.mu, sec.a, sec.x_alpha, sec.r_alpha, sec.omega_ratio
    C = Cfun(k)
    Lh = 1 - 2j * C / k
    La = 0.5 - 1j * (1 + 2 * C) / k - 2 * C / k**2
    Mh, Ma = 0.5, 0.375 - 1j / k
    e = 0.5 + a
    sX = np.sqrt(X)
    d11 = mu * (1 - sigma**2 * X - 2j * sec.zeta_h * sigma * sX) + Lh
    d12 = mu * x_a + La - Lh * e
    d21 = mu * x_a + Mh - Lh * e
    d22 = mu * r_a**2 * (1 - X - 2j * sec.zeta_alpha * sX) + Ma - (La + Mh) * e + Lh * e**2
    return d11 * d22 - d12 * d21


def damped_reference(sec: SectionParams):
    """Lowest-speed neutral point (U, omega/omega_alpha, k) of the damped determinant (196 starts)."""
    lo, hi = np.log(1e-3), np.log(10.0)
    scale = sec.mu * sec.mu * sec.r_alpha**2

    def F(z):
        if not (lo < z[0] < hi and 0.0 < z[1] < 1e4):
            return [1e3, 1e3]
        D = damped_determinant(np.exp(z[0]), z[1], sec)
        s = scale * max(1.0, z[1] ** 2)
        return [D.real / s, D.imag / s]

    roots = []
    for k0 in np.geomspace(0.01, 2.0, 14):
        for w0 in np.linspace(0.1, 1.6, 14):
            z, _, ier, _ = fsolve(F, [np.log(k0), 1 / w0**2], full_output=True, xtol=1e-13)
            if ier != 1 or not (lo < z[0] < hi and 0.0 < z[1] < 1e4):
                continue
            k, X = np.exp(z[0]), z[1]
            if abs(damped_determinant(k, X, sec)) > 1e-9 * sec.mu**2 * max(1, X**2):
                continue
            roots.append((1 / (k * np.sqrt(X)), 1 / np.sqrt(X), k))
    assert roots, "the reference found no neutral point"
    return min(roots)


# ----------------------------------------------------------------------------- the sections

PAPER = {}  # Zhao & Hu (2004) / Lee, Price & Wong (1999): mu 100, a -0.5, x_alpha 0.25, r 0.5, sigma 0.2
# Hodges & Pierce (2011), Sec. 5.5 (see tests/test_classical_flutter.py)
HODGES_PIERCE = dict(mu=20.0, a=-0.2, x_alpha=0.1, r_alpha=float(np.sqrt(6 / 25)), omega_ratio=0.4)
MU_50 = dict(mu=50.0, a=-0.3, x_alpha=0.2, r_alpha=0.5, omega_ratio=0.5)
# heavy section, sigma = 0.5: coalescence flutter on the plunge-originated branch, where pitch damping
# is destabilising (test_pitch_damping_lowers_the_flutter_speed_of_a_coalescence_section)
COALESCENCE = dict(mu=100.0, a=-0.5, x_alpha=0.25, r_alpha=0.5, omega_ratio=0.5)
# close uncoupled frequencies (sigma = 0.9) and light mass: weak, "soft" flutter, very damping-sensitive
CLOSE = dict(mu=20.0, a=-0.2, x_alpha=0.1, r_alpha=0.5, omega_ratio=0.9)
LOW_MU = dict(mu=5.0, a=-0.5, x_alpha=0.25, r_alpha=0.5, omega_ratio=0.8)

# name -> (base section, zeta_h, zeta_alpha)
CASES = {
    "paper_zeta_alpha_0.02": (PAPER, 0.0, 0.02),
    "paper_zeta_h_0.02": (PAPER, 0.02, 0.0),
    "paper_both_0.05": (PAPER, 0.05, 0.05),
    "hodges_pierce_both_0.02": (HODGES_PIERCE, 0.02, 0.02),
    "mu_50_zeta_alpha_0.05": (MU_50, 0.0, 0.05),
    "coalescence_zeta_alpha_0.05": (COALESCENCE, 0.0, 0.05),
    "coalescence_zeta_alpha_0.2": (COALESCENCE, 0.0, 0.2),
    "coalescence_zeta_h_0.05": (COALESCENCE, 0.05, 0.0),
    "close_frequencies_zeta_h_0.02": (CLOSE, 0.02, 0.0),
    "low_mu_both_0.05": (LOW_MU, 0.05, 0.05),
    "paper_zeta_alpha_0.5_heavy": (PAPER, 0.0, 0.5),
    "paper_zeta_h_0.5_heavy": (PAPER, 0.5, 0.0),
}


def section(name: str, zeta_h=None, zeta_alpha=None) -> SectionParams:
    base, zh, za = CASES[name]
    zh = zh if zeta_h is None else zeta_h
    za = za if zeta_alpha is None else zeta_alpha
    return SectionParams(**base, zeta_h=zh, zeta_alpha=za)


@pytest.fixture(scope="module")
def results():
    """Reference, V-g, p-k and ROM for every case, damped and undamped, with the solver times."""
    out = {}
    for name in CASES:
        row = {}
        for key, sec in (("damped", section(name)), ("undamped", section(name, 0.0, 0.0))):
            t0 = time.perf_counter()
            ref = damped_reference(sec)
            t1 = time.perf_counter()
            vg = vg_flutter(sec)
            t2 = time.perf_counter()
            pk = pk_flutter(sec)
            t3 = time.perf_counter()
            rom = ar.flutter_speed(section=sec)
            t4 = time.perf_counter()
            row[key] = {
                "ref": ref,
                "vg": vg,
                "pk": pk,
                "rom": rom,
                "times": (t1 - t0, t2 - t1, t3 - t2, t4 - t3),
            }
        out[name] = row
    return out


# ----------------------------------------------------------------------------- tests


def test_damped_determinant_reduces_to_the_undamped_reference():
    # With zeta = 0 the determinant written here must be the one of tests/test_classical_flutter.py
    # (same arithmetic: equal to rounding, 1e-13 relative).
    sec = SectionParams(**MU_50)
    for k in (0.05, 0.3, 1.2):
        for X in (0.5, 2.0, 7.0):
            d0 = flutter_determinant(k, X, sec.mu, sec.a, sec.x_alpha, sec.r_alpha, sec.omega_ratio, C_hankel)
            assert damped_determinant(k, X, sec) == pytest.approx(d0, rel=1e-13)


def test_structural_matrices_carry_the_damping_matrix():
    # C_bar = diag(2 zeta_h sigma / r^2, 2 zeta_alpha) (Lee, Price & Wong 1999 ratios, rows scaled
    # like M_bar): written out here from the definition.
    sec = SectionParams(zeta_h=0.03, zeta_alpha=0.07)
    M, C, K = structural_matrices(sec)
    assert np.array_equal(C, np.diag([2 * 0.03 * 0.2 / 0.25, 2 * 0.07]))
    assert np.array_equal(M, ar.mass_matrix(sec)) and np.array_equal(K, ar.linear_stiffness_matrix(sec))
    assert not structural_matrices(SectionParams())[1].any()


@pytest.mark.parametrize("name", list(CASES))
def test_vg_and_pk_match_the_damped_flutter_determinant(name, results):
    # Reference: DETERMINANT with i omega C (module docstring); tolerance REL (root-finder tolerances).
    r = results[name]["damped"]
    U_ref, w_ref, _ = r["ref"]
    vg, pk = r["vg"], r["pk"]
    t = r["times"]
    msg = (
        f"{name}: ref U={U_ref:.6f} w={w_ref:.6f} | V-g {vg['speed']:.6f} ({vg['speed'] / U_ref - 1:+.1e}) "
        f"| p-k {pk['speed']:.6f} ({pk['speed'] / U_ref - 1:+.1e}) | ROM {r['rom'].speed:.6f} "
        f"| times ref {t[0]:.2f} s, V-g {t[1]:.2f} s, p-k {t[2]:.2f} s, ROM {t[3]:.2f} s"
    )
    print("\n" + msg)
    for res in (vg, pk):
        assert res["speed"] == pytest.approx(U_ref, rel=REL), msg
        assert res["frequency"] == pytest.approx(w_ref, rel=REL), msg


@pytest.mark.parametrize("name", list(CASES))
def test_rom_root_locus_with_damping_within_the_lattice_error(name, results):
    # Reference: DETERMINANT; tolerance ROM_REL or ROM_REL_HEAVY (lattice error, module docstring).
    r = results[name]["damped"]
    U_ref = r["ref"][0]
    U_rom = r["rom"].speed
    print(f"\n{name}: ref {U_ref:.6f} ROM {U_rom:.6f} ({U_rom / U_ref - 1:+.4f})")
    assert U_rom == pytest.approx(U_ref, rel=ROM_REL_HEAVY if "heavy" in name else ROM_REL)


# cases in which the reference's U_F rises with the damping, and by at least how much (measured
# relative rise in brackets; the bound is half of it, far above the REL agreement of the solvers)
RAISES = {
    "paper_zeta_alpha_0.02": 1e-3,  # (+0.24 %)
    "paper_zeta_h_0.02": 4e-4,  # (+0.09 %)
    "paper_both_0.05": 5e-3,  # (+1.21 %)
    "hodges_pierce_both_0.02": 1e-2,  # (+2.18 %)
    "coalescence_zeta_h_0.05": 2e-2,  # (+4.73 %)
    "close_frequencies_zeta_h_0.02": 8e-2,  # (+17.8 %)
    "low_mu_both_0.05": 0.1,  # (+26.2 %)
}
LOWERS = {
    "mu_50_zeta_alpha_0.05": 3e-3,  # (-0.68 %)
    "coalescence_zeta_alpha_0.05": 2e-2,  # (-4.49 %)
    "coalescence_zeta_alpha_0.2": 7e-2,  # (-14.5 %)
    "paper_zeta_alpha_0.5_heavy": 0.01,  # (-1.90 %)
    "paper_zeta_h_0.5_heavy": 0.015,  # (-3.22 %)
}


def test_every_case_is_classified():
    assert set(RAISES) | set(LOWERS) == set(CASES) and not set(RAISES) & set(LOWERS)


@pytest.mark.parametrize("name", list(RAISES) + list(LOWERS))
def test_damping_raises_or_lowers_the_flutter_speed_as_the_reference_says(name, results):
    """The sign of the change of U_F with damping, decided by the DETERMINANT, in V-g and p-k.

    Raising (the usual case): damping in the mode that goes unstable (or in both) must be
    overcome by the aerodynamic energy input, so U_F rises; strongly so where the flutter is weak
    (close uncoupled frequencies, low mass ratio: +18 %, +26 % for zeta = 0.02, 0.05).
    Lowering: see test_pitch_damping_lowers_the_flutter_speed_of_a_coalescence_section.
    """
    r = results[name]
    U0, U1 = r["undamped"]["ref"][0], r["damped"]["ref"][0]
    change = U1 / U0 - 1
    print(f"\n{name}: undamped {U0:.6f} damped {U1:.6f} ({change:+.4f})")
    if name in RAISES:
        assert change > RAISES[name]
    else:
        assert change < -LOWERS[name]
    for method in ("vg", "pk"):
        c = r["damped"][method]["speed"] / r["undamped"][method]["speed"] - 1
        assert c == pytest.approx(change, abs=1e-7)  # both speeds to REL: the change to ~2 REL


def test_pitch_damping_lowers_the_flutter_speed_of_a_coalescence_section():
    """Destabilising damping: pitch damping alone lowers U_F of a heavy section (mu = 100, sigma = 0.5).

    Reference: the DETERMINANT gives U_F = 4.7373 (undamped), 4.5245 (zeta_alpha = 0.05), 4.3352
    (0.1) and 4.0513 (0.2): U_F falls monotonically with zeta_alpha, while plunge damping
    (zeta_h = 0.05) raises it to 4.9614.

    Mechanism (the classical one for binary, coalescence-type flutter: damping in one mode only).
    Flutter here is on the plunge-originated branch, whose frequency rises towards the pitch
    branch's as U grows. Damping added to the pitch mode lowers the total damping of the coupled
    pair (the sum of Re p of both branches falls), but
    the coupling distributes it unequally: the pitch-originated branch takes more than all of it,
    and the plunge-originated, flutter-critical branch is left *less* damped than without the
    damping, so it crosses Re p = 0 earlier. This is checked on the p-k
    loci at U = 4 (below U_F): with zeta_alpha = 0.05 Re p of the plunge branch rises (measured
    -0.0277 -> -0.0187) while the sum over both branches falls (-0.1095 -> -0.1727).

    The ROM root locus (its own model, lattice error < 1 %) must show the same monotone fall: each
    step of zeta_alpha lowers U_F by more than 4 % of it, four times the lattice error.
    """
    zetas = (0.0, 0.05, 0.1, 0.2)
    secs = [SectionParams(**COALESCENCE, zeta_alpha=z) for z in zetas]
    ref = [damped_reference(s)[0] for s in secs]
    pk = [pk_flutter(s)["speed"] for s in secs]
    rom = [ar.flutter_speed(section=s).speed for s in secs]
    print(f"\nzeta_alpha {zetas}: ref {np.round(ref, 5)} p-k {np.round(pk, 5)} ROM {np.round(rom, 5)}")
    assert np.all(np.diff(ref) < -0.04 * np.array(ref[1:]))
    np.testing.assert_allclose(pk, ref, rtol=REL)
    assert np.all(np.diff(rom) < 0)
    np.testing.assert_allclose(rom, ref, rtol=ROM_REL)
    assert damped_reference(SectionParams(**COALESCENCE, zeta_h=0.05))[0] > ref[0]

    # the mechanism on the p-k loci at U = 4: flutter branch (0, lower frequency) less damped, sum lower
    U = np.linspace(0.5, 4.0, 36)
    p0 = pk_curves(secs[0], "exact", U)["p"][-1]
    p1 = pk_curves(secs[1], "exact", U)["p"][-1]
    assert p0[0].imag < p0[1].imag and p1[0].imag < p1[1].imag
    assert p1[0].real > p0[0].real + 0.005  # measured +0.0090
    assert p1.real.sum() < p0.real.sum() - 0.03  # measured -0.0632


def test_tiny_damping_is_continuous_with_the_undamped_solvers():
    # The damped code path (fixed point per k in V-g, C_bar p in p-k) at zeta_alpha = 1e-10 against the
    # undamped path (zeta = 0): dU/dzeta_alpha is 0.75 here (measured from zeta_alpha = 0.02), so the
    # damping moves U_F by 1.2e-11 relative; with the root tolerances (measured 2.7e-14) a bound of
    # 1e-9 has a margin of 80.
    s0, s1 = SectionParams(), SectionParams(zeta_alpha=1e-10)
    for solver in (vg_flutter, pk_flutter):
        assert solver(s1)["speed"] == pytest.approx(solver(s0)["speed"], rel=1e-9)


def test_pk_refuses_an_overdamped_in_vacuo_mode_with_a_clear_error():
    # zeta_alpha = 0.97: the pitch mode (with apparent mass) is overdamped, the p-k branches have no
    # oscillatory start; V-g still works (it needs no start) and matches the DETERMINANT.
    sec = SectionParams(zeta_alpha=0.97)
    with pytest.raises(ValueError, match=r"zeta_h = 0, zeta_alpha = 0\.97 .* overdamped"):
        pk_flutter(sec)
    assert vg_flutter(sec)["speed"] == pytest.approx(damped_reference(sec)[0], rel=REL)


def test_vg_branch_lost_at_a_fold_of_the_damped_equation_and_no_flutter_agrees():
    # With the viscous term at the root's own frequency the V-g equation is nonlinear, and two of its
    # solutions can merge and vanish as k decreases (here near k = 0.0775 on branch 0 of a section
    # with heavy plunge damping). V-g must give that branch up with a message saying so, not fail;
    # the DETERMINANT finds no neutral point at all and p-k no crossing up to U = 20.
    sec = SectionParams(
        mu=100.0, a=-0.2, x_alpha=0.1, r_alpha=0.5, omega_ratio=0.8, zeta_h=0.3, zeta_alpha=0.05
    )
    with pytest.raises(AssertionError, match="no neutral point"):
        damped_reference(sec)
    with pytest.raises(ar.NoFlutterCrossing, match=r"branch 0 could not be continued below k = 0\.07"):
        vg_flutter(sec)
    with pytest.raises(ar.NoFlutterCrossing, match=r"^p-k \(C = exact\): no flutter crossing"):
        pk_flutter(sec)
