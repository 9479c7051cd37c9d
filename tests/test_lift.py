"""Lift response to harmonic motion (Section 5, Fig. 5) against Theodorsen (Appendix B).

Criteria (issue 2): the ROM (R = 20) within 5 % and 5 deg, the discrete model within 2 %
and 1 deg, at k = 0.5 and 1.0, plunge and pitch about a = -0.5; the ROM converging to
the full continuous model as R grows. The errors are printed.
"""

import numpy as np
import pytest

import airfoil_rom as ar
from airfoil_rom import theodorsen

CASES = [(k, m) for k in (0.5, 1.0) for m in ("plunge", "pitch")]


def _ref(k, motion):
    if motion == "plunge":
        return theodorsen.lift_coefficient_plunge(k)
    return theodorsen.lift_coefficient_pitch(k, -0.5)


@pytest.mark.parametrize(("k", "motion"), CASES)
def test_rom_lift_matches_theodorsen(k, motion):
    C = ar.lift_transfer(k, motion, -0.5, "rom")
    e = ar.lift_errors(C, _ref(k, motion))
    print(
        f"ROM R=20 {motion} k={k}: amplitude {100 * e['amplitude_error']:+.2f} %, "
        f"phase {e['phase_error_deg']:+.2f} deg"
    )
    assert abs(e["amplitude_error"]) < 0.05, e
    assert abs(e["phase_error_deg"]) < 5.0, e


@pytest.mark.parametrize(("k", "motion"), CASES)
def test_discrete_lift_matches_theodorsen(k, motion):
    C = ar.lift_transfer(k, motion, -0.5, "discrete")
    e = ar.lift_errors(C, _ref(k, motion))
    print(
        f"discrete {motion} k={k}: amplitude {100 * e['amplitude_error']:+.2f} %, "
        f"phase {e['phase_error_deg']:+.2f} deg"
    )
    assert abs(e["amplitude_error"]) < 0.02, e
    assert abs(e["phase_error_deg"]) < 1.0, e


def test_discrete_lift_error_halves_with_lattice_refinement():
    # first-order convergence in dx of the discrete lattice towards Theodorsen
    ref = _ref(1.0, "pitch")
    e40 = abs(ar.lift_transfer(1.0, "pitch", -0.5, "discrete") / ref - 1)
    lat80 = ar.LatticeParams.from_wake_length(80, 10.0, 0.996)
    e80 = abs(ar.lift_transfer(1.0, "pitch", -0.5, "discrete", lattice=lat80) / ref - 1)
    assert e80 < 0.65 * e40


@pytest.mark.parametrize("motion", ["plunge", "pitch"])
def test_rom_converges_to_full_continuous_model(motion):
    k = np.array([0.5, 1.0])
    full = ar.lift_transfer(k, motion, -0.5, "full")
    errs = []
    for R in (10, 20, 40, 100, 200):
        C = ar.lift_transfer(k, motion, -0.5, "rom", rom=ar.RomParams(R, False))
        errs.append(np.max(np.abs(C - full) / np.abs(full)))
    assert all(b < a for a, b in zip(errs, errs[1:], strict=False)), errs
    assert errs[-1] < 1e-8  # all modes: the ROM is the full model


def test_static_correction_moves_rom_towards_full_model():
    k = 0.5
    full = ar.lift_transfer(k, "plunge", -0.5, "full")
    plain = ar.lift_transfer(k, "plunge", -0.5, "rom", rom=ar.RomParams(20, False))
    corr = ar.lift_transfer(k, "plunge", -0.5, "rom", rom=ar.RomParams(20, True))
    assert abs(corr - full) < abs(plain - full)


def test_quasi_steady_limit_of_pitch_lift_is_two_pi():
    # as k -> 0 the lattice's finite wake and relaxation no longer matter: C_L -> 2 pi per rad
    C = ar.lift_transfer(1e-4, "pitch", -0.5, "discrete")
    assert abs(C) == pytest.approx(2 * np.pi, rel=2e-3)
