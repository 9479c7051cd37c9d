"""Prototype of the FMU's gust input treatment (docs/gust.md), with solve_ivp on the assembled ROM.

The test-side model of the input treatment that the kernel, the library and both FMUs now
implement (docs/gust.md), written independently of them with solve_ivp and measured against the
exact references (tests/test_gust_loads_references.py); the FMU's own samples are tested in
tests/test_gust_fmu.py. The system is linear on a held section (mu = 1e6, linear spring, U = 1: s =
tau), the issue's set-up, at the defaults (R = 20, static correction on) unless stated:

    y_hat' = A_lin y_hat + B_ghat g(t) + B_Ghat g_vec(t),   y = y_hat + T_g g + T_G g_vec,
    y' = y_hat' + T_g g' + T_G g_vec',  loads from (y, y', g, g', g_vec, g_vec')  (aeroelastic.py).

The input treatment (what a host's calls become):

* each input is piecewise linear, u(t) = v_n + s_n (t - t_n) on (t_n, t_n+1] (knots: time, value,
  slope; the slope from fmi2SetRealInputDerivatives, 0 from a host that gives none);
* the convected gust's leading-edge knots feed a delay line: point i sees g_LE(t - d_i),
  d_i = (x_i + 1)/U, and each jump of the leading-edge value (a new value that differs from the
  previous segment's end) is spread at each point over a linear ramp of width ``width`` (default
  dx/U, the time the front takes to cross one element) centred on the arrival t_n + d_i;
* a sample at the end of a step uses the left limits of the values and rates; with
  ``central_rate`` each point's rate in the loads is the central difference of its signal over the
  last step, (g_i(t + h/2) - g_i(t - h/2))/h, where that is already known (d_i >= (h + width)/2),
  instead of the piecewise-constant slope of the current segment (which is off by (theta - 1/2) h g''
  at the fraction theta of the segment where the sample falls).

Integration: solve_ivp (DOP853, rtol 1e-11) on each interval between the breakpoints of the input
(the knots, the arrivals and the ramp ends), where the input is linear; the samples are interval
ends. Tolerances are 1.5 x the measured value unless stated (the project's convention).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from test_gust_loads_references import duhamel, kussner, sears_le, theodorsen_C, wagner

import airfoil_rom as ar
from airfoil_rom.lift_response import gust_step_response

DX = 0.05  # the paper's lattice: M = 40
DT = 0.05  # issue 19's communication step
MARGIN = 1.5


@dataclass
class Knots:
    """A piecewise-linear input: v_k + s_k (t - t_k) on (t_k, t_k+1], 0 before t_0 (left-continuous);
    J_k the jump at t_k (v_k minus the previous segment's end)."""

    t: np.ndarray
    v: np.ndarray
    s: np.ndarray

    def __post_init__(self):
        self.t, self.v, self.s = (np.asarray(a, dtype=float) for a in (self.t, self.v, self.s))
        ends = self.v[:-1] + self.s[:-1] * np.diff(self.t)
        self.J = self.v - np.concatenate([[0.0], ends])

    def base(self, tau):
        """Value and rate at tau (array), jumps kept sharp."""
        k = np.searchsorted(self.t, tau, side="left") - 1
        kk = np.maximum(k, 0)
        on = k >= 0
        return np.where(on, self.v[kk] + self.s[kk] * (tau - self.t[kk]), 0.0), np.where(on, self.s[kk], 0.0)

    def spread(self, tau, width):
        """Value and rate at tau with each jump spread over a ramp of width ``width`` centred on
        its knot: on (t_k - w/2, t_k + w/2] the signal goes linearly from the previous segment's
        value at the ramp's start to the new segment's at its end (the kernel's delay line,
        docs/kernel.md). Ramps of neighbouring knots must not overlap (w <= the knot spacing)."""
        val, rate = self.base(tau)
        if width <= 0.0:
            return val, rate
        if self.t.size > 1 and width > np.diff(self.t).min() * (1 + 1e-12):
            raise ValueError("the prototype's ramps must not overlap: width <= knot spacing")
        # the knot whose ramp holds tau: t_k in [tau - w/2, tau + w/2) (x in (-1/2, 1/2])
        k = np.searchsorted(self.t, tau - width / 2 - 1e-9 * width, side="left")
        j = np.clip(k, 0, self.t.size - 1)
        x = (tau - self.t[j]) / width
        inside = (k < self.t.size) & (x > -0.5 + 1e-9) & (x <= 0.5 + 1e-9) & (self.J[j] != 0)
        prev = np.clip(j - 1, 0, self.t.size - 1)
        start_t = self.t[j] - width / 2
        old = np.where(j > 0, self.v[prev] + self.s[prev] * (start_t - self.t[prev]), 0.0)
        new = self.v[j] + self.s[j] * width / 2
        slope = (new - old) / width
        val = np.where(inside, old + slope * (tau - start_t), val)
        rate = np.where(inside, slope, rate)
        return val, rate


def host_knots(g, g_rate, dt: float, t0: float, n: int, host: str) -> Knots:
    """The knots a host's calls make for the signal g at t_j = t0 + j dt, j < n.

    ``derivatives``: g(t_j) and the derivative g'(t_j) (FMI semantics: the derivative at the
    communication point); ``table``: g(t_j) and the secant (g(t_j+1) - g(t_j))/dt (a host that
    interpolates a table linearly); ``zoh``: g(t_j) held (no derivatives); ``zoh_mid``: g(t_j + dt/2)
    held (issue 19's set-up); ``foh``: a zoh host's values ramped by the FMU from the previous value
    over the step (the causal first-order hold, one step late)."""
    t = t0 + dt * np.arange(n)
    if host == "derivatives":
        return Knots(t, g(t), g_rate(t))
    if host == "table":
        return Knots(t, g(t), (g(t + dt) - g(t)) / dt)
    if host == "zoh":
        return Knots(t, g(t), 0 * t)
    if host == "zoh_mid":
        return Knots(t, g(t + dt / 2), 0 * t)
    if host == "foh":
        return Knots(t, g(t - dt), (g(t) - g(t - dt)) / dt)
    raise ValueError(host)


def held_section(static: bool = True, U: float = 1.0, mu: float = 1e6) -> ar.AeroelasticSystem:
    return ar.aeroelastic_system(
        U,
        section=ar.SectionParams(mu=mu),
        stiffness=ar.PitchStiffness.linear(),
        rom=ar.RomParams(20, static),
        gust_convected=True,
    )


@dataclass(frozen=True)
class Treatment:
    """The FMU's input treatment: the front width (in units of dx/U) and the rate estimate."""

    width: float = 1.0
    central_rate: bool = True
    step: float = DT  # the communication step h (for the central rate)


def _breakpoints(s, t_end, uniform, le, width):
    b = [np.array([0.0, t_end])]
    if uniform is not None:
        b.append(uniform.t)
    if le is not None:
        d = s.gust_delays
        b.append((le.t[:, None] + d).ravel())
        jumps = le.t[le.J != 0]
        if width > 0:
            b += [(jumps[:, None] + d + sgn * width / 2).ravel() for sgn in (-1, 1)]
    b = np.unique(np.concatenate(b))
    b = b[(b >= 0) & (b <= t_end)]
    return b[np.concatenate([[True], np.diff(b) > 1e-11])]


def _inputs(s, t, uniform, le, width):
    """(g, g', g_vec, g_vec') at times t (left limits)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    g, gr = uniform.base(t) if uniform is not None else (np.zeros(t.size), np.zeros(t.size))
    if le is None:
        return g, gr, None, None
    tau = t[:, None] - s.gust_delays[None, :]
    gv, gvr = le.spread(tau, width)
    return g, gr, gv, gvr


def simulate(s, t_out, uniform=None, le=None, treatment=Treatment(), y0=None):
    """Samples (c_l, c_m, c_h) at t_out of the ROM driven by the uniform-gust knots and the
    leading-edge knots with the treatment; y0 the initial y_hat (zero: rest)."""
    width = treatment.width * DX / s.U
    t_out = np.asarray(t_out, dtype=float)
    b = np.unique(np.concatenate([_breakpoints(s, t_out[-1], uniform, le, width), t_out]))
    b = b[np.concatenate([[True], np.diff(b) > 1e-11])]
    conv = le is not None
    B = np.column_stack([s.B_ghat] + ([s.B_Ghat] if conv else []))
    yh = np.zeros(s.n) if y0 is None else np.asarray(y0, dtype=float)
    Y = {}
    want = {round(t, 9): i for i, t in enumerate(t_out)}
    for a, c in zip(b[:-1], b[1:], strict=True):
        g, gr, gv, gvr = _inputs(s, 0.5 * (a + c), uniform, le, width)
        u_mid = np.concatenate([g, gv[0]]) if conv else g
        rate = np.concatenate([gr, gvr[0]]) if conv else gr
        u_a = u_mid - 0.5 * (c - a) * rate

        def rhs(t, y, u_a=u_a, rate=rate, a=a):
            return s.A_lin @ y + B @ (u_a + (t - a) * rate)

        yh = solve_ivp(rhs, (a, c), yh, method="DOP853", rtol=1e-11, atol=1e-14).y[:, -1]
        if round(c, 9) in want:
            Y[want[round(c, 9)]] = yh
    Yh = np.array([Y[i] for i in range(t_out.size)])
    g, gr, gv, gvr = _inputs(s, t_out, uniform, le, width)
    if conv and treatment.central_rate:
        h = treatment.step
        tau = t_out[:, None] - s.gust_delays[None, :]
        known = s.gust_delays >= (h + width) / 2 - 1e-12
        central = (le.spread(tau + h / 2, width)[0] - le.spread(tau - h / 2, width)[0]) / h
        gvr = np.where(known[None, :], central, gvr)
    y = Yh + np.outer(g, s.T_g)
    yd = Yh @ s.A_lin.T + np.outer(g, s.B_ghat) + np.outer(gr, s.T_g)
    if conv:
        y = y + gv @ s.T_G.T
        yd = yd + gv @ s.B_Ghat.T + gvr @ s.T_G.T
    loads = s.loads(y, yd, g, gr, gv, gvr)
    return np.column_stack([loads["cl"], loads["cm"], loads["ch"]])


def periodic_start(s, w: float, convected: bool):
    """y_hat(0) of the steady response to g = sin(w t) (at the leading edge if convected): the ROM's
    own periodic state, so that a run needs no settling time (the input treatment's O((w h)^2)
    departure from it decays with the wake, below the fits' resolution)."""
    B = s.B_Ghat @ np.exp(-1j * w * s.gust_delays) if convected else s.B_ghat
    return np.linalg.solve(1j * w * np.eye(s.n) - s.A_lin, B).imag


def harmonic_loads(s, k, host, convected=True, treatment=Treatment(), periods=2.0) -> np.ndarray:
    """Complex (c_l, c_m, c_h) per unit sinusoidal gust g = sin(k s) (at the leading edge if
    convected), from the samples at the communication points fitted over the last period."""
    w = k * s.U
    h = treatment.step
    n = int(round(periods * 2 * math.pi / w / h))
    t0 = -h * math.ceil((2.0 / s.U + 2 * DX) / h)  # the history the delay line needs at t = 0
    knots = host_knots(
        lambda t: np.sin(w * t), lambda t: w * np.cos(w * t), h, t0, n + 4 - round(t0 / h), host
    )
    t = h * np.arange(1, n + 1)
    y0 = periodic_start(s, w, convected)
    L = simulate(s, t, **({"le": knots} if convected else {"uniform": knots}), treatment=treatment, y0=y0)
    sel = t > t[-1] - 2 * math.pi / w
    A = np.column_stack([np.ones(sel.sum()), np.sin(w * t[sel]), np.cos(w * t[sel])])
    c = np.linalg.lstsq(A, L[sel], rcond=None)[0]
    return c[1] + 1j * c[2]


def harmonic_lift(s, k, host, convected=True, treatment=Treatment(), periods=2.0) -> complex:
    """The lift of :func:`harmonic_loads`."""
    return complex(harmonic_loads(s, k, host, convected, treatment, periods)[0])


@pytest.fixture(scope="module")
def section():
    """The held section at the defaults (static correction on)."""
    return held_section()


def _errors(H, ref):
    e = ar.lift_errors(H, ref)
    return e["amplitude_error"], e["phase_error_deg"]


# --------------------------------------------------------------------------- the prototype itself
def test_without_front_width_the_prototype_is_the_library_s_delay_line_and_the_held_fmu(section):
    """Width 0: the prototype with the central rate equals the library's integrator with
    ``front_width=0`` (the kernel's delay line with sharp fronts, its rate rows and central rate;
    two integrations of one model: bound 1e-9); and the prototype without the rates in the samples
    (the segment's slope, zero between the jumps: the FMU before this work) gives issue 19's
    transit numbers 0.137, 0.281, 0.757 at s = 1, 1.5, 2 (its 3 digits)."""
    s = section
    t = DT * np.arange(1, 61)
    L = simulate(s, t, le=Knots([0.0], [1.0], [0.0]), treatment=Treatment(width=0.0))
    it = ar.PiecewiseIntegrator(s, np.zeros(s.n), front_width=0.0)
    it.set_leading_edge_gust(1.0)
    lib = []
    for _ in t:
        it.advance(DT)
        lib.append(it.loads())
    coefficients = s.load_dict(*np.array(lib).T)
    lib = np.column_stack([coefficients["cl"], coefficients["cm"], coefficients["ch"]])
    assert np.abs(L - lib).max() < 1e-9
    held = simulate(s, t, le=Knots([0.0], [1.0], [0.0]), treatment=Treatment(width=0.0, central_rate=False))
    psi_fmu = held[[19, 29, 39], 0] / (2 * np.pi)
    assert np.abs(psi_fmu - [0.137, 0.281, 0.757]).max() < 6e-4, psi_fmu


def test_with_one_element_front_the_prototype_is_the_rom_step_response():
    """Width dx/U is the front of ``gust_step_response(convected=True)`` (each point's downwash ramps
    over t_i -/+ dx/2, computed there by modal quadrature, no time stepping, no rows): the samples
    equal it (static correction off, as there; the section's motion at mu = 1e6 and the solve:
    measured 4e-6 of 2 pi, bound 1e-5)."""
    s = held_section(static=False)
    t = np.array([0.3, 1.0, 1.5, 1.975, 2.0, 2.1, 3.0, 8.0])
    L = simulate(s, t, le=Knots([0.0], [1.0], [0.0]), treatment=Treatment(central_rate=False))
    ref = gust_step_response(t, "rom", rom=ar.RomParams(20, False), convected=True)
    assert np.abs(L[:, 0] - ref).max() / (2 * np.pi) < 1e-5, (L[:, 0] - ref) / (2 * np.pi)


# --------------------------------------------------------------------------- Kussner
#: s, exact psi to 3 digits (issue 19's table), and the prototype's samples with the proposed
#: treatment at the defaults (measured): the transit, the trailing-edge crossing, after it
KUSSNER_SAMPLES = {1.0: 0.396, 1.5: 0.454, 2.0: 0.283, 3.0: 0.627, 5.0: 0.729, 10.0: 0.850, 20.0: 0.930}
KUSSNER_EXACT = {1.0: 0.417, 1.5: 0.493, 2.0: 0.551, 3.0: 0.635, 5.0: 0.739, 10.0: 0.856, 20.0: 0.931}


@pytest.fixture(scope="module")
def sharp_edged(section):
    """Samples at every communication point to s = 20 of a unit step of the leading-edge gust at 0."""
    t = DT * np.arange(1, 401)
    return t, simulate(section, t, le=Knots([0.0], [1.0], [0.0]))[:, 0] / (2 * np.pi)


def test_sharp_edged_gust_during_the_transit_is_within_0_05_of_kussner(sharp_edged):
    """Issue 19's target at s = 1 and 1.5 (0.417, 0.493 exact; the held FMU gave 0.137, 0.281):
    measured errors 0.021 and 0.039, the ROM's own (its step response, the test above: the continuous
    conversion's input term lags during the transit; the unreduced continuous model 0.017, 0.027,
    the discrete lattice 0.002, 0.003). Every sample up to s = 1.6 is within 0.05 (measured 0.047 at
    1.6); the deficit then grows as the front nears the trailing edge (0.058, 0.080, 0.137 at 1.7,
    1.8, 1.9: the next test)."""
    t, psi_fmu = sharp_edged
    sel = t <= 1.6 + 1e-9
    for s in (1.0, 1.5):
        i = int(round(s / DT)) - 1
        assert abs(psi_fmu[i] - kussner([s])[0]) < 0.05, (s, psi_fmu[i])
    assert np.abs(psi_fmu[sel] - kussner(t[sel])).max() < 0.05


def test_prototype_samples_and_the_exact_values_are_the_table_of_docs(sharp_edged):
    """The table of docs/gust.md: the samples (3 digits) and the exact psi of issue 19 (3 digits)."""
    t, psi_fmu = sharp_edged
    for s, value in KUSSNER_SAMPLES.items():
        assert abs(psi_fmu[int(round(s / DT)) - 1] - value) < 6e-4, s
        assert abs(kussner([s])[0] - KUSSNER_EXACT[s]) < 6e-4, s


def test_sharp_edged_gust_after_the_transit_is_within_0_02_of_kussner(sharp_edged):
    """s >= 3 (issue 19's 'good' samples; the front has left the chord): measured max 0.0144 (at
    s = 3.7, the tail of the trailing-edge transient), 0.010 at s = 5, 0.006 at s = 10, 0.001 at 20
    (the held FMU gave the same there: the gust's rate has gone)."""
    t, psi_fmu = sharp_edged
    late = t >= 3.0
    e = np.abs(psi_fmu[late] - kussner(t[late]))
    print(f"after the transit: max {e.max():.4f}")
    assert e.max() < 0.02


@pytest.mark.xfail(strict=True, reason="the ROM's own transient as the front leaves the trailing edge")
def test_sharp_edged_gust_at_the_trailing_edge_is_within_0_05_of_kussner(sharp_edged):
    """Issue 19's target at s = 2 (0.551 exact) is not met: the sample is 0.283 (0.139 with the
    segment slope instead of the central rate). As the front crosses the last elements, the
    continuous ROM's response to the downwash rate near the trailing edge is a dip and an overshoot
    of about -0.42 / +0.19 (its step response of the test above: 0.126 at s = 2 without the static
    correction; the unreduced continuous model 0.397, the discrete lattice 0.541): a property of the
    continuous conversion's input term (Eq. 21 converts the free response only), not of the input
    treatment; a front 8 elements wide would bring the sample to 0.515 but leaves the overshoot
    (0.10 after s = 2). docs/gust.md."""
    t, psi_fmu = sharp_edged
    assert abs(psi_fmu[39] - kussner([2.0])[0]) < 0.05


# --------------------------------------------------------------------------- Sears
#: the ROM's own Sears error at the defaults (the time-domain rows in the frequency domain,
#: tests/test_gust_loads.py): the best the samples can do
ROM_SEARS = {0.5: (-0.0236, -2.41), 1.0: (-0.0648, -4.56)}


@pytest.mark.parametrize("host", ["derivatives", "table"])
@pytest.mark.parametrize("k", [0.5, 1.0])
def test_sears_with_input_derivatives_meets_the_targets(section, host, k):
    """Issue 19's targets with a host that gives the gust's slope (FMI input derivatives: the
    derivative at the communication point, or a table's secant): within 3 % and 3 deg at k = 0.5,
    within the ROM's frequency-domain error at k = 1 (issue: 7 % / 5 deg). Measured: k = 0.5
    -2.35 % -2.41 deg (derivatives), -2.37 % -2.41 deg (table); k = 1 -6.47 % -4.56 deg, -6.53 %
    -4.56 deg: the samples are the ROM's response to 0.1 % and 0.01 deg. With the segment's slope in
    the loads instead of the central rate, k = 1 gives -5.46 % / -5.91 %: the coherent sampling error
    of a piecewise-constant rate (every point's sample falls at the same fraction of its segment
    when U h is a multiple of dx), test below."""
    amp, ph = _errors(harmonic_lift(section, k, host), 2 * np.pi * sears_le(k))
    rom_amp, rom_ph = ROM_SEARS[k]
    print(f"Sears k={k} {host}: {100 * amp:+.2f} % {ph:+.2f} deg")
    assert abs(amp - rom_amp) < 2e-3 and abs(ph - rom_ph) < 0.1
    if k <= 0.5:
        assert abs(amp) < 0.03 and abs(ph) < 3.0
    else:
        assert abs(amp) < 0.07 and abs(ph) < 5.0


def test_moment_and_hinge_moment_samples_are_the_rom_s_response(section):
    """c_m (about the elastic axis, here the quarter chord) and c_h (about the default hinge 0.6) of
    the convected sine, host with derivatives, against the same model's frequency response (the
    rows, tests/test_gust_loads.py): measured 0.015 % and 0.007 % at k = 0.5 (lift 0.008 %), bound
    0.2 %; and the quarter-chord moment is small, as Sears' theory has it zero (|c_m/c_l| = 0.016)."""
    from test_gust_loads import rows_transfer

    H = harmonic_loads(section, 0.5, "derivatives")
    R = rows_transfer(section, 0.5, True)
    assert np.abs(H / R - 1)[1:].max() < 2e-3, np.abs(H / R - 1)
    assert abs(H[1] / H[0]) < 0.024


def test_sears_at_another_speed_is_the_rom_s_response():
    """U = 2.5 with the same step h = 0.05 (U h = 2.5 dx, not a multiple of dx; the front width dx/U
    shorter than the step): the samples, host with derivatives, are the ROM's transfer (the rows,
    tests/test_gust_loads.py) to 0.06 % / 0.003 deg at k = 0.5 and 0.28 % / 0.02 deg at k = 1
    (measured); bound 1.5 x."""
    from test_gust_loads import rows_transfer

    s = held_section(U=2.5)
    for k, amp, ph in ((0.5, 6.4e-4, 0.0035), (1.0, 2.84e-3, 0.0224)):
        e = ar.lift_errors(harmonic_lift(s, k, "derivatives"), rows_transfer(s, k, True)[0])
        assert abs(e["amplitude_error"]) < MARGIN * amp and abs(e["phase_error_deg"]) < MARGIN * ph, (k, e)


def test_sears_sampled_slope_instead_of_the_central_rate_is_a_percent_off_at_k_1(section):
    """The design choice of the central rate, measured: with the segment's slope the lift at k = 1
    is 1.0 % above the ROM's (the samples fall 3/4 into each ramp, where the kernel's linear ramp
    has the two segments' mean slope; ramps that keep each segment's slope gave 1.0 % below: the
    error's sign depends on such details, its size is (theta - 1/2) h g''), with the central rate
    0.01 % off."""
    ref = 2 * np.pi * sears_le(1.0)
    slope = _errors(harmonic_lift(section, 1.0, "derivatives", treatment=Treatment(central_rate=False)), ref)
    central = _errors(harmonic_lift(section, 1.0, "derivatives"), ref)
    rom = ROM_SEARS[1.0][0]
    assert 0.005 < abs(slope[0] - rom) < 0.015 and abs(central[0] - rom) < 2e-3


def test_front_width_has_a_negligible_effect_on_sears_with_derivatives(section):
    """With slopes, only the extrapolation's O(h^2 g'') mismatches at the knots are jumps, so the
    front width barely matters: width dx/U against width 0 (jumps as sharp steps, still in the
    central rate's differences) differ by 0.009 % and 0.0017 deg at k = 0.5, 0.030 % and 0.040 deg
    at k = 1 (measured); bound 1.5 x."""
    for k, amp, ph in ((0.5, 0.9e-4, 0.0017), (1.0, 3.0e-4, 0.040)):
        a = harmonic_lift(section, k, "derivatives")
        b = harmonic_lift(section, k, "derivatives", treatment=Treatment(width=0.0))
        e = ar.lift_errors(a, b)
        assert abs(e["amplitude_error"]) < MARGIN * amp and abs(e["phase_error_deg"]) < MARGIN * ph, (k, e)


#: a host without derivatives (the value held over the step), measured with the proposed
#: treatment: k -> (amplitude error, phase error deg) against S_LE, sampling at the step's start
#: (zoh) and at its middle (zoh_mid, issue 19's set-up)
ZOH_SEARS = {
    "zoh": {0.5: (-0.0236, -3.12), 1.0: (-0.0651, -6.01)},
    "zoh_mid": {0.5: (-0.0236, -2.41), 1.0: (-0.0650, -4.56)},
}


@pytest.mark.parametrize("host", ["zoh", "zoh_mid"])
def test_sears_from_a_host_without_derivatives(section, host):
    """A held value is a jump at each step, spread over dx/U as it crosses each element: the point
    signals are then the staircase with ramps, whose mean lags the host's sample by h/2 (zoh:
    0.72 deg at k = 0.5, 1.45 deg at k = 1, beyond the ROM's error) or not at all (zoh_mid, issue
    19's set-up: the ROM's error). Without the ramps (today) the same host gets +9.4 % -18.3 deg and
    +23.7 % -45.8 deg. Values: ZOH_SEARS, measured; bound 0.2 %, 0.1 deg."""
    for k, (amp_m, ph_m) in ZOH_SEARS[host].items():
        amp, ph = _errors(harmonic_lift(section, k, host), 2 * np.pi * sears_le(k))
        print(f"Sears k={k} {host}: {100 * amp:+.2f} % {ph:+.2f} deg")
        assert abs(amp - amp_m) < 2e-3 and abs(ph - ph_m) < 0.1


def test_causal_first_order_hold_is_worse_for_the_convected_gust(section):
    """The alternative for hosts without derivatives, a first-order hold that ramps from the previous
    value over the step, is one step late: it adds 0.72 deg of lag at k = 0.5 and 1.45 deg at k = 1
    (-3.84, -7.45 deg against the ramped staircase's -3.12, -6.01), measured; so the convected gust
    keeps the ramped staircase."""
    ref = 2 * np.pi * sears_le(1.0)
    foh = _errors(harmonic_lift(section, 1.0, "foh"), ref)
    zoh = _errors(harmonic_lift(section, 1.0, "zoh"), ref)
    assert foh[1] < zoh[1] - 1.0 and abs(foh[0] - zoh[0]) < 1e-3


def test_static_correction_acts_on_the_convected_gust_through_the_fmu_treatment(section):
    """Issue 19: the samples were the same to 4 digits with the static correction on and off. With the
    rate rows they differ as the ROM's transfer does (tests/test_gust_loads.py): the complex lift at
    k = 1 by 0.85 % (0.56 % in amplitude, 0.35 deg), measured."""
    off = harmonic_lift(held_section(static=False), 1.0, "derivatives")
    on = harmonic_lift(section, 1.0, "derivatives")
    assert 0.003 < abs(on / off - 1) < 0.02


# --------------------------------------------------------------------------- the uniform gust
def test_uniform_gust_step_samples_the_circulatory_lift(section):
    """A uniform gust is on the whole chord at once: a jump is an impulse, pi dg delta(s) (the
    apparent mass), with no sample value. The samples after it are the ROM's step response (the
    library's modal quadrature ``gust_step_response``, no rows; static correction off as there and
    mu = 1e9 for a section that stays put: equal to 1e-7 of 2 pi, measured 6e-9), which follows
    Wagner's 2 pi phi(s) within 0.025 from s = 1 on (measured 0.023 at s = 1, 0.011 at s = 3); over
    the first 0.75 semichords it carries the impulse the 20 modes spread out (+0.46 at s = 0.05,
    -0.07 at s = 0.75), as the held FMU does today."""
    t = DT * np.arange(1, 121)
    step = Knots([0.0], [1.0], [0.0])
    L = simulate(held_section(static=False, mu=1e9), t, uniform=step)[:, 0]
    assert np.abs(L - gust_step_response(t, "rom")).max() / (2 * np.pi) < 1e-7
    L = simulate(section, t, uniform=step)[:, 0]
    late = t >= 1.0
    assert np.abs(L[late] / (2 * np.pi) - wagner(t[late])).max() < 0.025


#: uniform sine g = sin(k s), against 2 pi C(k) + i pi k, measured (amplitude error, phase deg)
UNIFORM_SINE = {
    "derivatives": {0.5: (-0.0163, -2.19), 1.0: (-0.0104, -4.23)},
    "table": {0.5: (-0.0199, -2.16), 1.0: (-0.0216, -3.79)},
    "zoh": {0.5: (-0.0178, -19.19), 1.0: (-0.1897, -37.40)},
    "foh": {0.5: (-0.0198, -3.59), 1.0: (-0.0215, -6.65)},
}


@pytest.mark.parametrize("host", list(UNIFORM_SINE))
def test_uniform_sine_gust_against_wagner_plus_apparent_mass(section, host):
    """The uniform gust against 2 pi C(k) + i pi k (the ROM's own error: -2.11 % -2.16 deg at k = 0.5,
    -3.18 % -3.39 deg at k = 1). With slopes the apparent-mass load is in every sample; its rate is
    the current segment's slope, which at the sample (the step's end) lags g' by h (derivatives:
    +2.2 % -0.8 deg against the ROM at k = 1) or h/2 (table: +1.0 % -0.4 deg). A held value (zoh)
    has no rate: the apparent mass is missing (-19 % -37 deg at k = 1, the defect). A first-order
    hold that ramps from the previous value over the step restores it one step late (-2.2 % -6.7
    deg at k = 1): the treatment proposed for hosts without derivatives. Values: UNIFORM_SINE,
    measured; bound 0.2 %, 0.1 deg."""
    for k, (amp_m, ph_m) in UNIFORM_SINE[host].items():
        amp, ph = _errors(
            harmonic_lift(section, k, host, convected=False), 2 * np.pi * (theodorsen_C(k) + 0.5j * k)
        )
        print(f"uniform k={k} {host}: {100 * amp:+.2f} % {ph:+.2f} deg")
        assert abs(amp - amp_m) < 2e-3 and abs(ph - ph_m) < 0.1


# --------------------------------------------------------------------------- a discrete gust
GUST_LENGTH = 8.0  # semichords: a 1 - cos gust of 4 chords
S_REF = np.linspace(0.0, 16.0, 161)


def one_minus_cosine(s):
    return np.where((s > 0) & (s < GUST_LENGTH), 0.5 * (1 - np.cos(2 * np.pi * s / GUST_LENGTH)), 0.0)


def one_minus_cosine_rate(s):
    return np.where(
        (s > 0) & (s < GUST_LENGTH), np.pi / GUST_LENGTH * np.sin(2 * np.pi * s / GUST_LENGTH), 0.0
    )


@pytest.fixture(scope="module")
def discrete_gust_references():
    """Duhamel integrals of the exact phi and psi (trapezoid, ds = 0.1, the kernels' right limits at 0:
    phi(0+) = 1/2, psi(0+) = 0; against ds = 0.05 measured 3.6e-4 (uniform) and 1.4e-3 (convected:
    psi's sqrt(s) start) of the peak)."""
    rate = one_minus_cosine_rate(S_REF)
    phi = wagner(S_REF)
    phi[0] = 0.5  # phi(0+): the value the Duhamel integral needs at sigma = s
    uniform = 2 * np.pi * duhamel(phi, S_REF, rate) + np.pi * rate
    convected = 2 * np.pi * duhamel(kussner(S_REF), S_REF, rate)
    return uniform, convected


@pytest.mark.parametrize("convected", [False, True], ids=["uniform", "convected"])
def test_one_minus_cosine_gust_with_derivatives_against_the_exact_response(
    section, discrete_gust_references, convected
):
    """A 1 - cos gust of 4 chords (the certification shape), host with derivatives, sampled every
    0.05: against the Duhamel integral of the exact indicial function (uniform: Wagner plus the
    apparent mass pi g'; convected: Kussner). Measured max error 3.4 % (uniform, at s = 1.6) and
    3.5 % (convected, at s = 3.6) of the exact peak c_l: the ROM's error at the gust's frequencies
    (k = 2 pi / 8 = 0.8: Theodorsen -2.7 %, Sears -4 % in the frequency domain); bound 1.5 x."""
    knots = host_knots(one_minus_cosine, one_minus_cosine_rate, DT, 0.0, 330, "derivatives")
    t = S_REF[1:]
    L = simulate(section, t, **({"le": knots} if convected else {"uniform": knots}))[:, 0]
    ref = discrete_gust_references[1 if convected else 0][1:]
    err = np.abs(L - ref).max() / np.abs(ref).max()
    print(f"1 - cos {'convected' if convected else 'uniform'}: max error {100 * err:.2f} % of the peak")
    assert err < MARGIN * (0.0355 if convected else 0.0344)


# --------------------------------------------------------------------------- the kernel
def test_the_library_s_kernel_is_the_prototype(section):
    """The library's integrator at its defaults (the C kernel: leading-edge value and slope per
    step, its delay line with front width dx/U, the rate rows and the central rate in the loads)
    gives the prototype's samples: the sharp-edged gust to 1e-11 (measured 1.2e-12), a sine from
    rest after 40 tau against the prototype's periodic start to 1e-3 (measured 4e-4 at k = 0.5,
    2.4e-4 at k = 1: the decaying start)."""
    it = ar.PiecewiseIntegrator(section, np.zeros(section.n))
    it.set_leading_edge_gust(1.0, 0.0)
    lift = []
    for _ in range(60):
        it.advance(DT)
        lift.append(it.loads()[0])
    t = DT * np.arange(1, 61)
    proto = simulate(section, t, le=Knots([0.0], [1.0], [0.0]))[:, 0]
    assert np.abs(np.array(lift) - proto).max() < 1e-11
    for w in (0.5, 1.0):
        it = ar.PiecewiseIntegrator(section, np.zeros(section.n))
        n = int(round((40 + 4 * np.pi / w) / DT))
        lift = []
        for j in range(n):
            it.set_leading_edge_gust(math.sin(w * j * DT), w * math.cos(w * j * DT))
            it.advance(DT)
            lift.append(it.loads()[0])
        t = DT * np.arange(1, n + 1)
        sel = t > t[-1] - 2 * np.pi / w
        A = np.column_stack([np.ones(sel.sum()), np.sin(w * t[sel]), np.cos(w * t[sel])])
        c = np.linalg.lstsq(A, np.array(lift)[sel], rcond=None)[0]
        assert abs((c[1] + 1j * c[2]) / harmonic_lift(section, w, "derivatives") - 1) < 1e-3


# --------------------------------------------------------------------------- docs/gust.md
def issue_table(section) -> list[tuple[str, str, str]]:
    """Issue 19's gust table with the prototype's numbers, lift / (2 pi w) and phase: (input, host,
    value). The step is the same from every host (one jump, slope 0)."""
    t = DT * np.arange(1, 401)
    psi = simulate(section, t, le=Knots([0.0], [1.0], [0.0]))[:, 0] / (2 * np.pi)
    rows = [
        (f"sharp-edged gust, s = {s:g}", "any", f"{psi[int(round(s / DT)) - 1]:.3f}") for s in KUSSNER_SAMPLES
    ]
    for k in (0.1, 0.5, 1.0):
        for host in ("derivatives", "zoh_mid", "zoh"):
            H = harmonic_lift(section, k, host) / (2 * np.pi)
            rows.append((f"sine, k = {k:g}", host, f"{abs(H):.3f} ∠ {np.angle(H, deg=True):.1f}°"))
    return rows


def make_figures(out_dir) -> None:
    """The figures of docs/gust.md (``python tests/test_gust_loads_prototype.py docs/figures``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = __import__("pathlib").Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    s = held_section()
    t = np.arange(1, 241) * DX / 4  # 4 samples per element crossing
    step = Knots([0.0], [1.0], [0.0])
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(t, kussner(t), "k", lw=2, label="exact Kussner psi(s)")
    for label, tr in (
        ("held, no front width (today's FMU)", Treatment(width=0.0, central_rate=False)),
        ("front width dx/U, segment slope", Treatment(central_rate=False)),
        ("front width dx/U, central rate (proposed)", Treatment()),
    ):
        ax.plot(t, simulate(s, t, le=step, treatment=tr)[:, 0] / (2 * np.pi), lw=0.9, label=label)
    ax.plot(
        t[3::4],
        gust_step_response(t[3::4], "rom", rom=ar.RomParams(20, True), convected=True) / (2 * np.pi),
        "o",
        ms=2.5,
        mfc="none",
        label="ROM step response (lift_response), one-element front",
    )
    ax.set(
        xlabel="s = U t / b",
        ylabel="c_l / (2 pi)",
        ylim=(-0.3, 1.0),
        title="sharp-edged gust, held section, defaults",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(out / "gust_kussner.png", dpi=110)
    plt.close(fig)

    ks = np.array([0.1, 0.25, 0.5, 0.75, 1.0])
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.8))
    for host, style in (("derivatives", "o-"), ("table", "s--"), ("zoh", "^-"), ("zoh_mid", "v--")):
        e = [_errors(harmonic_lift(s, k, host), 2 * np.pi * sears_le(k)) for k in ks]
        ax[0].plot(ks, [100 * a for a, _ in e], style, ms=4, label=host)
        ax[1].plot(ks, [p for _, p in e], style, ms=4, label=host)
    from test_gust_loads import held_system, rows_transfer

    rom = [ar.lift_errors(rows_transfer(held_system(), k, True)[0], 2 * np.pi * sears_le(k)) for k in ks]
    ax[0].plot(ks, [100 * e["amplitude_error"] for e in rom], "k:", label="ROM (frequency domain)")
    ax[1].plot(ks, [e["phase_error_deg"] for e in rom], "k:", label="ROM (frequency domain)")
    ax[0].set(xlabel="k", ylabel="amplitude error (%)", title="Sears through the proposed treatment")
    ax[1].set(xlabel="k", ylabel="phase error (deg)")
    for a in ax:
        a.grid(alpha=0.3)
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "gust_sears.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    import sys

    make_figures(sys.argv[1] if len(sys.argv) > 1 else "docs/figures")
    for row in issue_table(held_section()):
        print(" | ".join(row))
