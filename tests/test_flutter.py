"""Linear flutter by root locus (Section 6.1, Fig. 6)."""

import numpy as np
import pytest

import airfoil_rom as ar
from airfoil_rom import vg_method

PAPER_UL = 6.29  # Zhao & Hu (2004), Section 6.1 (V-g and root locus, M = 40, 200 wake elements, w = 0.996)


def test_rom_flutter_speed_within_0p3_percent_of_paper(U_L):
    print(f"R = 20 root locus: U_L = {U_L:.6f} (paper 6.29)")
    assert abs(U_L / PAPER_UL - 1) < 3e-3


def test_flutter_speed_is_a_root_not_a_grid_value(U_L):
    fp = ar.flutter_speed()
    lam_lo = ar.aeroelastic_system(U_L - 1e-6, stiffness=ar.PitchStiffness.linear()).eigenvalues()
    lam_hi = ar.aeroelastic_system(U_L + 1e-6, stiffness=ar.PitchStiffness.linear()).eigenvalues()
    assert lam_lo.real.max() < 0 < lam_hi.real.max()
    assert fp.bracket[0] < U_L < fp.bracket[1]


def test_rom_flutter_agrees_with_theodorsen_within_lattice_error(U_L):
    vg = vg_method.vg_flutter()["speed"]
    jones = vg_method.vg_flutter(C="jones")["speed"]
    # the finite-wake lattice sits between exact C(k) and Jones (notes: percent-level lattice sensitivity)
    assert abs(U_L / vg - 1) < 0.01
    assert abs(U_L / jones - 1) < 0.01


def test_flutter_frequency_matches_the_unreduced_lattice(U_L):
    """The R = 20 ROM's flutter frequency against the full continuous model of the same lattice
    (every wake element a state, no reduction), the model the ROM converges to as R grows:
    measured differences 1.3e-4 (R = 10), 5.9e-5 (R = 20), 3.5e-5 (R = 30), 2.3e-5 (R = 40);
    bound 1e-4 (1.7 x the R = 20 value).

    Theodorsen's flutter frequency is not a reference to a tolerance below the lattice's own
    aerodynamic error: V-g with the exact C(k) gives 0.52326 and with Jones' C(k) 0.52823, the
    lattice 0.50801 (2.91 % and 3.83 % lower), the same few-percent input-term error the ROM's
    lift shows against Theodorsen (README); the flutter speed's agreement with V-g is checked in
    test_rom_flutter_agrees_with_theodorsen_within_lattice_error."""
    fp = ar.flutter_speed()
    # the full model's crossing is bracketed near U_L to keep the eigenvalue solves (n = 204) few
    full = ar.flutter_speed(full=True, U_min=0.95 * U_L, U_max=1.05 * U_L, n_grid=3, xtol=1e-9)
    assert fp.speed == pytest.approx(U_L, rel=1e-12)
    assert fp.frequency == pytest.approx(full.frequency, rel=1e-4)


def test_root_locus_tracks_modes_and_saves(tmp_path, U_L):
    U = np.linspace(1.0, 7.0, 25)
    rl = ar.root_locus(U)
    br = rl.branches()
    assert br.shape == (25, 2)
    # plunge branch starts near omega_h/omega_alpha-ish coupled value, pitch near 1
    f0 = np.sort(np.abs(br[0].imag))
    assert 0.1 < f0[0] < 0.4 and 0.7 < f0[1] < 1.2
    # tracking: the frequencies of each branch change smoothly
    assert np.max(np.abs(np.diff(np.abs(br.imag), axis=0))) < 0.1
    # one branch crosses into the right half plane between the bracketing speeds
    crossing = br.real.max(axis=1) > 0
    assert not crossing[U < U_L].any() and crossing[U > U_L].all()
    p = rl.save(tmp_path / "locus.csv")
    rows = p.read_text().splitlines()
    assert len(rows) == 26 and rows[0].startswith("U,re_0")


def test_stable_below_flutter_speed_for_another_section():
    sec = ar.SectionParams(mu=50, a=-0.3, x_alpha=0.2, r_alpha=0.5, omega_ratio=0.5)
    fp = ar.flutter_speed(section=sec)
    vg = vg_method.vg_flutter(section=sec)["speed"]
    assert abs(fp.speed / vg - 1) < 0.02
    s = ar.aeroelastic_system(0.9 * fp.speed, section=sec, stiffness=ar.PitchStiffness.linear())
    assert s.eigenvalues().real.max() < 0
