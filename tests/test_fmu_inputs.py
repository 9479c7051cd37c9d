"""The FMU's inputs force_ext, moment_ext and gust: held inputs against the analytic static
solution and against the library's own ``simulate`` with the same inputs.

Static solution (derived here). With the inputs held and the motion at rest, the aerodynamic
states are zero (q' = (U/dx) Lam q, Eq. 38b, with W' = 0; the static correction is proportional
to W') and the bound circulation is the steady lattice's, Gamma_a = K_a^-1 W with the uniform
downwash W = U (alpha + g) (Eq. 33 plus the gust). The lumped-vortex lattice (vortices at 1/4,
collocation at 3/4 points) gives the flat plate's steady lift exactly, sum Gamma_a = 2 pi U
(alpha + g), acting at the quarter chord (checked to 2e-15 in ``test_steady_lattice_is_the_flat
_plate``): l = 2 pi U^2 (alpha + g) and, about an elastic axis at the quarter chord (a = -1/2,
the paper's section), m = 0. The structural equations (Eq. 6, corrected) at rest then read

    (w^2 / r^2) h = -l / (pi mu r^2) + force_ext   ->  h = (r^2 force_ext - 2 U^2 (alpha + g) / mu) / w^2
    f(alpha)      =  m / (pi mu r^2) + moment_ext  ->  f(alpha) = moment_ext,

so a pure moment_ext sets alpha (f(alpha) = moment_ext) and moves h through the lift, while a
pure force_ext moves h only and leaves alpha at zero: swapping the two inputs in the adapter
changes alpha by the whole offset, which every test below detects. The outputs at rest are
c_l = 2 pi (alpha + g), c_m = 0, Qh = -2 U^2 (alpha + g) / (mu r^2), Qa = 0.

Against the library: the existing FMU-vs-library tests (test_fmu.py) find the states bit
identical and the loads equal to 1e-12 relative (the loads take another order of operations);
the same tolerances are used here.
"""

from __future__ import annotations

import math
import platform

import numpy as np
import pytest
from scipy.optimize import brentq

import airfoil_rom as ar

pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmu_instance import OUTPUTS, Instance, reference_outputs  # noqa: E402

pytestmark = pytest.mark.skipif(
    platform.system() != "Linux" or platform.machine() != "x86_64",
    reason="the FMU ships a Linux x86-64 binary with the status front",
)

SEC = ar.SectionParams()  # the paper's section: a = -1/2 (elastic axis at the quarter chord)
LINEAR = {"alpha_s": 0.0, "eta_k": 0.0}


def static_solution(U, force, moment, gust=0.0, alpha_s=0.0, eta_k=0.0) -> dict:
    """The rest state and outputs under held inputs (module docstring), a = -1/2."""
    assert SEC.a == -0.5
    if abs(moment) == 0.0:
        alpha = 0.0  # (any alpha in the freeplay band is at rest; the FMU starts at 0)
    else:
        # f(alpha) = (alpha - alpha_s) + eta_k (alpha - alpha_s)^3 = moment (odd in alpha)
        d = brentq(lambda d: d + eta_k * d**3 - abs(moment), 0.0, abs(moment), xtol=1e-16, rtol=1e-15)
        alpha = math.copysign(d + alpha_s, moment)
    r2, w2, mu = SEC.r_alpha**2, SEC.omega_ratio**2, SEC.mu
    h = (r2 * force - 2.0 * U**2 * (alpha + gust) / mu) / w2
    return {
        "h": h,
        "alpha": alpha,
        "hdot": 0.0,
        "alphadot": 0.0,
        "lift": 2.0 * np.pi * (alpha + gust),
        "moment": 0.0,
        "Qh": -2.0 * U**2 * (alpha + gust) / (mu * r2),
        "Qa": 0.0,
    }


def test_steady_lattice_is_the_flat_plate():
    """sum K_a^-1 1 = 2 pi and zero moment about the quarter chord, kernel written here (Eq. 11)."""
    lat = ar.LatticeParams()
    M, dx = lat.n_chord, lat.dx
    xi = -1.0 + dx * (np.arange(M) + 0.25)
    xc = -1.0 + dx * (np.arange(M) + 0.75)
    Ga = np.linalg.solve(1.0 / (2.0 * np.pi * (xc[:, None] - xi[None, :])), np.ones(M))
    assert abs(Ga.sum() - 2.0 * np.pi) <= 1e-13
    assert abs(np.sum((xi + 0.5) * Ga)) <= 1e-13


@pytest.mark.parametrize(
    "stiffness, force, moment",
    [
        (LINEAR, 0.004, 0.0),
        (LINEAR, 0.0, -0.003),
        (LINEAR, -0.002, 0.005),
        ({}, 0.003, 0.02),  # paper's freeplay + cubic spring, alpha beyond the band
        ({}, -0.001, -0.015),
    ],
)
def test_rest_state_under_held_inputs_stays_at_the_static_solution(fmu_dir, md, stiffness, force, moment):
    """Started at the static solution with the inputs held, the FMU stays there: every output to
    1e-10 of the offsets' scale over tau = 100 (the integrator is exact for the linear part to
    rounding; measured deviation <= 2.1e-14 of the scale)."""
    U = float(md_start(md, "U"))
    p = dict(LINEAR) if stiffness else {"alpha_s": float(md_start(md, "alpha_s")), "eta_k": 3.0}
    ref = static_solution(U, force, moment, **p)
    inst = Instance(fmu_dir, md, start_values={**p, "h0": ref["h"], "alpha0": ref["alpha"]})
    try:
        inst.set(force_ext=force, moment_ext=moment)
        out = inst.run(0.5, 200)
    finally:
        inst.close()
    scale = max(abs(ref["h"]), abs(ref["alpha"]), abs(ref["lift"]), abs(ref["Qh"]))
    for j, name in enumerate(OUTPUTS):
        err = np.abs(out[:, j] - ref[name]).max()
        assert err <= 1e-10 * scale, (name, err, ref[name])


@pytest.mark.parametrize(
    "force, moment, gust",
    [(0.004, 0.0, 0.0), (0.0, -0.003, 0.0), (0.0, 0.0, 0.002), (-0.002, 0.005, -0.003)],
)
def test_held_inputs_from_rest_settle_to_the_static_solution(fmu_dir, md, force, moment, gust):
    """Linear spring, from rest: after tau = 1500 the outputs are the static solution. The slowest
    mode decays as exp(-0.01541 tau) (the least damped eigenvalue at 0.3 U_L, measured), i.e. by
    1e-10 over the run; bound 1e-8 of the offsets' scale for the transient's initial size
    (measured: <= 8.7e-11)."""
    U = float(md_start(md, "U"))
    ref = static_solution(U, force, moment, gust)
    inst = Instance(fmu_dir, md, start_values={**LINEAR, "alpha0": 0.0})
    try:
        inst.set(force_ext=force, moment_ext=moment, gust=gust)
        out = inst.run(0.5, 3000)
    finally:
        inst.close()
    scale = max(abs(ref["h"]), abs(ref["alpha"]), abs(ref["lift"]), abs(ref["Qh"]))
    for j, name in enumerate(OUTPUTS):
        assert abs(out[-1, j] - ref[name]) <= 1e-8 * scale, (name, out[-1, j], ref[name])


def md_start(md, name):
    return next(v.start for v in md.modelVariables if v.name == name)


def library_run(md, t_end, dt, force, moment, gust):
    """``airfoil_rom.simulate`` of the FMU's default case (paper section, LCO start) with the inputs
    set as an FMU host without derivatives sets them: held, the uniform gust by the FMU's causal
    first-order hold (``hold="causal"``: its step is a ramp over the first step, docs/gust.md 4.3)."""
    U = float(md_start(md, "U"))
    system = ar.aeroelastic_system(U)
    y0 = system.initial_state(alpha0=float(md_start(md, "alpha0")))
    res = ar.simulate(system, y0, t_end, dt, force_ext=force, moment_ext=moment, gust=gust, hold="causal")
    return reference_outputs(res)


@pytest.mark.parametrize(
    "force, moment, gust",
    [
        (0.004, 0.0, 0.0),
        (-0.0025, 0.0, 0.0),
        (0.0, 0.003, 0.0),
        (0.0, -0.0045, 0.0),
        (0.0, 0.0, 0.002),
        (0.0, 0.0, -0.0035),
        (-0.002, 0.005, -0.003),
    ],
)
def test_held_inputs_equal_the_library(fmu_dir, md, force, moment, gust):
    """The paper's non-linear case from alpha(0) = 3 deg with held inputs, tau = 0-100 at step 0.05:
    states bit identical to ``simulate`` with the same inputs, loads to 1e-12 relative (as the
    input-free comparison of test_fmu.py; measured: states identical, loads <= 1e-14). Row 0 is
    the state before any input acts (simulate's convention); the FMU's outputs at tau = 0 already
    include the gust's feed-through, so the comparison starts at the first step."""
    dt, n = 0.05, 2000
    inst = Instance(fmu_dir, md)
    try:
        inst.set(force_ext=force, moment_ext=moment, gust=gust)
        got = inst.run(dt, n)
    finally:
        inst.close()
    ref = library_run(md, n * dt, dt, force, moment, gust)
    for j, name in enumerate(OUTPUTS[:4]):
        assert np.array_equal(got[1:, j], ref[name][1:]), name
    for j, name in enumerate(OUTPUTS[4:], start=4):
        np.testing.assert_allclose(got[1:, j], ref[name][1:], rtol=1e-12, atol=1e-15, err_msg=name)
    # the inputs matter: the response differs from the input-free one by far more than rounding
    free = library_run(md, n * dt, dt, 0.0, 0.0, 0.0)
    assert np.abs(got[1:, 1] - free["alpha"][1:]).max() > 1e-4


@pytest.mark.parametrize(
    "name, good, bad", [("force_ext", 0.002, 2e3), ("moment_ext", -0.001, -1.5e3), ("gust", 0.003, 20.0)]
)
def test_rejected_input_keeps_the_acting_value_and_reports_it(fmu_dir, md, name, good, bad):
    """An input outside its bound (|force_ext|, |moment_ext| <= 1e3, |gust| <= 10) set in step mode
    is fmi2Error naming the input and its range; the value that acts stays the previous one, and
    fmi2GetReal reports that value (as for a non-finite input, docs/reliability.md), not the
    rejected one: the run equals ``simulate`` with the previous input held."""
    dt, n = 0.05, 200
    inst = Instance(fmu_dir, md)
    try:
        inst.set(**{name: good})
        first = inst.run(dt, n // 2)
        with pytest.raises(FMICallException):
            inst.set(**{name: bad})
        assert f"{name} = {bad:g} is outside its valid range" in inst.errors()
        reported = inst.get(name)
        rest = inst.run(dt, n // 2)
    finally:
        inst.close()
    kw = {
        "force": 0.0,
        "moment": 0.0,
        "gust": 0.0,
        {"force_ext": "force", "moment_ext": "moment"}.get(name, name): good,
    }
    ref = library_run(md, n * dt, dt, **kw)
    got = np.vstack([first, rest[1:]])
    assert np.array_equal(got[1:, 1], ref["alpha"][1:])  # the previous value acts
    assert reported == [good], reported  # and is the one reported
