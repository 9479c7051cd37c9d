"""Linear flutter by root locus (Section 6.1, Fig. 6)."""

import numpy as np
import pytest

import airfoil_rom as ar
from airfoil_rom import theodorsen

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
    vg = theodorsen.vg_flutter()["speed"]
    jones = theodorsen.vg_flutter(C="jones")["speed"]
    # the finite-wake lattice sits between exact C(k) and Jones (notes: percent-level lattice sensitivity)
    assert abs(U_L / vg - 1) < 0.01
    assert abs(U_L / jones - 1) < 0.01


def test_flutter_frequency_matches_vg(U_L):
    fp = ar.flutter_speed()
    vg = theodorsen.vg_flutter()
    assert fp.frequency == pytest.approx(vg["frequency"], rel=0.03)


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
    vg = theodorsen.vg_flutter(section=sec)["speed"]
    assert abs(fp.speed / vg - 1) < 0.02
    s = ar.aeroelastic_system(0.9 * fp.speed, section=sec, stiffness=ar.PitchStiffness.linear())
    assert s.eigenvalues().real.max() < 0
