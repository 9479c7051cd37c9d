"""The compiled kernel against references written here: the closed-form response to a ramp, the
delay formula of the convected gust, finite differences of the flow, and mirror symmetry.

(The kernel against the old Python integrator was checked once, on a probe of 133 runs, before
the Python numerics were removed: worst state difference 2.7e-11 relative, median 1.9e-14, event
counts equal; docs/kernel.md.)
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

import airfoil_rom as ar
from airfoil_rom import periodic_orbits as po

SMALL = ar.LatticeParams(n_chord=10, n_wake=50, relaxation=0.99)
R10 = ar.RomParams(n_modes=10)


def test_a_ramp_input_on_the_linear_system_equals_the_closed_form():
    """u(t) = u0 + u1 t on y' = A y + B u: the exact response is expm of the augmented matrix
    [[A, B u0, B u1], [0, 0, 0], [0, 1, 0]] applied to [y0, 1, 0] (written here). Both are exact
    propagations; the tolerance 1e-11 of max |y| allows the expm's and the eigenbasis' rounding
    (cond(V) ~ 1e3 for this system)."""
    s = ar.aeroelastic_system(2.0, stiffness=ar.PitchStiffness.linear(), lattice=SMALL, rom=R10)
    y0 = s.initial_state(alpha0=0.01)
    u0, u1 = np.array([0.002, -0.001]), np.array([0.0005, 0.0003])  # force_ext, moment_ext
    it = ar.PiecewiseIntegrator(s, y0)
    it.set_inputs(*u0)
    it.set_input_rates(*u1)
    T = 7.3
    it.advance(T)
    n = s.n
    M = np.zeros((n + 2, n + 2))
    M[:n, :n] = s.A_lin
    M[:n, n] = s.B_in @ u0
    M[:n, n + 1] = s.B_in @ u1
    M[n + 1, n] = 1.0
    exact = (expm(M * T) @ np.concatenate([y0, [1.0, 0.0]]))[:n]
    assert np.abs(it.y - exact).max() < 1e-11 * np.abs(exact).max()
    # the inputs' values moved on with their slopes
    assert it.moment_ext == pytest.approx(u0[1] + u1[1] * T, rel=1e-14)


def test_a_held_gust_staircase_converges_to_the_kernels_gust_ramp():
    """A linear gust on the non-linear system: the zero-order hold of its midpoint samples on
    grids 16 and 64 x finer than the ramp's output step converges to the kernel's first-order
    hold at first order (the staircase is off the ramp by O(dt): the physical state's offset
    T_g g at the sample), so the errors fall by 4 +- 1 from 16 to 64 (written here)."""
    s = ar.aeroelastic_system(2.0, lattice=SMALL, rom=R10)
    y0 = s.initial_state(alpha0=math.radians(2.0))
    ramp = ar.simulate(s, y0, 20.0, dt_out=0.05, gust=lambda t: 0.001 * t, hold="linear")
    errors = []
    for k in (16, 64):
        dt = 0.05 / k
        held = ar.simulate(s, y0, 20.0, dt_out=dt, gust=lambda t, dt=dt: 0.001 * (t + dt / 2))
        errors.append(np.abs(ramp.y[-1] - held.y[-1]).max() / np.abs(ramp.y).max())
    print(f"staircase vs ramp: {errors[0]:.2e} (x16), {errors[1]:.2e} (x64)")
    assert 3.0 < errors[0] / errors[1] < 5.0


@pytest.fixture(scope="module")
def frozen():
    return ar.aeroelastic_system(
        1.0, section=ar.SectionParams(mu=1e6), stiffness=ar.PitchStiffness.linear(), lattice=SMALL,
        rom=ar.RomParams(10, False), gust_convected=True,
    )  # fmt: skip


def _g_le(t):
    """The leading-edge gust written here: 0 before 0.2, then 0.01 + 0.02 (t - 0.2), slope -0.03 from 1.1."""
    t = np.asarray(t, dtype=float)
    g1 = 0.01 + 0.02 * (t - 0.2)
    g2 = 0.01 + 0.02 * 0.9 - 0.03 * (t - 1.1)
    return np.where(t < 0.2, 0.0, np.where(t < 1.1, g1, g2))


def test_a_piecewise_linear_gust_reaches_each_point_after_its_delay(frozen):
    """g_i(t) = g_LE(t - (x_i + 1)/U) to rounding at every output and between the point events
    (without a front width: the library's default spreads each jump over one element)."""
    s = frozen
    it = ar.PiecewiseIntegrator(s, np.zeros(s.n), front_width=0.0)
    d = s.gust_delays
    worst = 0.0
    for t_next in np.arange(0.1, 4.0, 0.1):
        if abs(it.t - 0.2) < 1e-12:
            it.set_leading_edge_gust(0.01, 0.02)
        if abs(it.t - 1.1) < 1e-12:
            it.set_leading_edge_gust(float(_g_le(1.1)), -0.03)
        it.advance(t_next - it.t)
        expect = _g_le(it.t - d)
        worst = max(worst, np.abs(it.gust_points - expect).max())
    assert worst < 1e-15 * 50


def test_a_front_width_spreads_the_jump_over_a_linear_ramp(frozen):
    """A jump 0 -> 0.01 at t = 0 with a front width w = 0.1: point i goes from 0 at d_i - w/2 to
    0.01 at d_i + w/2 linearly (written here), a step without the width."""
    s = frozen
    w = 0.1
    it = ar.PiecewiseIntegrator(s, np.zeros(s.n), front_width=w)
    it.advance(0.5)  # the first point's ramp would start before the jump: start the gust later
    it.set_leading_edge_gust(0.01)
    d = s.gust_delays
    t0 = it.t
    for t in np.arange(0.52, 3.0, 0.013):
        it.advance(t - it.t)
        expect = 0.01 * np.clip((it.t - t0 - d + w / 2) / w, 0.0, 1.0)
        assert np.abs(it.gust_points - expect).max() < 1e-14


def test_the_monodromy_matrix_equals_finite_differences_of_the_flow(lco_system):
    """The kernel's variational mode (the exact derivative of its step map) against central
    differences of its own flow (eps = 1e-6: truncation ~eps^2 |y'''|, rounding ~1e-16/eps),
    over 12 tau with crossings of +-alpha_s; tolerance 1e-6 of max |Phi|."""
    s = lco_system
    flow = po.PiecewiseFlow(s)
    y0 = s.initial_state(alpha0=math.radians(3.0))
    y0 = flow.propagate(y0, 30.0, jac=False)[0]  # a state on the transient, aero states non-zero
    yT, Phi, cr = flow.propagate(y0, 12.0)
    assert len(cr) >= 2
    eps = 1e-6
    FD = np.empty_like(Phi)
    for j in range(s.n):
        dy = np.zeros(s.n)
        dy[j] = eps * max(1.0, abs(y0[j]))
        FD[:, j] = (
            flow.propagate(y0 + dy, 12.0, jac=False)[0] - flow.propagate(y0 - dy, 12.0, jac=False)[0]
        ) / (2 * dy[j])
    err = np.abs(Phi - FD).max() / np.abs(Phi).max()
    print(f"monodromy vs finite differences: {err:.2e}")
    assert err < 1e-6


@pytest.mark.parametrize("stiffness", [ar.PitchStiffness(), ar.PitchStiffness(math.radians(0.5), 0.0),
                                       ar.PitchStiffness(0.0, 3.0)])  # fmt: skip
def test_mirrored_initial_pitch_gives_exactly_mirrored_motion(U_L, stiffness):
    """f(-alpha) = -f(alpha) and the kernel's arithmetic is odd in the state: +-alpha0 give y and
    -y bit for bit (the crossings located at the same times), loads included."""
    s = ar.aeroelastic_system(0.3 * U_L, stiffness=stiffness)
    a = ar.simulate(s, s.initial_state(alpha0=math.radians(3.0)), 60.0, dt_out=0.5)
    b = ar.simulate(s, s.initial_state(alpha0=-math.radians(3.0)), 60.0, dt_out=0.5)
    assert a.n_events == b.n_events
    assert np.array_equal(a.y, -b.y) and np.array_equal(a.lmh, -b.lmh)


def test_simulate_chunks_equals_simulate_bit_for_bit(lco_system):
    s = lco_system
    y0 = s.initial_state(alpha0=math.radians(3.0))
    whole = ar.simulate(s, y0, 30.0, dt_out=0.1, inputs=lambda t: (0.0, 0.001 * math.sin(t), 0.0))
    parts = list(
        ar.simulate_chunks(
            s, y0, 30.0, dt_out=0.1, inputs=lambda t: (0.0, 0.001 * math.sin(t), 0.0), chunk=70
        )
    )
    assert len(parts) == 5 and parts[0].t[0] == 0.0
    assert np.array_equal(np.concatenate([p.y for p in parts]), whole.y)
    assert np.array_equal(np.concatenate([p.lmh for p in parts]), whole.lmh)


def test_a_forged_integrator_state_is_refused_naming_the_field(lco_system):
    it = ar.PiecewiseIntegrator(lco_system, lco_system.initial_state(alpha0=math.radians(3.0)))
    it.advance(3.0)
    good = it.snapshot()
    cases = {
        "z": dict(z=good.z[:-1]),
        "region": dict(region=2),
        "n_events": dict(n_events=-1),
        "t": dict(t=math.nan),
        "flap_cmd": dict(flap_cmd=0.1),
        "gust_points": dict(gust_points=np.zeros(40)),
    }
    for name, change in cases.items():
        bad = ar.IntegratorState(**{**good.__dict__, **change})
        with pytest.raises(ValueError, match=name):
            it.restore(bad)
    # another region's label on these coordinates: refused (their real modes or alpha do not fit)
    outside = ar.IntegratorState(**{**good.__dict__, "region": 0 if good.region else 1})
    with pytest.raises(ValueError, match="region|real mode"):
        it.restore(outside)
    it.restore(good)


def test_the_band_crossed_within_one_step_lands_in_the_right_region():
    """Pitching down fast from just above the freeplay band, one internal step (0.1) crosses the
    whole band: the crossing of -alpha_s must be found although the step starts on +alpha_s just
    after crossing it. Reference: solve_ivp (DOP853, rtol 1e-13) restarted at each crossing; the
    kernel's error is its own ETDRK4 truncation, fourth order in h_max (measured 1.0e-7, 7.3e-9,
    4.6e-10 at h_max 0.1, 0.05, 0.025; a wrong region after the band gave 2.8e-4)."""
    s = ar.aeroelastic_system(1.886)
    a_s = s.stiffness.alpha_s
    y0 = s.initial_state(alpha0=2 * a_s, alphadot0=-0.5)
    ref = ar.simulate_solve_ivp(s, y0, 1.0, dt_out=0.1, rtol=1e-13, atol=1e-15)
    errors = []
    for h in (0.1, 0.05, 0.025):
        r = ar.simulate(s, y0, 1.0, dt_out=0.1, h_max=h)
        assert r.n_events == ref.n_events == 2
        errors.append(np.abs(r.alpha - ref.alpha).max())
    assert errors[0] < 1e-6, errors
    # fourth order: each halving divides the error by about 16 (at least 8 allows for rounding)
    assert errors[0] / errors[1] > 8 and errors[1] / errors[2] > 8, errors
    integ = ar.PiecewiseIntegrator(s, y0)
    integ.advance(0.1)
    alpha = integ.y[s.i_alpha]
    assert integ.region == -1 and alpha < -a_s
