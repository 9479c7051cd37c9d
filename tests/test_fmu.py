"""The AeroelasticAirfoil FMU (FMI 2.0 co-simulation, pythonfmu slave + native status front).

The FMU is built once per session (``build_fmu.build``) into a temporary folder.
Here through fmpy's ``simulate_fmu`` and its low-level ``FMU2Slave``
(tests/fmu_instance.py): the build and model description, equality with the library's
own integration (``airfoil_rom.simulate``) of the same case, FMU states, parameter
errors and the run's behaviour. The other importers (the ``fmpy simulate`` command
line, libcosimpy, a C host, the host process's exit) are in tests/test_fmu_importers.py.
"""

from __future__ import annotations

import json
import math
import platform
import sys
import time
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest

import airfoil_rom as ar

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


fmpy = pytest.importorskip("fmpy")
from fmpy import simulate_fmu  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402

pytestmark = pytest.mark.skipif(
    platform.system() != "Linux" or platform.machine() != "x86_64",
    reason="the FMU ships a Linux x86-64 binary with the status front",
)

PARAMETERS = (
    "mu",
    "a",
    "x_alpha",
    "r_alpha",
    "omega_ratio",
    "alpha_s",
    "eta_k",
    "U",
    "n_modes",
    "static_correction",
    "n_chord",
    "n_wake",
    "relaxation",
    "h0",
    "alpha0",
    "hdot0",
    "alphadot0",
    "max_step",
)
from fmu_instance import (  # noqa: E402
    FMI_DISCARD,
    FMI_ERROR,
    OUTPUTS,
    Instance,
    pitch_extremes,
    reference,
    reference_outputs,
)

#: outputs added after the first ones (the flap angle and the hinge moment)
LATER_OUTPUTS = ("beta", "hinge_moment")

# -- build and model description ----------------------------------------------------


def test_build_validates_and_describes_every_variable(fmu_path, md, U_L):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu_path)) == []
    assert md.modelName == "AeroelasticAirfoil" and md.fmiVersion == "2.0"
    assert "tau = omega_alpha t" in md.description
    cs = md.coSimulation
    assert cs.modelIdentifier == "AeroelasticAirfoil"
    assert cs.canHandleVariableCommunicationStepSize
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate

    v = {x.name: x for x in md.modelVariables}
    new = {"speed_ratio", "U_L"}  # U/U_L and the linear flutter speed
    new |= {
        "zeta_h",
        "zeta_alpha",
        "flap",
        "flap_hinge",
        "flap_omega",
        "flap_zeta",
        "flap_cmd",
        "gust_convected",
    }  # added later
    new |= set(LATER_OUTPUTS)
    assert set(v) == set(PARAMETERS) | {"force_ext", "moment_ext", "gust"} | set(OUTPUTS) | new
    for x in md.modelVariables:
        assert x.description, x.name
        if x.type == "Real":
            assert x.unit, x.name
    for name in ("alpha_s", "alpha0", "alphadot0", "alpha", "alphadot"):
        assert v[name].unit == "rad" and v[name].displayUnit == "deg", name
    assert v["eta_k"].unit == "1/rad2"
    units = {u.name: u for u in md.unitDefinitions}
    assert set(units) == {"1", "rad", "1/rad2"}
    deg = units["rad"].displayUnits[0]
    assert deg.name == "deg" and deg.factor == pytest.approx(180 / math.pi, rel=1e-15)

    for name in PARAMETERS:
        assert v[name].causality == "parameter"
        assert v[name].variability == ("tunable" if name == "U" else "fixed")
    assert v["n_modes"].type == v["n_chord"].type == v["n_wake"].type == "Integer"
    assert v["static_correction"].type == "Boolean"
    for name in ("force_ext", "moment_ext", "gust"):
        assert v[name].causality == "input" and float(v[name].start) == 0.0
    # defaults: the paper's case; U the stated 1.886, which is 0.3 U_L to its 4 digits (the
    # rounding: at most 5e-4 relative, here 1.2e-4)
    import build_facts

    assert float(v["U"].start) == build_facts.DEFAULT_U == 1.886
    assert float(v["U"].start) == pytest.approx(0.3 * U_L, rel=5e-4)
    # every parameter whose range is an interval has it as min/max (open bounds as their closure)
    for name, lo, hi in (("a", -1, 1), ("x_alpha", -1, 1), ("relaxation", 0, 1), ("flap_hinge", -1, 1)):
        assert (float(v[name].min), float(v[name].max)) == (lo, hi), name
    assert float(v["alpha0"].start) == pytest.approx(math.radians(3.0), rel=1e-15)
    assert float(v["alpha_s"].start) == pytest.approx(math.radians(0.5), rel=1e-15)
    assert float(v["eta_k"].start) == 3.0 and float(v["mu"].start) == 100.0
    assert float(v["max_step"].start) == ar.DEFAULT_STEP

    # ModelStructure: outputs; the loads feed through the inputs, h and alpha do not, and the
    # rates through the gust (its step changes them at once: y = y_hat + T_g gust)
    outs = {u.variable.name: u for u in md.outputs}
    assert list(outs) == [*OUTPUTS, *LATER_OUTPUTS]
    inputs = {v["force_ext"], v["moment_ext"], v["gust"], v["flap_cmd"]}
    for name in ("h", "alpha", "beta"):
        assert outs[name].dependencies == []
    for name in ("hdot", "alphadot"):
        assert outs[name].dependencies == [v["gust"]]
    for name in ("lift", "moment", "Qh", "Qa", "hinge_moment"):
        assert set(outs[name].dependencies) == inputs
    initial = {u.variable.name: u for u in md.initialUnknowns}
    assert list(initial) == [*OUTPUTS, "U_L", *LATER_OUTPUTS]  # U_L: a calculated parameter
    assert [d.name for d in initial["alpha"].dependencies] == ["alpha0"]
    assert v["max_step"] not in initial["lift"].dependencies
    assert v["U"] in initial["lift"].dependencies
    assert {d.name for d in initial["U_L"].dependencies} >= {"zeta_h", "zeta_alpha", "mu", "n_modes"}

    with zipfile.ZipFile(fmu_path) as z:
        names = set(z.namelist())
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
        info = json.loads(z.read("resources/airfoil_fmu_data/build.json"))
    # schema order: CoSimulation, UnitDefinitions, LogCategories, DefaultExperiment, ...
    assert [c.tag for c in root][:2] == ["CoSimulation", "UnitDefinitions"]
    assert "resources/airfoil_rom/cosim/session.py" in names
    assert "documentation/index.html" in names
    categories = {c.get("name") for c in root.iter("Category")}
    assert categories >= {"logStatusWarning", "logStatusError", "logInfo", "logAll"}
    assert f"resources/airfoil_fmu_data/{info['basis_file']}" in names
    assert "binaries/linux64/AeroelasticAirfoil.so" in names
    assert "binaries/linux64/AeroelasticAirfoil_pythonfmu.so" in names
    assert info["status_front"] is True
    assert info["U_flutter"] == pytest.approx(U_L, rel=1e-12)


def test_the_guid_is_the_model_descriptions_digest_and_a_rebuild_keeps_it(fmu_path, md, tmp_path):
    """The GUID changes when, and only when, the model description does: a second build gives the
    same GUID (pythonfmu's was random at every build), and it is the SHA-256-based UUID of the
    model description without its GUID and date (build_facts.stable_guid), so any change of the
    model description changes it."""
    from fmpy import read_model_description

    import build_facts
    import build_fmu

    again = read_model_description(str(build_fmu.build(tmp_path, verbose=False)))
    assert again.guid == md.guid
    with zipfile.ZipFile(fmu_path) as z:
        xml = z.read("modelDescription.xml")
    assert build_facts.stable_guid(xml)[1] == md.guid
    changed = xml.replace(b'modelName="AeroelasticAirfoil"', b'modelName="AeroelasticAirfoil2"', 1)
    assert build_facts.stable_guid(changed)[1] != md.guid


# -- equality with the library -------------------------------------------------------


def test_linear_case_equals_library(fmu_dir, md, start):
    """alpha_s = eta_k = 0 through simulate_fmu: every output to 1e-8 relative."""
    t_end, dt = 200.0, 0.05
    lin = {"alpha_s": 0.0, "eta_k": 0.0}
    r = simulate_fmu(
        str(fmu_dir),
        model_description=md,
        stop_time=t_end,
        output_interval=dt,
        start_values=lin,
        output=list(OUTPUTS),
    )
    ref = reference_outputs(reference(start, t_end, dt, **lin))
    assert np.allclose(r["time"], np.arange(len(r)) * dt, rtol=0, atol=1e-9)
    for name in OUTPUTS:
        err = np.abs(r[name] - ref[name]).max() / np.abs(ref[name]).max()
        assert err < 1e-8, (name, err)


def test_lco_equals_library(fmu_dir, md, start, U_L):
    """The paper's LCO at U/U_L = 0.3 (the default U, 1.886, is 0.3 U_L to 4 digits) through
    simulate_fmu: pitch extremes to 1e-4 deg of the library's run at the same U."""
    t_end, dt = 1000.0, 0.05
    assert start["U"] == pytest.approx(0.3 * U_L, rel=5e-4)
    r = simulate_fmu(
        str(fmu_dir), model_description=md, stop_time=t_end, output_interval=dt, output=["alpha", "alphadot"]
    )
    res = reference(start, t_end, dt)
    fmu_ext = pitch_extremes(r["time"], r["alpha"], r["alphadot"])
    lib_ext = pitch_extremes(res.t, res.alpha, res.alphadot)
    assert np.abs(fmu_ext - lib_ext).max() < 1e-4, (fmu_ext, lib_ext)
    assert 0.5 < fmu_ext[0] < 2.0 and -2.0 < fmu_ext[1] < -0.3  # an LCO of about 1 deg


def test_constant_step_is_bit_identical_to_simulate(fmu_dir, md, start):
    """FMU2Slave with a constant step reproduces simulate(dt_out = step) bit for bit."""
    dt, n = 0.05, 2000
    inst = Instance(fmu_dir, md)
    got = inst.run(dt, n)
    inst.close()
    ref = reference_outputs(reference(start, n * dt, dt))
    for j, name in enumerate(OUTPUTS[:4]):
        assert np.array_equal(got[:, j], ref[name]), name
    for j, name in enumerate(OUTPUTS[4:], start=4):
        np.testing.assert_allclose(got[:, j], ref[name], rtol=1e-12, atol=1e-15)


@pytest.mark.slow
def test_communication_step_does_not_change_the_lco(fmu_dir, md):
    """Steps 0.01 and 0.5 give the same pitch extremes over tau 500..1000 within 1e-4 deg."""
    t_end = 1000.0
    ext = {}
    for dt in (0.01, 0.5):
        n = int(round(t_end / dt))
        inst = Instance(fmu_dir, md, name=f"dt{dt}")
        out = inst.run(dt, n, names=("alpha", "alphadot"))
        inst.close()
        t = dt * np.arange(n + 1)
        ext[dt] = pitch_extremes(t, out[:, 0], out[:, 1])
    diff = np.abs(ext[0.01] - ext[0.5]).max()
    assert diff < 1e-4, (ext, diff)


# -- FMU state ---------------------------------------------------------------------------


def test_state_get_set_and_serialization_continue_bit_for_bit(fmu_dir, md, U_L):
    dt = 0.05
    inst = Instance(fmu_dir, md, name="orig")
    inst.run(dt, 1000)
    inst.set(U=0.35 * U_L, force_ext=1e-4, moment_ext=-2e-4)  # part of the state
    inst.run(dt, 100)
    t_snap = inst.t
    state = inst.fmu.getFMUstate()
    blob = inst.fmu.serializeFMUstate(state)
    assert isinstance(blob, bytes) and len(blob) > 0
    first = inst.run(dt, 400)

    # the same instance, after a different path (other inputs and U)
    inst.set(U=0.2 * U_L, force_ext=0.0)
    inst.run(dt, 50)
    inst.fmu.setFMUstate(state)
    assert inst.get("U") == [0.35 * U_L]
    inst.t = t_snap
    again = inst.run(dt, 400)
    assert np.array_equal(first, again)

    # de-serialised into a fresh instance that was never initialised
    fresh = Instance(fmu_dir, md, name="fresh", initialize=False)
    restored = fresh.fmu.deSerializeFMUstate(blob)
    fresh.fmu.setFMUstate(restored)
    assert fresh.get("U", "force_ext", "moment_ext") == [0.35 * U_L, 1e-4, -2e-4]
    fresh.t = t_snap
    third = fresh.run(dt, 400)
    assert np.array_equal(first, third)

    fresh.fmu.freeFMUstate(restored)
    inst.fmu.freeFMUstate(state)
    fresh.close()
    inst.close()


def test_corrupt_serialized_state_is_an_error(fmu_dir, md):
    """A flipped byte is refused at fmi2DeSerializeFMUstate already (the damage check)."""
    inst = Instance(fmu_dir, md)
    blob = bytearray(inst.fmu.serializeFMUstate(inst.fmu.getFMUstate()))
    blob[len(blob) // 2] ^= 0xFF
    with pytest.raises(FMICallException) as exc:
        inst.fmu.deSerializeFMUstate(bytes(blob))
    assert exc.value.status == FMI_ERROR
    assert "damaged" in inst.errors()
    inst.run(0.05, 10)  # the instance goes on from its own state
    inst.close()


def test_two_instances_with_different_parameters_stay_independent(fmu_dir, md, start, U_L):
    dt, n = 0.05, 600
    other = {"U": 0.5 * U_L, "alpha0": math.radians(2.0), "eta_k": 1.0}
    a = Instance(fmu_dir, md, name="a")
    b = Instance(fmu_dir, md, name="b", start_values=other)
    va = [a.vars[x].valueReference for x in OUTPUTS]
    vb = [b.vars[x].valueReference for x in OUTPUTS]
    ya, yb = [a.fmu.getReal(va)], [b.fmu.getReal(vb)]
    for _ in range(n):  # interleaved
        a.fmu.doStep(a.t, dt)
        a.t += dt
        b.fmu.doStep(b.t, dt)
        b.t += dt
        ya.append(a.fmu.getReal(va))
        yb.append(b.fmu.getReal(vb))
    a.close()
    b.close()
    ra = reference_outputs(reference(start, n * dt, dt))
    rb = reference_outputs(reference(start, n * dt, dt, **other))
    assert np.array_equal(np.array(ya)[:, 1], ra["alpha"])
    assert np.array_equal(np.array(yb)[:, 1], rb["alpha"])
    assert np.array_equal(np.array(yb)[:, 0], rb["h"])


INVALID = [
    ("mu", -1.0, "mu"),
    ("mu", math.nan, "mu"),
    ("a", 1.0, "a = 1"),
    ("x_alpha", 0.6, "x_alpha"),
    ("r_alpha", 0.0, "r_alpha"),
    ("omega_ratio", math.inf, "omega_ratio"),
    ("alpha_s", 0.6, "alpha_s"),
    ("alpha_s", -math.inf, "alpha_s"),
    ("eta_k", -1.0, "eta_k"),
    ("U", 0.0, "U = 0"),
    ("U", 2000.0, "U = 2000"),
    ("U", math.nan, "U"),
    ("n_modes", 21, "n_modes = 21"),
    ("n_modes", 300, "n_modes = 300"),
    ("n_modes", -1, "n_modes = -1"),  # 0 is the automatic R
    ("n_chord", 1, "n_chord = 1"),
    ("n_wake", 1, "n_wake = 1"),
    ("relaxation", 1.0, "relaxation"),
    ("h0", math.nan, "h0"),
    ("h0", 200.0, "h0 = 200"),
    ("alpha0", 2.0, "alpha0 = 2"),
    ("hdot0", math.inf, "hdot0"),
    ("alphadot0", math.nan, "alphadot0"),
    ("max_step", 0.0, "max_step = 0"),
    ("max_step", 20.0, "max_step = 20"),
]


@pytest.mark.parametrize(("name", "value", "expected"), INVALID, ids=[f"{n}={v}" for n, v, _ in INVALID])
def test_invalid_parameter_is_an_error_at_initialization(fmu_dir, md, name, value, expected):
    inst = Instance(fmu_dir, md, name="bad", start_values={name: value}, initialize=False)
    with pytest.raises(FMICallException) as exc:
        inst.fmu.exitInitializationMode()
    assert exc.value.status == FMI_ERROR
    log = inst.errors()
    assert "invalid parameter" in log and expected in log, log
    assert "range" in log or "must be" in log or "splits" in log, log
    inst.close()  # terminate and free still work
    ok = Instance(fmu_dir, md, name="next")  # and the process goes on
    ok.run(0.05, 5)
    assert ok.errors() == ""
    ok.close()


def test_error_message_reaches_the_logger_with_logging_off(fmu_dir, md):
    inst = Instance(fmu_dir, md, logging=False, start_values={"mu": -2.0}, initialize=False)
    with pytest.raises(FMICallException):
        inst.fmu.exitInitializationMode()
    assert "mu = -2 is outside its valid range" in inst.errors()
    inst.close()


def test_tunable_U_invalid_change_is_an_error_and_keeps_U(fmu_dir, md, start):
    inst = Instance(fmu_dir, md)
    inst.run(0.05, 20)
    for bad in (-1.0, math.nan, math.inf, 5000.0):
        with pytest.raises(FMICallException) as exc:
            inst.set(U=bad)
        assert exc.value.status == FMI_ERROR
        assert inst.get("U") == [start["U"]]
    assert "valid range (0, 1000]" in inst.errors()
    with pytest.raises(FMICallException):
        inst.set(mu=50.0)  # fixed after initialisation
    assert "fixed parameter" in inst.errors()
    inst.set(mu=start["mu"])  # the same value is accepted
    inst.run(0.05, 20)
    inst.close()


def test_bad_step_size_is_an_error_and_the_run_goes_on(fmu_dir, md, start):
    inst = Instance(fmu_dir, md)
    inst.run(0.05, 10)
    for bad in (-0.05, 0.0, math.nan):
        with pytest.raises(FMICallException) as exc:
            inst.fmu.doStep(inst.t, bad)
        assert exc.value.status == FMI_ERROR
    assert "step size must be positive" in inst.errors()
    out = inst.run(0.05, 10, names=("alpha",))
    inst.close()
    assert out[-1, 0] == reference(start, 1.0, 0.05).alpha[-1]


def test_change_of_U_continues_smoothly(fmu_dir, md, start, U_L):
    dt, n1, n2 = 0.05, 2000, 400
    U2 = 0.6 * U_L
    inst = Instance(fmu_dir, md)
    a = inst.run(dt, n1)
    inst.set(U=U2)
    b = inst.run(dt, n2)
    inst.close()
    np.testing.assert_allclose(b[0, :4], a[-1, :4], rtol=1e-12, atol=1e-16)
    # no jump in h and alpha: the first step after the change moves them no more than the
    # rates allow
    for j, jd in ((0, 2), (1, 3)):
        step = abs(b[1, j] - b[0, j])
        bound = dt * max(abs(b[0, jd]), abs(b[1, jd])) * 1.05 + 1e-12
        assert step <= bound, (j, step, bound)
    # the library doing the same: set_system at the same instant
    p = dict(start)
    res = reference(p, n1 * dt, dt)
    system = res.system
    integ = ar.PiecewiseIntegrator(system, system.initial_state(alpha0=p["alpha0"]), h_max=p["max_step"])
    for _ in range(n1):
        integ.advance(dt)
    integ.set_system(ar.aeroelastic_system(U2, stiffness=system.stiffness))
    alpha = [integ.y[system.i_alpha]]
    for _ in range(n2):
        integ.advance(dt)
        alpha.append(integ.y[system.i_alpha])
    assert np.array_equal(b[:, 1], np.array(alpha))


def test_divergent_motion_ends_the_run_with_discard_at_the_bound(fmu_dir, md, U_L):
    """FMI 2.0's "the slave wants to stop": fmi2Discard, fmi2Terminated true, and
    fmi2LastSuccessfulTime the time reached, inside the step that diverged."""
    from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated

    inst = Instance(fmu_dir, md, start_values={"U": 1.2 * U_L, "alpha_s": 0.0, "eta_k": 0.0})
    with pytest.raises(FMICallException) as exc:
        inst.run(0.5, 200)
    assert exc.value.status == FMI_DISCARD
    stopped = inst.log(FMI_DISCARD)
    assert "divergent motion" in stopped and "60 deg" in stopped and inst.errors() == ""
    assert inst.fmu.getBooleanStatus(fmi2Terminated)
    t_reached = inst.fmu.getRealStatus(fmi2LastSuccessfulTime)
    assert inst.t - 0.5 <= t_reached <= inst.t  # inst.t: the end of the step that diverged
    alpha, h = inst.get("alpha", "h")
    assert math.isfinite(alpha) and math.isfinite(h)
    # the state is kept at the start of the internal step that would cross the bound:
    # inside it, and within one step (0.1 in tau) of it
    assert 0.9 * ar.ALPHA_LIMIT < abs(alpha) <= ar.ALPHA_LIMIT
    with pytest.raises(FMICallException):  # no further steps after it
        inst.fmu.doStep(inst.t, 0.5)
    assert "fmi2DoStep called in the failed phase" in inst.errors()
    inst.close()


def test_initial_outputs_and_input_feedthrough(fmu_dir, md, start):
    inst = Instance(fmu_dir, md, initialize=False, start_values={"alpha0": 0.02})
    before = inst.get(*OUTPUTS)  # InitialUnknowns, in initialization mode
    assert before[1] == 0.02
    inst.fmu.exitInitializationMode()
    after = inst.get(*OUTPUTS)
    np.testing.assert_allclose(after, before, rtol=1e-12, atol=1e-15)
    inst.set(moment_ext=1e-3)  # the loads depend on the inputs at once, the motion does not
    pushed = inst.get(*OUTPUTS)
    assert pushed[:4] == after[:4]
    assert pushed[4] != after[4] and pushed[6] != after[6]
    inst.close()


def test_reset_gives_a_fresh_instance(fmu_dir, md):
    inst = Instance(fmu_dir, md)
    first = inst.run(0.05, 100)
    inst.fmu.reset()
    inst.t = 0.0
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.fmu.exitInitializationMode()
    assert np.array_equal(inst.run(0.05, 100), first)
    inst.close()


def test_initialization_is_fast_with_the_shipped_basis(fmu_dir, md):
    t0 = time.perf_counter()
    inst = Instance(fmu_dir, md)
    elapsed = time.perf_counter() - t0
    log = "\n".join(m for _, m in inst.messages)
    inst.close()
    assert "lattice basis shipped" in log, log
    assert elapsed < 1.0, elapsed


def test_another_lattice_is_computed_and_cached_on_first_use(fmu_dir, md):
    import os

    cache = Path(os.environ["AIRFOIL_ROM_CACHE"])  # the session's private cache (conftest)
    before = set(cache.glob("lattice-*.npz"))
    lattice = {"n_chord": 18, "n_wake": 54, "n_modes": 12}
    inst = Instance(fmu_dir, md, start_values=lattice)
    log = "\n".join(m for _, m in inst.messages)
    inst.run(0.1, 50)
    inst.close()
    assert "R = 12" in log and "lattice basis built" in log, log
    assert len(set(cache.glob("lattice-*.npz")) - before) == 1  # written to the user cache
