"""The flap in the FMUs: the airfoil FMU with flap = true against the library (bit for bit), its state
with the flap, flap_cmd without the flap, the model description, and the PitchController's flap
output closing the loop exactly like the library's law."""

import math
import platform

import numpy as np
import pytest

import airfoil_rom as ar
from airfoil_rom.control import PDGains
from airfoil_rom.cosim.session import CoSimSession
from airfoil_rom.cosim.spec import parameter_defaults
from airfoil_rom.parameters import FlapParams

fmpy = pytest.importorskip("fmpy")
from fmu_instance import FMI_ERROR, OUTPUTS, Instance  # noqa: E402

pytestmark = pytest.mark.skipif(
    platform.system() != "Linux" or platform.machine() != "x86_64",
    reason="the FMU ships a Linux x86-64 binary with the status front",
)

FLAP_OUTPUTS = (*OUTPUTS, "beta", "hinge_moment")
DT = 0.05
#: flap command schedule: a step at tau = 0, another at step 150
STEPS = ((0, 0.02), (150, -0.01))


def _command(k: int) -> float:
    return [c for k0, c in STEPS if k >= k0][-1]


def _session(U, **changes) -> CoSimSession:
    values = parameter_defaults(U=U)
    values.update(changes)
    return CoSimSession(values)


def _run_fmu(inst: Instance, n: int) -> np.ndarray:
    vrs = inst.vr(*FLAP_OUTPUTS)
    out = np.empty((n + 1, len(vrs)))
    out[0] = inst.fmu.getReal(vrs)
    for k in range(n):
        inst.set(flap_cmd=_command(k))
        inst.fmu.doStep(inst.t, DT)
        inst.t += DT
        out[k + 1] = inst.fmu.getReal(vrs)
    return out


def test_flap_variables_are_described_and_appended(md):
    v = {x.name: x for x in md.modelVariables}
    assert (
        v["flap"].type == "Boolean"
        and v["flap"].variability == "fixed"
        and v["flap"].start in ("false", False)
    )
    for name, start in (("flap_hinge", 0.6), ("flap_omega", 20.0), ("flap_zeta", 0.7)):
        assert v[name].causality == "parameter" and float(v[name].start) == start, name
    assert float(v["flap_omega"].max) == 1e4 and "bypass" in v["flap_omega"].description
    assert "impulse in the downwash" in v["flap_omega"].description
    assert v["flap_cmd"].causality == "input" and v["flap_cmd"].unit == "rad"
    assert v["beta"].causality == "output" and v["beta"].unit == "rad"
    assert v["hinge_moment"].causality == "output" and "c_h" in v["hinge_moment"].description
    vr = sorted(v.values(), key=lambda x: x.valueReference)
    assert [x.name for x in vr[-8:-1]] == ["flap", "flap_hinge", "flap_omega", "flap_zeta", "flap_cmd"] + [
        "beta",
        "hinge_moment",
    ]


def test_fmu_with_the_flap_equals_the_library_bit_for_bit(fmu_dir, md, U_L):
    """flap = true, the non-linear case at 0.5 U_L, flap_cmd stepped twice: every output equals the
    library's co-simulation session bit for bit (the same code), and the structural outputs and beta
    equal ar.simulate with the same zero-order-hold command bit for bit too."""
    n, U = 300, 0.5 * U_L
    inst = Instance(fmu_dir, md, name="flap", start_values={"flap": True, "U": U})
    got = _run_fmu(inst, n)
    assert inst.errors() == ""
    inst.close()
    sess = _session(U, flap=True)
    ref = np.empty_like(got)
    ref[0] = sess.output_values()
    for k in range(n):
        sess.set_inputs(0.0, 0.0, 0.0, _command(k))
        sess.advance(DT)
        ref[k + 1] = sess.output_values()
    assert np.array_equal(got, ref)
    s = ar.aeroelastic_system(U, flap=FlapParams())
    res = ar.simulate(
        s,
        s.initial_state(alpha0=math.radians(3.0)),
        n * DT,
        DT,
        inputs=lambda t: (0, 0, 0, _command(round(t / DT))),
    )
    for j, y in enumerate((res.h, res.alpha, res.hdot, res.alphadot)):
        assert np.array_equal(got[:, j], y), FLAP_OUTPUTS[j]
    assert np.array_equal(got[:, FLAP_OUTPUTS.index("beta")], res.beta)
    assert np.abs(res.beta).max() > 0.015  # the flap did move
    L = res.loads()
    for name, key in (("lift", "cl"), ("moment", "cm"), ("hinge_moment", "ch")):
        # evaluated in eigen-coordinates vs from (y, y'): rounding apart, measured up to 6e-14 of the
        # largest value (near the zero crossings of c_m, c_h); 1e-12 of it allowed
        j = FLAP_OUTPUTS.index(name)
        np.testing.assert_allclose(got[:, j], L[key], rtol=1e-11, atol=1e-12 * np.abs(L[key]).max())


def test_fmu_state_with_the_flap_round_trips_bit_for_bit(fmu_dir, md, U_L):
    """getFMUstate / serialize / a fresh instance: the flap states and the held flap_cmd continue exactly."""
    inst = Instance(fmu_dir, md, name="flap-state", start_values={"flap": True, "U": 0.5 * U_L})
    inst.set(flap_cmd=0.03)
    inst.run(DT, 40, names=FLAP_OUTPUTS)
    state = inst.fmu.getFMUstate()
    blob = inst.fmu.serializeFMUstate(state)
    t_snap = inst.t
    first = inst.run(DT, 100, names=FLAP_OUTPUTS)  # the flap still moving towards 0.03
    inst.set(flap_cmd=-0.05)
    inst.run(DT, 20)
    inst.fmu.setFMUstate(state)
    inst.t = t_snap
    assert inst.get("flap_cmd") == [0.03]
    assert np.array_equal(inst.run(DT, 100, names=FLAP_OUTPUTS), first)
    fresh = Instance(fmu_dir, md, name="flap-fresh", initialize=False)
    fresh.fmu.setFMUstate(fresh.fmu.deSerializeFMUstate(blob))
    fresh.t = t_snap
    assert np.array_equal(fresh.run(DT, 100, names=FLAP_OUTPUTS), first)
    assert abs(first[-1, FLAP_OUTPUTS.index("beta")] - 0.03) < 1e-3
    fresh.close()
    inst.close()


def test_flap_cmd_without_the_flap_is_an_error_naming_flap(fmu_dir, md):
    """flap = false (the default): a non-zero flap_cmd is refused (fmi2Error), 0 acts and reads back,
    the run goes on; beta stays 0 and hinge_moment is the moment about the default hinge."""
    inst = Instance(fmu_dir, md, name="no-flap")
    assert inst.raw("fmi2SetReal", *_real_args(inst, "flap_cmd", 0.1)) == FMI_ERROR
    assert "flap_cmd = 0.1 needs the flap: set the parameter flap = true" in inst.errors()
    assert inst.get("flap_cmd") == [0.0]
    out = inst.run(DT, 20, names=("beta", "hinge_moment", "alpha"))
    assert np.all(out[:, 0] == 0.0) and np.all(out[1:, 1] != 0.0)
    inst.close()


def _real_args(inst, name, value):
    import ctypes

    vr = (ctypes.c_uint * 1)(inst.vars[name].valueReference)
    return vr, 1, (ctypes.c_double * 1)(value)


@pytest.fixture(scope="module")
def controller_dir(controller_fmu_path, tmp_path_factory):
    from fmpy import extract

    return extract(str(controller_fmu_path), str(tmp_path_factory.mktemp("ctl_flap")))


def test_controller_flap_output_closes_the_loop_exactly_like_the_library(fmu_dir, md, controller_dir, U_L):
    """Airfoil (flap = true) and PitchController with flap gains, Gauss-Seidel at dt = 0.05 and 1.1 U_L
    (open-loop unstable): the loop through both FMUs equals the same loop on the library's session
    and PDGains bit for bit, and the flap feedback holds the motion (linear spring)."""
    from fmpy import read_model_description

    gains = PDGains(k_alpha=0.0, k_alphadot=0.0, f_alpha=-2.0, f_alphadot=-1.0)
    cmd = read_model_description(controller_dir)
    ctl = Instance(controller_dir, cmd, name="ctl", initialize=False)
    names = ("k_h", "k_alpha", "k_hdot", "k_alphadot", "limit", "f_h", "f_alpha", "f_hdot", "f_alphadot")
    ctl.set(**{k: getattr(gains, k) for k in (*names, "flap_limit")})
    ctl.fmu.exitInitializationMode()
    lin = {"alpha_s": 0.0, "eta_k": 0.0, "alpha0": 1e-3, "U": 1.1 * U_L}
    plant = Instance(fmu_dir, md, name="plant-flap", start_values={"flap": True, **lin})
    sess = _session(**lin, flap=True)
    meas_names = ("h", "alpha", "hdot", "alphadot")
    n = 400
    got, ref = np.empty((n, 2)), np.empty((n, 2))
    for k in range(n):
        meas = plant.get(*meas_names)
        ctl.set(**dict(zip(meas_names, meas, strict=True)))
        m, b = ctl.get("moment_ext", "flap_cmd")
        plant.set(moment_ext=m, flap_cmd=b)
        plant.fmu.doStep(plant.t, DT)
        ctl.fmu.doStep(plant.t, DT)
        plant.t += DT
        got[k] = plant.get("alpha", "beta")
        o = sess.outputs()
        y = (o["h"], o["alpha"], o["hdot"], o["alphadot"])
        sess.set_inputs(gains.moment(*y), 0.0, 0.0, gains.flap(*y))
        sess.advance(DT)
        o = sess.outputs()
        ref[k] = o["alpha"], o["beta"]
    assert plant.errors() == "" and ctl.errors() == ""
    plant.close()
    ctl.close()
    assert np.array_equal(got, ref)
    assert np.abs(got[:, 1]).max() > 1e-4  # the flap is driven


@pytest.mark.slow  # a minute or more on 2 cores: make test-slow, .ci/run
def test_flap_control_scenario_runs_small_and_its_verdicts_hold(
    fmu_path, controller_fmu_path, tmp_path, monkeypatch
):
    """scenarios.flap_control in its tiny mode, headless: flap feedback suppresses flutter at 1.1 U_L,
    the co-simulated closed-loop flutter speed is the sampled-data root locus's (the co-simulation is
    that sampled loop; the growth-rate fit and the linear interpolation between speeds 3 % apart put
    it within 1e-4, measured; 0.5 % allowed), and the LCO law removes the LCO at 0.5 U_L."""
    from scenarios import flap_control

    monkeypatch.setenv("AIRFOIL_FMU", str(fmu_path))
    monkeypatch.setenv("AIRFOIL_CONTROLLER_FMU", str(controller_fmu_path))
    monkeypatch.setenv("AIRFOIL_FMU_LOG", str(tmp_path / "fmu.log"))
    r = flap_control.run(tmp_path / "out", mode="tiny")
    a = r["at_1.1_U_L"]
    assert a["closed_loop_growth_rate"] < 0 < a["open_loop_growth_rate"]
    assert abs(r["cosim_vs_sampled_root_locus"]) < 0.005
    assert r["U_F_closed_loop_cosim"] > 1.4 * r["U_L_open_loop"]
    assert r["lco_0.5"]["lco_law"]["reduction"] > 0.99
    assert r["lco_0.5"]["open_loop"]["alpha_amplitude_deg"] > 0.5  # there is an LCO to suppress
    lines = flap_control.report_lines(r)
    assert any("suppressed" in x for x in lines) and not any("DISAGREES" in x for x in lines)
    assert (tmp_path / "out" / "flap_control.json").exists() and (
        tmp_path / "out" / "flap_lco_lco_law.csv"
    ).exists()
