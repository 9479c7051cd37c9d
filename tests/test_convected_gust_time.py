"""Convected (frozen) gust in the time domain: the delay line, Kussner, Sears, the FMU.

The gust input is the gust at the leading edge; it reaches collocation point x_i after
(x_i + 1)/U (the kernel's delay line, docs/kernel.md). References, independent of the time-domain code:

* the ROM's own responses in the frequency-domain code (``lift_response``): the sharp-edged
  gust's lift ``gust_step_response(..., convected=True)`` and the harmonic gust's
  ``load_transfer(k, "sears", model="rom")`` - the same model, computed by modal quadrature and
  by a frequency-domain solve, not by the integrator: the time-domain lift must equal them
  (consistency);
* Kussner's function and Sears' function (``theodorsen``), which the ROM meets within its own
  measured error (tests/test_convected_gust_aero.py: Kussner 0.0535 max outside the trailing-edge
  window; Sears amplitude 1.70 %, 2.40 %, 7.04 % and phase 1.07, 2.60, 4.92 deg at k = 0.1, 0.5, 1).

The frozen structure is mu = 1e6 at U = 1 (tau' = U tau = tau), as the frequency-domain models
have no motion; the ROM is R = 20 without static correction, as there. Tolerances are 1.5 x the
measured value (rounded up), the project's convention, or the convergence argument stated.

The input treatment (docs/gust.md, section 4): a jump of the leading-edge gust reaches each point
as a ramp one element long (dx/U), and the loads carry the points' rates (the non-circulatory load
of the front crossing each point), so the samples are the loads themselves: no term of the model is
added to or removed from them before they are compared.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

import airfoil_rom as ar
from airfoil_rom import theodorsen
from airfoil_rom.cosim.session import CoSimSession
from airfoil_rom.cosim.spec import OUTPUT_NAMES, parameter_defaults, validate_parameters
from airfoil_rom.cosim.state_codec import FmuState
from airfoil_rom.lift_response import gust_step_response, load_transfer

ROM = ar.RomParams(20, False)
MARGIN = 1.5


@pytest.fixture(scope="module")
def frozen():
    """The frozen section at U = 1 with the per-point gust matrices."""
    return ar.aeroelastic_system(
        1.0,
        section=ar.SectionParams(mu=1e6),
        stiffness=ar.PitchStiffness.linear(),
        rom=ROM,
        gust_convected=True,
    )


# --------------------------------------------------------------------------- the matrices
@pytest.mark.parametrize("flap", [None, ar.FlapParams()])
def test_per_point_gust_matrices_sum_to_the_uniform_ones(flap):
    """The uniform gust is W += U g 1_M: the sum of the per-point columns, to rounding."""
    s = ar.aeroelastic_system(2.0, flap=flap, gust_convected=True)
    u = ar.aeroelastic_system(2.0, flap=flap)
    for per_point, uniform in ((s.T_G, u.T_g), (s.B_G, u.B_g), (s.B_Ghat, u.B_ghat), (s.Ga_G, u.Ga_g)):
        assert np.abs(per_point.sum(axis=1) - uniform).max() <= 1e-13 * np.abs(uniform).max()
    Lg = u.load_rows[2]
    assert np.abs(s.gust_load_rows.sum(axis=0) - Lg).max() <= 1e-13 * np.abs(Lg).max()
    # no h, alpha (or beta) offset: a point's gust step leaves the displacements continuous
    rows = [s.i_h, s.i_alpha] + ([] if flap is None else [s.i_beta])
    assert np.all(s.T_G[rows] == 0.0)
    assert np.allclose(s.gust_delays, (s.x_colloc + 1.0) / 2.0, rtol=0, atol=0)


def test_without_the_convected_gust_the_system_is_unchanged():
    s = ar.aeroelastic_system(2.0)
    assert s.T_G is None and s.B_Ghat is None and not s.gust_convected
    c = ar.aeroelastic_system(2.0, gust_convected=True)
    for name in ("A_bar", "B_bar", "A0", "e", "B_in", "B_g", "T_g", "B_ghat", "Ga_g", "Ga_y", "Gd_yd"):
        assert np.array_equal(getattr(s, name), getattr(c, name)), name
    with pytest.raises(ValueError, match="gust_convected must be a Boolean"):
        ar.aeroelastic_system(2.0, gust_convected="yes")


def test_uniform_gust_through_the_points_equals_the_uniform_input(frozen):
    """g_vec = g 1_M is the uniform gust: the same run to rounding (the two paths sum differently)."""
    s = frozen
    y0 = s.initial_state(alpha0=0.01)
    a = ar.PiecewiseIntegrator(s, y0)
    b = ar.PiecewiseIntegrator(s, y0)
    a.set_inputs(gust=0.02)
    b.set_inputs(gust_points=np.full(s.x_colloc.size, 0.02))
    a.advance(5.0)
    b.advance(5.0)
    assert np.abs(a.y - b.y).max() <= 1e-12 * np.abs(a.y).max()
    la, lb = np.array(a.loads()), np.array(b.loads())
    assert np.abs(la - lb).max() <= 1e-12 * np.abs(la).max()


def test_gust_points_need_a_convected_system():
    s = ar.aeroelastic_system(2.0)
    it = ar.PiecewiseIntegrator(s, np.zeros(s.n))
    with pytest.raises(ValueError, match="gust_convected=True"):
        it.set_gust_points(np.zeros(40))
    c = ar.aeroelastic_system(2.0, gust_convected=True)
    it = ar.PiecewiseIntegrator(c, np.zeros(c.n))
    with pytest.raises(ValueError, match="gust_points must be 40 finite values"):
        it.set_gust_points(np.zeros(3))


# --------------------------------------------------------------------------- the delay line
def test_delay_line_arrival_times_and_a_change_of_speed():
    """A front emitted at t_c reaches x_i at t_c + (x_i + 1)/U; after a change of U at t_s it keeps
    its position x_f = -1 + U1 (t_s - t_c) and arrives at t_s + (x_i - x_f)/U2 (written here)."""
    lat = ar.LatticeParams(n_chord=4, n_wake=20, relaxation=0.99)
    kw = dict(section=ar.SectionParams(mu=1e6), stiffness=ar.PitchStiffness.linear(), lattice=lat,
              rom=ar.RomParams(4, False), gust_convected=True)  # fmt: skip
    s1, s2 = ar.aeroelastic_system(2.0, **kw), ar.aeroelastic_system(0.5, **kw)
    x = s1.x_colloc
    it = ar.PiecewiseIntegrator(s1, np.zeros(s1.n), front_width=0.0)  # sharp fronts: exact arrivals
    it.advance(1.0)
    it.set_leading_edge_gust(0.3)
    arrivals = 1.0 + (x + 1.0) / 2.0
    t_s = 1.0 + 0.5 * (arrivals[0] + arrivals[1]) - 1.0  # between the first two arrivals
    it.advance(t_s - 1.0)
    assert list(it.gust_points) == [0.3, 0.0, 0.0, 0.0]
    it.set_system(s2)
    x_f = -1.0 + 2.0 * (t_s - 1.0)
    later = t_s + (x[1:] - x_f) / 0.5
    for j, t_a in enumerate(later):
        it.advance(t_a - 1e-9 - it.t)
        assert it.gust_points[j + 1] == 0.0
        it.advance(2e-9)
        assert it.gust_points[j + 1] == 0.3
    uniform = ar.aeroelastic_system(2.0, **dict(kw, gust_convected=False))
    with pytest.raises(ValueError, match="gust_convected=True"):
        ar.PiecewiseIntegrator(uniform, np.zeros(uniform.n)).set_leading_edge_gust(0.1)


def test_step_reaches_each_point_after_its_delay_as_a_ramp_one_element_long(frozen):
    """The library driver's default front: point i ramps from 0 to 1 over d_i -+ dx/(2U), the
    time the front takes to cross its element (written here; measured 1e-13, bound 1e-12)."""
    s = frozen
    res = ar.simulate(s, np.zeros(s.n), 2.5, dt_out=0.0125, gust=1.0, convected=True)
    d, w = s.gust_delays, 2.0 / s.x_colloc.size / s.U
    expect = np.clip((res.t[:, None] - d[None, :]) / w + 0.5, 0.0, 1.0)
    assert np.abs(res.gust_points - expect).max() < 1e-12
    # h and alpha are continuous across every arrival (T_G has no h, alpha rows) and tiny (mu = 1e6)
    assert np.abs(res.y[:, [s.i_h, s.i_alpha]]).max() < 1e-4


# --------------------------------------------------------------------------- Kussner
@pytest.mark.slow  # 10 s; through the FMU the same is tests/test_gust_fmu.py's
def test_sharp_edged_gust_after_the_transit_equals_the_rom_and_follows_kussner(frozen):
    """Once the front has passed the chord (tau' >= 2.3, outside the trailing-edge window of the
    frequency-domain test) the held lift is the ROM's step response: the frequency-domain one
    spreads the front over one element (dx/U), an O(dx) change that has decayed by then, measured
    1.6e-4 of 2 pi; and Kussner within the ROM's measured error (0.0535 max, 0.011 for s >= 4)."""
    s = frozen
    res = ar.simulate(s, np.zeros(s.n), 20.0, dt_out=0.05, gust=1.0, convected=True)
    sel = res.t >= 2.3
    tau, cl = res.t[sel], res.loads()["cl"][sel] / (2 * np.pi)
    rom = gust_step_response(tau, "rom", rom=ROM, convected=True) / (2 * np.pi)
    psi = theodorsen.kussner_function(tau)
    e_rom = np.abs(cl - rom).max()
    e_psi, e_psi4 = np.abs(cl - psi).max(), np.abs(cl - psi)[tau >= 4].max()
    e_rom_psi = np.abs(rom - psi)[tau >= 4].max()
    print(f"time vs ROM {e_rom:.2e}; vs Kussner {e_psi:.4f}, s >= 4 {e_psi4:.4f} (ROM {e_rom_psi:.4f})")
    assert e_rom < MARGIN * 1.7e-4
    assert e_psi < MARGIN * 0.0535
    assert e_psi4 < MARGIN * 0.011
    assert res.loads()["cl"][-1] / (2 * np.pi) == pytest.approx(psi[-1], abs=MARGIN * 0.0015)


@pytest.mark.slow  # seconds to a minute on 2 cores: make test-slow, .ci/run
def test_sharp_edged_gust_impulse_over_the_transit_equals_the_rom(frozen):
    """The lift's integral over the transit [0, 2.5], the impulse the front imparts, from the samples
    as they are (the rates of the ramps are in them): it equals the frequency-domain ROM's (front
    spread over dx/U, as the driver's) and, within the ROM's error, Kussner's 2 pi int psi ds.
    Measured: time 6.34793, ROM 6.34793 (5e-7: the trapezoid), Kussner 6.6825 (ROM 5.0 % low: its
    transient at high frequency, tests/test_convected_gust_aero.py). The held samples without the
    rates (before docs/gust.md) needed the crossings' impulses added to get there."""
    s = frozen
    dt = 0.00125
    res = ar.simulate(s, np.zeros(s.n), 2.5, dt_out=dt, gust=1.0, convected=True)
    area = np.trapezoid(res.loads()["cl"], res.t)
    tt = np.linspace(1e-9, 2.5, 20001)
    area_rom = np.trapezoid(gust_step_response(tt, "rom", rom=ROM, convected=True), tt)
    area_k = 2 * np.pi * quad(lambda x: float(theodorsen.kussner_function(np.array([x]))[0]), 0, 2.5)[0]
    print(f"impulse: time {area:.5f}, ROM {area_rom:.5f}, Kussner {area_k:.5f}")
    assert abs(area / area_rom - 1) < 1e-5  # the trapezoid's error with dt = 1/40 of an element
    assert abs(area / area_k - 1) < MARGIN * abs(area_rom / area_k - 1)


# --------------------------------------------------------------------------- Sears
@pytest.mark.parametrize(
    ("k", "amp", "phase", "measured"),
    [(0.1, 0.0170, 1.07, 8.6e-6), (0.5, 0.0240, 2.60, 3.8e-5), (1.0, 0.0708, 4.92, 4.5e-4)],
)
def test_sinusoidal_gust_steady_lift_equals_the_rom_and_sears(frozen, k, amp, phase, measured):
    """g_LE = sin(k tau') sampled at the communication points (dt = 0.05) and interpolated linearly
    between them (``hold="linear"``: the table host of docs/gust.md), the lift samples fitted as
    they are: the ROM's transfer function (``load_transfer``, frequency domain) to the input
    treatment's O((k dt)^2) (measured 8.6e-6, 3.8e-5, 4.5e-4), and Sears within the ROM's own error
    (its amplitude and phase errors, tests/test_convected_gust_aero.py)."""
    s = frozen
    w = k * s.U
    dt = 0.05
    period = 2 * np.pi / w
    t_end = dt * round((4 * period + 40.0 / s.U) / dt)
    res = ar.simulate(s, np.zeros(s.n), t_end, dt_out=dt, gust=lambda t: math.sin(w * t), convected=True,
                      hold="linear")  # fmt: skip
    t, cl = res.t, res.loads()["cl"]
    sel = t >= t_end - 2 * period
    A = np.column_stack([np.ones(sel.sum()), np.sin(w * t[sel]), np.cos(w * t[sel])])
    c = np.linalg.lstsq(A, cl[sel], rcond=None)[0]
    H = c[1] + 1j * c[2]
    H_rom = load_transfer(k, "sears", -0.5, "rom", rom=ROM)["cl"]
    e = ar.lift_errors(H, theodorsen.lift_coefficient_sears(k, reference="leading_edge"))
    rel = abs(H / H_rom - 1)
    print(
        f"Sears k={k}: |H/H_rom - 1| = {rel:.2e}; vs Sears {100 * e['amplitude_error']:+.2f} %, "
        f"{e['phase_error_deg']:+.2f} deg"
    )
    assert rel < MARGIN * measured
    assert abs(e["amplitude_error"]) < MARGIN * amp
    assert abs(e["phase_error_deg"]) < MARGIN * phase


# --------------------------------------------------------------------------- the session and the FMU
def _values(**kw):
    v = parameter_defaults(U=2.0)
    v.update(gust_convected=True, **kw)
    return v


def _gust(t):
    return 0.01 * math.sin(0.7 * t) if t < 3.0 else -0.02


def _reference(values, t_end, dt):
    spec = validate_parameters(values)
    s = ar.aeroelastic_system(
        spec.U,
        section=spec.section,
        stiffness=spec.stiffness,
        lattice=spec.lattice,
        rom=spec.rom,
        gust_convected=True,
    )
    y0 = s.initial_state(alpha0=spec.alpha0)
    return ar.simulate(s, y0, t_end, dt_out=dt, gust=_gust, h_max=spec.max_step, convected=True)


def test_session_equals_the_library_driver_bit_for_bit():
    values = _values()
    dt, n = 0.05, 200
    sess = CoSimSession(values)
    out = []
    for i in range(n):
        sess.set_inputs(0.0, 0.0, _gust(i * dt))
        sess.advance(dt)
        out.append(sess.output_values())
    out = np.array(out)
    res = _reference(values, n * dt, dt)
    loads = res.loads()
    for j, ref in enumerate((res.h, res.alpha, res.hdot, res.alphadot, loads["cl"], loads["cm"])):
        assert np.array_equal(out[:, j], ref[1:]), OUTPUT_NAMES[j]


def test_session_state_round_trip_with_changes_in_flight():
    values = _values()
    dt = 0.05
    sess = CoSimSession(values)

    def run(session, i0, i1):
        rows = []
        for i in range(i0, i1):
            session.set_inputs(0.0, 0.0, _gust(i * dt))
            session.advance(dt)
            rows.append(session.output_values())
        return np.array(rows)

    run(sess, 0, 50)
    snap = sess.snapshot()
    assert snap.integrator.gust_knots.shape[0] > 5  # changes on the chord
    blob = FmuState({"x": 1}, snap).to_bytes()
    first = run(sess, 50, 120)
    sess.set_speed(2.5)  # another path; the fronts move on at the new speed
    run(sess, 120, 130)
    sess.restore(snap)
    assert np.array_equal(run(sess, 50, 120), first)
    fresh = CoSimSession.from_state(FmuState.from_bytes(blob).session)
    assert np.array_equal(run(fresh, 50, 120), first)
    # the state does not fit a uniform-gust session
    with pytest.raises(ValueError, match="other fixed parameters"):
        CoSimSession(parameter_defaults(U=2.0)).restore(snap)


def test_uniform_session_state_bytes_have_no_gust_fields():
    """gust_convected = false: the FMU state is written as before (no new header entries)."""
    sess = CoSimSession(parameter_defaults(U=2.0))
    sess.set_inputs(0.0, 0.0, 0.01)
    sess.advance(1.0)
    snap = sess.snapshot()
    assert snap.integrator.gust_line is None and snap.integrator.gust_points is None
    blob = FmuState({}, snap).to_bytes()
    assert b"gust_line" not in blob and b"gust_points" not in blob and b"gust_knots" not in blob
    back = FmuState.from_bytes(blob).session
    assert back.integrator.gust_line is None and back.integrator.gust_points is None


def test_an_unchanged_leading_edge_gust_leaves_the_run_unchanged(frozen):
    """Setting the leading-edge gust to its value (0) emits no front: the same run bit for bit."""
    s = frozen
    a = ar.PiecewiseIntegrator(s, s.initial_state(alpha0=0.01))
    b = ar.PiecewiseIntegrator(s, s.initial_state(alpha0=0.01))
    for _ in range(10):
        a.advance(0.3)
        b.set_leading_edge_gust(0.0)
        b.advance(0.3)
    assert np.array_equal(a.y, b.y) and a.t == b.t


def test_fmu_with_the_convected_gust_equals_the_library_bit_for_bit(fmu_dir, md):
    """The built FMU (gust_convected = true, the gust stepped through a sine and a step) equals the
    library driver bit for bit, and its state round trip with gust changes in flight is exact."""
    from fmu_instance import Instance

    values = _values()
    dt, n = 0.05, 120
    inst = Instance(fmu_dir, md, start_values={"gust_convected": True, "U": 2.0})
    names = ("h", "alpha", "hdot", "alphadot", "lift", "moment")
    vrs = inst.vr(*names)
    gust_vr = inst.vr("gust")
    out = []
    state = None
    for i in range(n):
        inst.fmu.setReal(gust_vr, [_gust(i * dt)])
        inst.fmu.doStep(i * dt, dt)
        out.append(inst.fmu.getReal(vrs))
        if i == 49:
            state = inst.fmu.serializeFMUstate(inst.fmu.getFMUstate())
    out = np.array(out)
    res = _reference(values, n * dt, dt)
    loads = res.loads()
    for j, ref in enumerate((res.h, res.alpha, res.hdot, res.alphadot, loads["cl"], loads["cm"])):
        assert np.array_equal(out[:, j], ref[1:]), names[j]
    inst.fmu.setFMUstate(inst.fmu.deSerializeFMUstate(state))
    again = []
    for i in range(50, n):
        inst.fmu.setReal(gust_vr, [_gust(i * dt)])
        inst.fmu.doStep(i * dt, dt)
        again.append(inst.fmu.getReal(vrs))
    assert np.array_equal(np.array(again), out[50:])
    inst.close()


# --------------------------------------------------------------------------- the linear export
@pytest.mark.parametrize(
    ("U", "mu"),
    [(1.0, 1e6), (2.0, 100.0)],  # the frozen section; the paper's section at about 0.3 U_L
)
def test_linear_export_pade_delays_against_the_exact_delays(U, mu):
    """The export's gust-to-lift response (second-order Pade per point) against the same model with
    the exact delays e^{-i w d_i}, written here from the system: C (iw - A)^-1 B_Ghat g_vec + c_G g_vec.
    Measured |H/H_exact - 1|: 2.0e-7, 6.1e-4, 1.79e-2 (frozen) and 5.6e-7, 3.7e-4, 1.81e-2 (mu = 100)
    at k = 0.1, 0.5, 1: the all-pass approximant's phase error grows as (w d)^5, 0.034 rad at the
    trailing edge (w d = 2) at k = 1."""
    from airfoil_rom.statespace import linear_state_space

    sec = ar.SectionParams(mu=mu)
    ss = linear_state_space(U, section=sec, gust_convected=True)
    u0 = linear_state_space(U, section=sec)
    s = ar.aeroelastic_system(U, section=sec, stiffness=ar.PitchStiffness.linear(), gust_convected=True)
    assert ss.A.shape[0] == s.n + 2 * s.x_colloc.size and np.all(ss.poles().real < 1e-6)
    il, ig = ss.output_names.index("lift"), ss.input_names.index("gust")
    Ly, Lyd, _ = s.load_rows
    cG = ((Ly.T + Lyd.T @ s.A_lin) @ s.T_G + Lyd.T @ s.B_G + s.gust_load_rows.T)[0] / U**2
    for k, bound in ((0.1, 1e-6), (0.5, 9.2e-4), (1.0, 2.8e-2)):  # 1.5 x measured (max of the cases)
        w = k * U
        H = ss.C[il] @ np.linalg.solve(1j * w * np.eye(ss.A.shape[0]) - ss.A, ss.B[:, ig]) + ss.D[il, ig]
        gv = np.exp(-1j * w * s.gust_delays)
        H_exact = u0.C[il] @ np.linalg.solve(1j * w * np.eye(s.n) - u0.A, s.B_Ghat @ gv) + cG @ gv
        print(f"export U={U} k={k}: |H/H_exact - 1| = {abs(H / H_exact - 1):.2e}")
        assert abs(H / H_exact - 1) < bound
    # the uniform export is unchanged by the option
    assert np.array_equal(linear_state_space(U, section=sec).A, u0.A)


def test_mirrored_convected_gust_gives_mirrored_nonlinear_response(U_L):
    """The freeplay + cubic spring is odd: -g_LE(tau) from rest gives -y exactly (switching events
    located in both runs at the same times), as for the uniform gust (tests/test_gust.py)."""
    s = ar.aeroelastic_system(0.3 * U_L, gust_convected=True)

    def gust(t):
        return 0.02 * math.sin(0.5 * t)

    a = ar.simulate(s, np.zeros(s.n), 100.0, dt_out=0.25, gust=gust, convected=True)
    b = ar.simulate(s, np.zeros(s.n), 100.0, dt_out=0.25, gust=lambda t: -gust(t), convected=True)
    assert a.n_events > 0 and a.n_events == b.n_events
    assert np.abs(a.y + b.y).max() <= 1e-13 * np.abs(a.y).max()
    assert np.abs(a.lmh + b.lmh).max() <= 1e-13 * np.abs(a.lmh).max()
