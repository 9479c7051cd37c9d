"""Gust loads through the FMU (issue 19, section 1; docs/gust.md): the samples a user gets.

Every test drives the built FMU with fmpy (``FMU2Slave``, or ``simulate_fmu(...,
set_input_derivatives=True)``) as a user would and compares the sampled ``lift`` with references
computed here, independently of the model (tests/test_gust_loads_references.py: C(k) from Hankel
functions, Sears' S_LE, Wagner's phi and Kussner's psi by their own quadrature). Nothing derived from
the model is added to or subtracted from the samples. Where a bound is the ROM's own error, that
error comes from the ROM's frequency-domain transfer (tests/test_gust_loads.py), which no time
stepping enters.

The set-up is issue 19's: a held section (mu = 1e6, U = 1, so s = tau, linear spring and alpha0 = 0 so
that the section stays at rest), communication step 0.05, every other setting at its default (R = 20,
static correction on, the paper's lattice). Hosts:

* with derivatives: ``setReal(gust, g(t_n))`` and ``fmi2SetRealInputDerivatives(gust, 1, g'(t_n))``
  before each ``doStep`` (FMI's meaning: the derivative at the communication point);
* without: ``setReal(gust, g(t_n))`` only (the value at the step's start, or issue 19's mid-step value).

Tolerances: 1.5 x the measured value where a figure is pinned (the project's convention), else the
issue's targets.
"""

from __future__ import annotations

import contextlib
import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmu_instance import Instance
from test_gust_loads import held_system, rows_transfer
from test_gust_loads_references import kussner, sears_le, theodorsen_C, wagner

import airfoil_rom as ar
from airfoil_rom.cosim.session import CoSimSession
from airfoil_rom.cosim.spec import parameter_defaults

pytest.importorskip("fmpy")

DT = 0.05  # issue 19's communication step
MARGIN = 1.5
#: issue 19's held section: s = tau, no motion to speak of, no initial pitch
HELD = {"mu": 1e6, "U": 1.0, "alpha0": 0.0, "alpha_s": 0.0, "eta_k": 0.0}
SETTLE = 40.0  # tau before the fitted period: the start from rest has decayed below 1e-4 by then
_CACHE: dict = {}


def fmu_loads(fmu_dir, md, n, gust, rate=None, convected=True, dt=DT, **start) -> np.ndarray:
    """(n, 3) lift, moment, hinge_moment after each of n steps of dt: ``gust(t_n)`` set before each
    step and, if ``rate`` is given, its derivative ``rate(t_n)``."""
    inst = Instance(fmu_dir, md, name="gust", start_values=dict(HELD, gust_convected=convected, **start))
    gust_vr, out = inst.vr("gust"), inst.vr("lift", "moment", "hinge_moment")
    rows = np.empty((n, 3))
    try:
        for j in range(n):
            t = j * dt
            inst.fmu.setReal(gust_vr, [float(gust(t))])
            if rate is not None:
                inst.fmu.setRealInputDerivatives(gust_vr, [1], [float(rate(t))])
            inst.fmu.doStep(t, dt)
            rows[j] = inst.fmu.getReal(out)
    finally:
        inst.close()
    return rows


def harmonic(L: np.ndarray, w: float, dt: float = DT) -> np.ndarray:
    """Complex amplitude per unit input of the samples L (n, ...) fitted over their last period."""
    t = dt * np.arange(1, len(L) + 1)
    sel = t > t[-1] - 2 * math.pi / w
    A = np.column_stack([np.ones(sel.sum()), np.sin(w * t[sel]), np.cos(w * t[sel])])
    c = np.linalg.lstsq(A, L[sel], rcond=None)[0]
    return c[1] + 1j * c[2]


def sine_response(fmu_dir, md, k: float, host: str, convected: bool = True, **start) -> np.ndarray:
    """Complex (c_l, c_m, c_h) of g = sin(k s) (at the leading edge if convected) through the FMU,
    from rest, the last period after SETTLE fitted; host "derivatives", "zoh" (the value at the
    step's start held) or "zoh_mid" (the value at the step's middle: issue 19's set-up)."""
    key = (k, host, convected, tuple(sorted(start.items())))
    if key not in _CACHE:
        w = k  # U = 1
        n = int(round((SETTLE + 4 * math.pi / w) / DT))
        shift = DT / 2 if host == "zoh_mid" else 0.0
        rate = (lambda t: w * math.cos(w * t)) if host == "derivatives" else None
        L = fmu_loads(fmu_dir, md, n, lambda t: math.sin(w * (t + shift)), rate, convected, **start)
        _CACHE[key] = harmonic(L, w)
    return _CACHE[key]


def errors(H, ref) -> tuple[float, float]:
    e = ar.lift_errors(H, ref)
    return e["amplitude_error"], e["phase_error_deg"]


def rom_sears_error(k: float) -> tuple[float, float]:
    """The ROM's own Sears error: its frequency-domain transfer (the time-domain rows, no stepping)."""
    return errors(rows_transfer(held_system(), k, True)[0], 2 * np.pi * sears_le(k))


@pytest.fixture(scope="module")
def sharp_edged(fmu_dir, md):
    """lift / (2 pi) after each step to s = 20 of a unit step of the leading-edge gust at s = 0
    (set once; a host setting it again at every step, with or without derivative 0, gets the same)."""
    L = fmu_loads(fmu_dir, md, 400, lambda t: 1.0)[:, 0] / (2 * np.pi)
    return DT * np.arange(1, 401), L


# --------------------------------------------------------------------------- Kussner
def test_sharp_edged_gust_during_the_transit_is_within_0_05_of_kussner(sharp_edged, fmu_dir, md):
    """Issue 19's target at s = 1 and 1.5 (exact psi 0.417, 0.493; the FMU gave 0.137, 0.281):
    measured 0.396, 0.454 (errors 0.021, 0.039: the ROM's own response during the transit, its
    step response in the frequency domain, tests/test_gust_loads_prototype.py). A host that gives
    derivative 0 with the value gets the same samples (a step has no slope between its jumps)."""
    t, psi_fmu = sharp_edged
    for s in (1.0, 1.5):
        i = int(round(s / DT)) - 1
        assert abs(psi_fmu[i] - kussner([s])[0]) < 0.05, (s, psi_fmu[i])
    with_rate = fmu_loads(fmu_dir, md, 30, lambda t: 1.0, lambda t: 0.0)[:, 0] / (2 * np.pi)
    assert np.array_equal(with_rate, psi_fmu[:30])


@pytest.mark.xfail(strict=True, reason="the ROM's own transient as the front leaves the trailing edge")
def test_sharp_edged_gust_at_the_trailing_edge_is_within_0_05_of_kussner(sharp_edged):
    """Issue 19's target at s = 2 (0.551 exact) is not met: the sample is 0.283. As the front crosses
    the last elements the continuous ROM's response to the downwash rate there dips and overshoots
    (-0.42 / +0.19): a property of the continuous conversion's input term (Eq. 21 converts the free
    response only), present in the ROM's frequency-domain-exact step response, not of the input
    treatment (docs/gust.md, section 5)."""
    t, psi_fmu = sharp_edged
    assert abs(psi_fmu[39] - kussner([2.0])[0]) < 0.05


def test_sharp_edged_gust_after_the_transit_is_within_0_02_of_kussner(sharp_edged):
    """s = 3 to 20, every sample: measured max 0.0144 (s = 3.7, the tail of the trailing-edge
    transient), 0.010 at s = 5, 0.006 at s = 10, 0.001 at s = 20."""
    t, psi_fmu = sharp_edged
    late = t >= 3.0 - 1e-9
    assert np.abs(psi_fmu[late] - kussner(t[late])).max() < 0.02


# --------------------------------------------------------------------------- Sears
@pytest.mark.parametrize("k", [0.1, 0.5, 1.0])
def test_sears_with_input_derivatives(fmu_dir, md, k):
    """Issue 19's targets: within 3 % and 3 deg of 2 pi S_LE at k <= 0.5, and at k = 1 within the
    ROM's own frequency-domain error (-6.48 %, -4.56 deg; issue: 7 %, 5 deg). Measured -1.71 % -1.04
    deg, -2.32 % -2.41 deg, -6.47 % -4.58 deg: the ROM's error to 0.1 % and 0.05 deg (the input
    treatment's O((k h)^2) and the start's remainder)."""
    amp, ph = errors(sine_response(fmu_dir, md, k, "derivatives")[0], 2 * np.pi * sears_le(k))
    rom_amp, rom_ph = rom_sears_error(k)
    print(f"Sears k={k}: {100 * amp:+.2f} % {ph:+.2f} deg (ROM {100 * rom_amp:+.2f} % {rom_ph:+.2f} deg)")
    assert abs(amp - rom_amp) < 2e-3 and abs(ph - rom_ph) < 0.1
    if k <= 0.5:
        assert abs(amp) < 0.03 and abs(ph) < 3.0
    else:
        assert abs(amp) < 0.07 and abs(ph) < 5.0


#: a host without derivatives, convected gust (docs/gust.md 4.4, measured through the FMU):
#: k -> (amplitude error, phase error deg) against S_LE
ZOH_SEARS = {
    "zoh": {0.5: (-0.0233, -3.13), 1.0: (-0.0649, -6.01)},
    "zoh_mid": {0.5: (-0.0236, -2.41), 1.0: (-0.0650, -4.56)},
}


@pytest.mark.parametrize("host", list(ZOH_SEARS))
def test_sears_from_a_host_without_derivatives(fmu_dir, md, host):
    """Plain setReal of the gust at every step: each change is a jump that crosses each element as a
    ramp one element long, so the points see the host's staircase smoothed; its mean lags the
    values set by h/2. Sampled at the step's start (zoh) that is 0.72 deg at k = 0.5 and 1.45 deg at
    k = 1 beyond the ROM's error; issue 19's mid-step values (zoh_mid) get the ROM's error. The held
    FMU before this work gave +9.5 % -18.1 deg and +23.3 % -45.5 deg (zoh_mid). ZOH_SEARS, measured;
    bound 0.2 %, 0.1 deg."""
    for k, (amp_m, ph_m) in ZOH_SEARS[host].items():
        amp, ph = errors(sine_response(fmu_dir, md, k, host)[0], 2 * np.pi * sears_le(k))
        print(f"Sears k={k} {host}: {100 * amp:+.2f} % {ph:+.2f} deg")
        assert abs(amp - amp_m) < 2e-3 and abs(ph - ph_m) < 0.1


def test_static_correction_acts_on_the_convected_gust(fmu_dir, md):
    """Issue 19: the lift samples were the same to 4 digits with the static correction on and off.
    Through the FMU the complex lift at k = 1 now changes by 0.85 % (measured), as the ROM's
    frequency-domain transfer does (its change, written from the transfers on and off: to 1e-3)."""
    on = sine_response(fmu_dir, md, 1.0, "derivatives")[0]
    off = sine_response(fmu_dir, md, 1.0, "derivatives", static_correction=False)[0]
    on_f = rows_transfer(held_system(static=True), 1.0, True)[0]
    off_f = rows_transfer(held_system(static=False), 1.0, True)[0]
    assert 0.003 < abs(on / off - 1) < 0.02
    assert abs(on / off - on_f / off_f) < 1e-3


def _fixed_fmpy_input():
    """fmpy 0.3.32's ``Input`` gives each group of continuous inputs a derivatives buffer of 9
    values (fmpy/simulation.py, ``derivatives=(value_type * 9)()``), so ``set_input_derivatives=True``
    raises "Can only assign sequence of same size" unless a group has exactly 9 inputs. This context
    resizes the buffers to their group (a test-side workaround of the importer's bug)."""
    from fmpy import simulation

    original = simulation.Input.__init__

    def init(self, *args, **kwargs):
        original(self, *args, **kwargs)
        groups = getattr(self, "continuous", [])
        self.continuous = [g._replace(derivatives=(g.values._type_ * len(g.vrs))()) for g in groups]

    @contextlib.contextmanager
    def patched():
        simulation.Input.__init__ = init
        try:
            yield
        finally:
            simulation.Input.__init__ = original

    return patched()


def test_sears_through_simulate_fmu_with_input_derivatives(fmu_path):
    """fmpy's own driver with ``set_input_derivatives=True`` and a table of the gust every dt/10:
    fmpy sets the value at each communication point and the slope of the table's segment ending
    there (a secant dt/20 behind). Measured at k = 0.5: -2.32 % -2.43 deg against S_LE, the ROM's
    -2.36 % -2.41 deg (within 3 % and 3 deg, issue 19's target)."""
    from fmpy import simulate_fmu

    w = 0.5
    t_end = DT * round((SETTLE + 4 * math.pi / w) / DT)
    tt = np.arange(0.0, t_end + DT, DT / 10)
    signal = np.array(list(zip(tt, np.sin(w * tt), strict=True)), dtype=[("time", float), ("gust", float)])
    start = dict(HELD, gust_convected=True)
    with _fixed_fmpy_input():
        res = simulate_fmu(str(fmu_path), start_time=0.0, stop_time=t_end, output_interval=DT, input=signal,
                           set_input_derivatives=True, start_values=start, output=["lift"])  # fmt: skip
    L = res["lift"][1:]
    amp, ph = errors(harmonic(L, w), 2 * np.pi * sears_le(w))
    print(f"simulate_fmu k=0.5: {100 * amp:+.2f} % {ph:+.2f} deg")
    assert abs(amp) < 0.03 and abs(ph) < 3.0
    rom_amp, rom_ph = rom_sears_error(w)
    assert abs(amp - rom_amp) < 2e-3 and abs(ph - rom_ph) < 0.1


# --------------------------------------------------------------------------- the uniform gust
def wagner_ramp(s: np.ndarray, h: float) -> np.ndarray:
    """Exact c_l / (2 pi) after a uniform gust ramped from 0 to 1 over s in [0, h] (Duhamel of Wagner:
    (1/h) int_{s-h}^{s} phi(u) du for s >= h; the apparent mass pi g' acts during the ramp only)."""
    from scipy.integrate import simpson

    s = np.atleast_1d(s)
    u = s[:, None] + np.linspace(-h, 0.0, 5)[None, :]  # Simpson: O(h^5) error, below 1e-9 for s >= 1
    return simpson(wagner(u.ravel()).reshape(u.shape), x=u, axis=1) / h


def test_uniform_gust_step_from_a_host_with_and_without_derivatives(fmu_dir, md):
    """A uniform unit gust from s = 0. Set with derivative 0 it is a step: its apparent mass is an
    impulse no sample holds, and from s = 1 on the samples follow Wagner's 2 pi phi(s) within 0.025
    (measured 0.023 at s = 1, 0.011 at s = 3: the ROM's error). Set without a derivative the FMU's
    causal first-order hold ramps it over the first step: the samples follow the exact response to
    that ramp (Duhamel of phi, written here): measured 0.0294 at s = 1, within 0.025 from s = 1.5 (the
    ramp's own transient in the 20 modes)."""
    n = 120
    s = DT * np.arange(1, n + 1)
    late = s >= 1.0 - 1e-9
    step = fmu_loads(fmu_dir, md, n, lambda t: 1.0, lambda t: 0.0, convected=False)[:, 0] / (2 * np.pi)
    assert np.abs(step[late] - wagner(s[late])).max() < 0.025
    ramp = fmu_loads(fmu_dir, md, n, lambda t: 1.0, convected=False)[:, 0] / (2 * np.pi)
    e_ramp = np.abs(ramp[late] - wagner_ramp(s[late], DT))
    assert e_ramp.max() < MARGIN * 0.0294 and e_ramp[s[late] >= 1.5].max() < 0.025
    assert np.abs(ramp[late] - step[late]).max() > 1e-3  # the hold is one step late: it shows


#: uniform g = sin(k s) through the FMU against 2 pi C(k) + i pi k (Wagner plus the apparent mass),
#: measured (amplitude error, phase deg), converged in the settling time (SETTLE = 80 and 160 agree
#: to 0.002 %; at 40, the tests', 0.012 %); the ROM's own error is -2.11 % -2.16 deg, -3.18 % -3.39 deg
UNIFORM_SINE = {
    "derivatives": {0.5: (-0.0140, -2.21), 1.0: (-0.0104, -4.23)},
    "zoh": {0.5: (-0.0178, -3.61), 1.0: (-0.0216, -6.65)},
}


@pytest.mark.parametrize("host", list(UNIFORM_SINE))
def test_uniform_sine_gust_against_wagner_plus_apparent_mass(fmu_dir, md, host):
    """With derivatives the apparent mass pi g' is in every sample (its rate the segment's slope,
    h behind at the sample: +2.1 % -0.8 deg against the ROM at k = 1). A host without derivatives
    gets the causal first-order hold: the apparent mass one step late (-2.2 % -6.7 deg at k = 1); a
    held gust (the FMU before this work) missed it: -19 % -37 deg. (The solve_ivp prototype's figures
    at k = 0.5, -1.63 % and -1.98 %, are 0.23 % lower: its two periods from the periodic start.)
    UNIFORM_SINE, measured; bound
    0.2 %, 0.1 deg; and within 3 % (amplitude) and 7 deg (phase) of the exact values at k <= 1."""
    for k, (amp_m, ph_m) in UNIFORM_SINE[host].items():
        H = sine_response(fmu_dir, md, k, host, convected=False)[0]
        amp, ph = errors(H, 2 * np.pi * (theodorsen_C(k) + 0.5j * k))
        print(f"uniform k={k} {host}: {100 * amp:+.2f} % {ph:+.2f} deg")
        assert abs(amp - amp_m) < 2e-3 and abs(ph - ph_m) < 0.1
        assert abs(amp) < 0.03 and abs(ph) < 7.0


# --------------------------------------------------------------------------- the library, the state
def _library(values: dict):
    """The system the FMU builds for ``values`` and its h_max (through the session's own set-up)."""
    session = CoSimSession(values)
    return session.system, session.spec.max_step


@pytest.mark.parametrize("convected", [True, False], ids=["convected", "uniform"])
def test_library_simulate_equals_the_fmu_samples(fmu_dir, md, convected):
    """Consistency (two paths through the same kernel): the FMU driven by a host that gives the
    secant of the next step as the derivative equals ``simulate(..., hold="linear")``; driven without
    derivatives it equals ``simulate(..., hold="causal")``; lift, moment and hinge moment bit for
    bit."""
    values = dict(parameter_defaults(U=1.0), **HELD, gust_convected=convected)
    system, h_max = _library(values)
    w, n = 0.8, 200

    def gust(t):
        return 0.1 * math.sin(w * t)

    def secant(t):  # of the step ahead, its end time computed as simulate does: (j + 1) dt
        return (gust(round(t / DT + 1) * DT) - gust(t)) / DT

    secant = fmu_loads(fmu_dir, md, n, gust, secant, convected)
    held = fmu_loads(fmu_dir, md, n, gust, None, convected)
    for fmu_rows, hold in ((secant, "linear"), (held, "causal")):
        res = ar.simulate(system, np.zeros(system.n), n * DT, DT, h_max=h_max, gust=gust, convected=convected,
                          hold=hold)  # fmt: skip
        loads = res.loads()
        ref = np.column_stack([loads["cl"], loads["cm"], loads["ch"]])[1:]
        assert np.array_equal(fmu_rows, ref), hold


def test_fmu_state_holds_the_input_derivatives(fmu_dir, md):
    """A state taken while derivatives act (a ramp of force_ext, the convected gust's slope) and one
    of a uniform gust under the first-order hold continue bit for bit after serialize/deserialize;
    a derivative given before initialization is in the state of that phase."""

    def run(inst, n):
        out = []
        for _ in range(n):
            inst.fmu.doStep(inst.t, DT)
            inst.t += DT
            out.append(inst.get("lift", "alpha", "force_ext"))
        return np.array(out)

    for convected in (True, False):
        inst = Instance(fmu_dir, md, name="state", start_values=dict(HELD, gust_convected=convected))
        inst.fmu.setRealInputDerivatives(inst.vr("force_ext"), [1], [1e-3])
        inst.set(gust=0.05)
        if convected:
            inst.fmu.setRealInputDerivatives(inst.vr("gust"), [1], [0.2])
        run(inst, 7)
        inst.set(gust=0.02)  # uniform: a first-order hold pending at the state
        blob = inst.fmu.serializeFMUstate(inst.fmu.getFMUstate())
        first = run(inst, 30)
        assert first[-1, 2] == pytest.approx(37 * DT * 1e-3, rel=1e-12)  # read back along its ramp
        inst.fmu.setFMUstate(inst.fmu.deSerializeFMUstate(blob))
        inst.t = 7 * DT
        assert np.array_equal(run(inst, 30), first)
        inst.close()
    pre = Instance(fmu_dir, md, name="pre", start_values=dict(HELD), initialize=False)
    pre.fmu.setRealInputDerivatives(pre.vr("moment_ext"), [1], [2e-3])
    blob = pre.fmu.serializeFMUstate(pre.fmu.getFMUstate())
    assert b'"input_rates":{"moment_ext":0.002}' in blob
    pre.fmu.exitInitializationMode()
    ramped = run(pre, 5)
    pre.close()
    again = Instance(fmu_dir, md, name="again", start_values=dict(HELD), initialize=False)
    again.fmu.setFMUstate(again.fmu.deSerializeFMUstate(blob))
    again.fmu.exitInitializationMode()
    assert np.array_equal(run(again, 5), ramped)
    again.close()


def test_a_derivative_applies_until_the_next_set_of_its_input(fmu_dir, md):
    """The rule of the variable descriptions and docs/gust.md: a derivative given once keeps the
    input linear over the following steps (force_ext read back r t), a set of the value ends it
    (held from then on), and a ramp that would leave the input's range refuses the step
    (fmi2Error naming the input and its range; the run goes on)."""
    inst = Instance(fmu_dir, md, name="rule", start_values=dict(HELD))
    try:
        inst.fmu.setRealInputDerivatives(inst.vr("force_ext"), [1], [1e-3])
        for j in range(10):
            inst.fmu.doStep(j * DT, DT)
        assert inst.get("force_ext")[0] == pytest.approx(10 * DT * 1e-3, rel=1e-12)
        inst.set(force_ext=0.004)
        for j in range(10, 15):
            inst.fmu.doStep(j * DT, DT)
        assert inst.get("force_ext") == [0.004]
        inst.fmu.setRealInputDerivatives(inst.vr("gust"), [1], [1e3])
        with pytest.raises(FMICallException):
            inst.fmu.doStep(15 * DT, DT)
        assert "the derivative 1000 of gust takes it from 0 to 50" in inst.errors()
        assert "outside its valid range [-10, 10]" in inst.errors()
        inst.fmu.setRealInputDerivatives(inst.vr("gust"), [1], [0.0])
        inst.fmu.doStep(15 * DT, DT)
    finally:
        inst.close()


# --------------------------------------------------------------------------- the README's table
def issue_table(fmu_dir, md) -> list[tuple[str, str, str, str]]:
    """Issue 19's table through the FMU: (input, host with derivatives, host without, exact), lift /
    (2 pi w) and its phase (``python -m pytest`` does not run it; see the ``__main__`` block)."""
    t = DT * np.arange(1, 401)
    psi = fmu_loads(fmu_dir, md, 400, lambda t: 1.0)[:, 0] / (2 * np.pi)
    rows = [(f"sharp-edged gust, s = {s:g}", f"{psi[int(round(s / DT)) - 1]:.3f}", "same",
             f"{kussner([s])[0]:.3f}") for s in (1.0, 1.5, 2.0, 3.0, 5.0, 10.0, 20.0)]  # fmt: skip
    assert t.size == psi.size

    def cell(H):
        return f"{abs(H):.3f} ∠ {np.angle(H, deg=True):.1f}°"

    for k in (0.1, 0.5, 1.0):
        ref = sears_le(k)
        der = sine_response(fmu_dir, md, k, "derivatives")[0] / (2 * np.pi)
        zoh = sine_response(fmu_dir, md, k, "zoh")[0] / (2 * np.pi)
        mid = sine_response(fmu_dir, md, k, "zoh_mid")[0] / (2 * np.pi)
        rows.append((f"sine, k = {k:g}", cell(der), f"{cell(zoh)} (mid-step: {cell(mid)})", cell(ref)))
    return rows


if __name__ == "__main__":  # the table of the README and docs/gust.md: python tests/test_gust_fmu.py
    import sys
    import tempfile
    from pathlib import Path

    from fmpy import extract, read_model_description

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    import build_fmu

    with tempfile.TemporaryDirectory() as tmp:
        path = build_fmu.build(Path(tmp), verbose=False)
        for row in issue_table(extract(str(path), str(Path(tmp) / "x")), read_model_description(str(path))):
            print(" | ".join(row))
