"""Structural feedback: closed-loop flutter speed, sampled-data convergence, saturation."""

import numpy as np
import pytest

import airfoil_rom as ar
from airfoil_rom.control import (
    PDGains,
    closed_loop_flutter_speed,
    closed_loop_matrix,
    sampled_closed_loop_flutter_speed,
)


def test_zero_gains_give_the_open_loop_flutter_speed(U_L):
    assert closed_loop_flutter_speed(PDGains(k_alpha=0.0, k_alphadot=0.0)) == pytest.approx(U_L, abs=1e-8)


def test_pd_pitch_feedback_raises_flutter_speed(U_L):
    UF = closed_loop_flutter_speed(PDGains())
    print(f"closed-loop flutter speed {UF:.6f} (open loop {U_L:.6f})")
    assert UF > 1.2 * U_L
    s = ar.aeroelastic_system(1.1 * U_L, stiffness=ar.PitchStiffness.linear())
    assert np.linalg.eigvals(closed_loop_matrix(s, PDGains())).real.max() < 0
    assert s.eigenvalues().real.max() > 0  # open loop unstable there


def test_sampled_loop_converges_to_continuous_loop():
    g = PDGains()
    UF = closed_loop_flutter_speed(g)
    e = [abs(sampled_closed_loop_flutter_speed(g, dt) - UF) for dt in (0.2, 0.05)]
    assert e[1] < e[0] and e[1] < 1e-2 * UF


def test_clipping_and_validation():
    g = PDGains(k_alpha=1.0, k_alphadot=0.0, limit=0.01)
    assert g.moment(0, 1.0, 0, 0) == -0.01
    with pytest.raises(ValueError, match="limit"):
        PDGains(limit=0.0)
    with pytest.raises(ValueError, match="k_alpha"):
        PDGains(k_alpha=float("nan"))
