"""The native FMU against the pythonfmu FMU through fmpy, over long runs (issue 22: within 1e-9 rad
in alpha and 1e-8 in lift), and against references of its own.

The two FMUs share the stepping kernel but nothing else on the way to it: the native FMU assembles
the coupled system in C from the lattice basis file, decomposes its regions with its own
eigensolver (EISPACK-style, ``fmu_src/native/eigen.c``) and finds U_L by its own root locus; the
pythonfmu FMU does all of that with numpy/LAPACK. The eigenvectors differ in scaling and rounding,
so the runs agree to rounding amplified by cond(V) (measured: 1e-14 to 2e-13 in alpha, to 9e-13 in lift
over tau 0-1000), not bit for bit. The tolerances are the issue's.

Where the motion is sensitive to rounding (a weak forcing that keeps alpha near the freeplay
band: measured differences growing as e^(0.05 tau) from 1e-14 to 3e-5), any two implementations
part (the model notes: "in chaotic windows individual trajectories are not reproducible"); the
forced cases here use forcings that lock the motion (their differences stay at 1e-14).

The kernel-independent reference (the separately written solve_ivp model of
``tests/test_lco_independent.py``) and the input derivatives' references are at the end.
"""

from __future__ import annotations

import math

import native_lib
import numpy as np
import pytest
from fmu_instance import Instance
from scipy.linalg import expm

import airfoil_rom as ar

TOL_ALPHA, TOL_LIFT = 1e-9, 1e-8  # issue 22
DT = 0.05
NAMES = ("alpha", "lift", "h", "hdot", "alphadot", "moment", "Qh", "Qa", "beta", "hinge_moment", "U")

#: name -> (start values, inputs by name as functions of tau set before each step, {step: values set
#: before it}, steps)
CASES = {
    "paper case at 0.3 U_L": (dict(speed_ratio=0.3), {}, {}, 20000),
    "paper case at 0.8 U_L": (dict(speed_ratio=0.8), {}, {}, 20000),
    "a heavier, forward section": (
        dict(mu=20.0, a=-0.3, x_alpha=0.1, r_alpha=0.6, omega_ratio=0.5, speed_ratio=0.6),
        {},
        {},
        20000,
    ),
    "a section with more freeplay and a stiffer cubic": (
        dict(
            mu=50.0,
            a=-0.4,
            x_alpha=0.2,
            r_alpha=0.45,
            omega_ratio=0.3,
            alpha_s=0.01,
            eta_k=10.0,
            speed_ratio=0.5,
        ),
        {},
        {},
        20000,
    ),
    "the flap with a sine command": (
        dict(flap=True, speed_ratio=0.5),
        {"flap_cmd": lambda t: 0.05 * math.sin(0.5 * t)},
        {},
        20000,
    ),
    "the convected gust, a sine at the leading edge": (
        dict(gust_convected=True, speed_ratio=0.5, alpha0=0.0),
        {"gust": lambda t: 0.05 * math.sin(0.3 * t)},
        {},
        8000,
    ),
    "the convected gust, a square wave": (
        dict(gust_convected=True, speed_ratio=0.8),
        {"gust": lambda t: 0.02 if t % 40 < 20 else -0.02},
        {},
        8000,
    ),
    "structural damping": (dict(zeta_h=0.05, zeta_alpha=0.1, speed_ratio=0.9), {}, {}, 20000),
    "speed_ratio changed from 0.3 to 0.8 at tau = 300": (
        dict(speed_ratio=0.3),
        {},
        {6000: dict(speed_ratio=0.8)},
        20000,
    ),
    "U changed from 2 to 4.5 at tau = 200 (speed_ratio 0)": (dict(U=2.0), {}, {4000: dict(U=4.5)}, 16000),
}


@pytest.fixture(scope="module")
def native():
    path = native_lib.native_fmu()
    return native_lib.extracted(path), native_lib.model_description(path)


def run(fmu_dir, md, start, inputs, events, n, names=NAMES, state_at=None):
    """The outputs before and after each of n steps (rows); the instance's errors must be none."""
    inst = Instance(fmu_dir, md, start_values=start)
    vrs = inst.vr(*names)
    out = np.empty((n + 1, len(vrs)))
    out[0] = inst.fmu.getReal(vrs)
    t = 0.0
    for i in range(n):
        if i in events:
            inst.set(**events[i])
        for name, f in inputs.items():
            inst.set(**{name: f(t)})
        inst.fmu.doStep(t, DT)
        t += DT
        out[i + 1] = inst.fmu.getReal(vrs)
    assert inst.errors() == "", inst.errors()
    inst.close()
    return out


@pytest.mark.parametrize("name", list(CASES))
def test_native_fmu_agrees_with_the_pythonfmu_fmu(name, native, fmu_dir, md):
    start, inputs, events, n = CASES[name]
    mine = run(*native, start, inputs, events, n)
    theirs = run(fmu_dir, md, start, inputs, events, n)
    d = np.abs(mine - theirs).max(axis=0)
    assert d[0] <= TOL_ALPHA and d[1] <= TOL_LIFT, dict(zip(NAMES, d, strict=True))
    scale = np.abs(theirs).max(axis=0) + 1.0
    assert np.all(d <= 1e-8 * scale), dict(zip(NAMES, d, strict=True))  # every output, the same bound
    assert np.abs(theirs[n // 2 :, 0]).max() > 1e-3  # the run is not a decay to rest


def _state_round_trip(fmu_dir, md, n=4000):
    """(the run after the state was taken, the same after restoring it, after restoring its
    serialized bytes in another instance), every output."""
    start = dict(speed_ratio=0.8)
    a = Instance(fmu_dir, md, start_values=start)
    vrs = a.vr(*NAMES)
    a.run(DT, n, NAMES)
    state = a.fmu.getFMUstate()
    blob = a.fmu.serializeFMUstate(state)
    first = a.run(DT, n, NAMES)
    a.set(speed_ratio=0.5)  # another path: U changes; the state brings U back
    a.run(DT, 100, NAMES)
    a.fmu.setFMUstate(state)
    a.t = n * DT
    again = a.run(DT, n, NAMES)
    b = Instance(fmu_dir, md, start_values=start)
    b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
    b.t = n * DT
    other = b.run(DT, n, NAMES)
    assert a.errors() == "" and b.errors() == "", (a.errors(), b.errors())
    assert a.fmu.getReal(vrs[-1:]) == first[-1:, -1].tolist()
    a.fmu.freeFMUstate(state)
    a.close()
    b.close()
    return first, again, other


def test_state_round_trip_continues_bit_for_bit_and_as_the_pythonfmu_fmu(native, fmu_dir, md):
    first, again, other = _state_round_trip(*native)
    assert np.array_equal(first, again) and np.array_equal(first, other)
    theirs, _, _ = _state_round_trip(fmu_dir, md)
    d = np.abs(first - theirs).max(axis=0)
    assert d[0] <= TOL_ALPHA and d[1] <= TOL_LIFT, dict(zip(NAMES, d, strict=True))


# -- a reference independent of the kernel ----------------------------------------------------------


def test_lco_extremes_through_the_native_fmu_against_the_independent_solve_ivp_model(native, U_L, alpha0):
    """The LCO at 0.8 U_L through the native FMU (samples every 0.05, their extremes refined on the
    cubic Hermite of alpha and alpha') against the separately written model of
    tests/test_lco_independent.py (its right-hand side assembled there, integrated by DOP853 with
    the crossings restarted): within its 1e-3 deg (the accuracy the project asks of LCO extremes)."""
    from test_lco_independent import TOL_DEG, WINDOW, Reference

    ratio = 0.8
    ref = np.degrees(Reference(ratio * U_L).extremes(alpha0))
    n = int(round(WINDOW[1] / DT))
    out = run(*native, dict(speed_ratio=ratio, alpha0=alpha0), {}, {}, n, names=("alpha", "alphadot"))
    t = DT * np.arange(n + 1)
    s = ar.response_summary(t, 0 * t, out[:, 0], 0 * t, out[:, 1], transient=WINDOW[0])
    got = (s["alpha_min_deg"], s["alpha_max_deg"])
    assert abs(got[0] - ref[0]) <= TOL_DEG and abs(got[1] - ref[1]) <= TOL_DEG, (got, ref)


# -- input derivatives (canInterpolateInputs) --------------------------------------------------------


def test_force_ramp_given_by_its_derivative_is_the_exact_linear_response(native):
    """A ramp force_ext = s tau given as value and derivative (fmi2SetRealInputDerivatives, order 1)
    at each step, or as its derivative alone at each step (the value where the last ramp ended), on
    the linear section (alpha_s = eta_k = 0): the exact response of y' = A y + b s
    tau, from one matrix exponential of the augmented system [[A, b, 0], [0, 0, 1], [0, 0, 0]]
    (the library's assembled A_lin and B_in; the stepping is exact for a linear system with linear
    inputs, so the bound is rounding: 1e-12 of the response). Held instead (a staircase), the
    response lags by half a step: the difference is checked to be far above that bound."""
    U, s, n, dt = 2.0, 0.02, 400, 0.25
    system = ar.aeroelastic_system(U, stiffness=ar.PitchStiffness.linear())
    A, b = system.A_lin, system.B_in[:, 0]
    k = system.n
    M = np.zeros((k + 2, k + 2))
    M[:k, :k], M[:k, k], M[k, k + 1] = A, b, 1.0
    z0 = np.zeros(k + 2)
    z0[k + 1] = s  # the augmented state [y, s tau, s]
    checkpoints = np.arange(0, n + 1, 50)
    ref = np.array([(expm(M * (i * dt)) @ z0)[system.i_alpha] for i in checkpoints])
    fmu_dir, md = native
    outs = []
    for mode in ("value and derivative", "derivative only", "held"):
        inst = Instance(fmu_dir, md, start_values=dict(U=U, alpha_s=0.0, eta_k=0.0, alpha0=0.0))
        vr = inst.vr("force_ext")
        alpha = [inst.get("alpha")[0]]
        for i in range(n):
            if mode != "derivative only":
                inst.set(force_ext=s * i * dt)
            if mode != "held":
                inst.fmu.setRealInputDerivatives(vr, [1], [s])
            inst.fmu.doStep(i * dt, dt)
            alpha.append(inst.get("alpha")[0])
        if mode == "derivative only":  # the value read back is where the ramp is
            assert abs(inst.get("force_ext")[0] - s * n * dt) <= 1e-12
        assert inst.errors() == ""
        inst.close()
        outs.append(np.array(alpha)[checkpoints])
    scale = np.abs(ref).max()
    assert np.abs(outs[0] - ref).max() <= 1e-12 * scale
    assert np.abs(outs[1] - ref).max() <= 1e-12 * scale
    assert np.abs(outs[2] - ref).max() > 1e3 * 1e-12 * scale  # the check can fail: a staircase differs


def test_convected_gust_ramp_through_the_fmu_equals_the_library_on_the_same_kernel(native):
    """Consistency check (the same kernel on both paths; the native FMU's own assembly and
    eigensolver on one): a piecewise-linear leading-edge gust given at each step as its value and
    derivative (fmi2SetRealInputDerivatives, order 1) against the library's integrator with
    set_leading_edge_gust(value, rate) at each step, to 1e-11 of the response (rounding through
    cond(V)). (fmpy 0.3.32's simulate_fmu(set_input_derivatives=True) cannot drive it: its buffer of
    derivatives has 9 entries, the FMU 4 inputs.)"""
    U, dt, n = 1.5, 0.1, 300
    t = dt * np.arange(n + 1)
    g = 0.02 * np.minimum(t, 10.0) / 10.0 - 0.01 * (t > 15.0) * np.minimum(t - 15.0, 5.0) / 5.0
    rate = np.diff(g) / dt
    fmu_dir, md = native
    inst = Instance(fmu_dir, md, start_values=dict(U=U, gust_convected=True, alpha0=0.0))
    vr = inst.vr("gust")
    mine = [inst.get("alpha")[0]]
    for i in range(n):
        inst.set(gust=g[i])
        inst.fmu.setRealInputDerivatives(vr, [1], [rate[i]])
        inst.fmu.doStep(t[i], dt)
        mine.append(inst.get("alpha")[0])
    assert inst.errors() == ""
    inst.close()
    system = ar.aeroelastic_system(U, gust_convected=True)
    integ = ar.integrator.PiecewiseIntegrator(system, system.initial_state(alpha0=0.0))
    alpha = [integ.y[system.i_alpha]]
    for i in range(n):
        integ.set_leading_edge_gust(g[i], rate[i])
        integ.advance(dt)
        alpha.append(integ.y[system.i_alpha])
    alpha = np.array(alpha)
    assert np.abs(alpha).max() > 1e-4  # the gust moves the section
    assert np.abs(np.array(mine) - alpha).max() <= 1e-11 * np.abs(alpha).max()


@pytest.mark.parametrize("convected", [True, False], ids=["convected", "uniform"])
@pytest.mark.parametrize("derivatives", [True, False], ids=["with derivatives", "without"])
def test_gust_loads_agree_with_the_pythonfmu_fmu(native, fmu_dir, md, convected, derivatives):
    """The gust's loads of docs/gust.md (the slope load rows, the front one element wide, the central
    rate, the uniform gust's first-order hold, the rule that a derivative lasts until the next set)
    through both FMUs: a sine gust set at each step with its derivative, or without (the hold), on
    the paper's section at 0.5 U_L; every output within the issue's bounds. A force derivative set
    once keeps acting over the whole run in both."""
    start = dict(gust_convected=convected, speed_ratio=0.5, alpha0=0.0)
    n, w = 3000, 0.6

    def drive(fmu_dir, md):
        inst = Instance(fmu_dir, md, start_values=start)
        vrs, gust = inst.vr(*NAMES), inst.vr("gust")
        inst.fmu.setRealInputDerivatives(inst.vr("force_ext"), [1], [1e-6])
        out = np.empty((n, len(vrs)))
        for i in range(n):
            t = i * DT
            inst.set(gust=0.02 * math.sin(w * t))
            if derivatives:
                inst.fmu.setRealInputDerivatives(gust, [1], [0.02 * w * math.cos(w * t)])
            inst.fmu.doStep(t, DT)
            out[i] = inst.fmu.getReal(vrs)
        assert inst.errors() == "", inst.errors()
        inst.close()
        return out

    mine, theirs = drive(*native), drive(fmu_dir, md)
    d = np.abs(mine - theirs).max(axis=0)
    assert d[0] <= TOL_ALPHA and d[1] <= TOL_LIFT, dict(zip(NAMES, d, strict=True))
    assert np.all(d <= 1e-8 * (np.abs(theirs).max(axis=0) + 1.0)), dict(zip(NAMES, d, strict=True))
    assert np.abs(theirs[:, 1]).max() > 1e-2  # the gust loads the section
