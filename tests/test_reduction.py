"""Modal reduction (Eqs. 23-29): identities of the static correction and convergence in R."""

import numpy as np
import pytest

import airfoil_rom as ar


@pytest.fixture(scope="module")
def basis():
    return ar.lattice_basis(ar.LatticeParams())


@pytest.mark.parametrize("R", [2, 10, 20, 30])
def test_retained_left_modes_are_orthogonal_to_static_correction(basis, R):
    Ks = ar.static_correction(basis, R)
    # PhiT_R K_s = 0 follows from PhiT_R A = Lam_R PhiT_R; it makes the printed
    # PhiT_R K_s terms of Appendix A (in A_c13, B_c13) vanish.
    scale = np.abs(basis.PhiT[:R]).max() * np.abs(Ks).max()
    assert np.abs(basis.PhiT[:R] @ Ks).max() < 1e-8 * scale


def test_retained_modes_are_closest_to_origin_and_pairs_intact(basis):
    mags = np.abs(basis.eigs)
    assert np.all(np.diff(mags) >= -1e-12)
    valid = basis.valid_mode_counts(30)
    assert 20 in valid and 30 in valid and 3 not in valid


def test_static_correction_vanishes_with_all_modes(basis):
    Ks = ar.static_correction(basis, basis.n_wake)
    assert np.abs(Ks).max() < 1e-6 * np.abs(np.linalg.inv(basis.log_map) @ basis.Ac_inv).max()


def test_reduced_flutter_converges_to_full_model():
    full = ar.flutter_speed(full=True).speed
    errs = [abs(ar.flutter_speed(rom=ar.RomParams(R)).speed - full) for R in (2, 10, 20)]
    assert errs[-1] < 1e-4 * full
    assert errs[2] <= errs[0]
