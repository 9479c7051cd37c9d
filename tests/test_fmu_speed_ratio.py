"""The airfoil FMU's U_L (calculated parameter) and speed_ratio (U = speed_ratio U_L); the shared FMI layer.

References: U_L is the library's ``airfoil_rom.flutter_speed`` (ROM root locus) of the same
section, lattice and ROM, computed here in the test process; the classical value 6.2851 of the
paper's section (Lee, Price & Wong 1999, R. T. Jones' Wagner approximation) bounds it to the
percent level at which the lattice moves U_L (model_notes: "U_L is sensitive to the lattice ...
at the percent level"). speed_ratio runs are compared bit for bit with runs that set U = ratio
U_L directly: the FMU computes the same product, so any difference is a defect (a consistency
check, not an accuracy check).
"""

from __future__ import annotations

import ctypes
import json
import math
import platform
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import airfoil_rom as ar

fmpy = pytest.importorskip("fmpy")
from fmu_instance import FMI_ERROR, FMI_OK, OUTPUTS, Instance, pitch_extremes  # noqa: E402
from robustness_helpers import status_of  # noqa: E402

pytestmark = pytest.mark.skipif(
    platform.system() != "Linux" or platform.machine() != "x86_64",
    reason="the FMU ships a Linux x86-64 binary with the status front",
)
ROOT = Path(__file__).resolve().parents[1]
#: classical flutter speed of the paper's section (Lee, Price & Wong 1999; model_notes.md)
U_L_CLASSICAL = 6.2851
DT = 0.05


def test_the_model_description_declares_U_L_and_speed_ratio(md):
    v = {x.name: x for x in md.modelVariables}
    assert v["U_L"].causality == "calculatedParameter" and v["U_L"].initial == "calculated"
    assert v["U_L"].variability == "fixed" and v["U_L"].start is None
    assert v["speed_ratio"].causality == "parameter" and v["speed_ratio"].variability == "tunable"
    assert float(v["speed_ratio"].start) == 0.0 and float(v["speed_ratio"].min) == 0.0
    initial = {u.variable.name: u for u in md.initialUnknowns}
    deps = {d.name for d in initial["U_L"].dependencies}
    # the section (structural damping included: it moves U_L), the lattice and the ROM
    section = {"mu", "a", "x_alpha", "r_alpha", "omega_ratio", "zeta_h", "zeta_alpha"}
    assert deps == section | {"n_modes", "static_correction", "n_chord", "n_wake", "relaxation"}
    assert v["speed_ratio"] in initial["lift"].dependencies  # it sets U, on which the loads depend
    # the new variables come after the older ones: their value references did not move
    # (and the variables added after them - damping, the flap - come after U_L)
    order = [x.name for x in sorted(md.modelVariables, key=lambda x: x.valueReference)]
    i = order.index("speed_ratio")
    assert order[i : i + 2] == ["speed_ratio", "U_L"] and i == 18 + 3 + 8  # parameters, inputs, outputs
    assert order[i + 2 :] == ["zeta_h", "zeta_alpha", "flap", "flap_hinge", "flap_omega", "flap_zeta"] + [
        "flap_cmd",
        "beta",
        "hinge_moment",
        "gust_convected",
    ]


def test_U_L_equals_the_library_flutter_speed_of_the_paper_case(fmu_dir, md, U_L):
    inst = Instance(fmu_dir, md, name="ul-paper")
    (got,) = inst.get("U_L")
    inst.close()
    print(f"U_L = {got!r} (library {U_L!r}, classical {U_L_CLASSICAL})")
    assert got == U_L  # the same code on the same parameters (the build's value, recorded in build.json)
    assert abs(got / U_L_CLASSICAL - 1) < 0.01  # the lattice moves U_L at the percent level


def test_U_L_of_another_section_set_through_the_parameters(fmu_dir, md, U_L):
    paper = U_L
    section = dict(x_alpha=0.1, mu=50.0, r_alpha=0.6)
    ref = ar.flutter_speed(section=ar.SectionParams(**section)).speed
    inst = Instance(
        fmu_dir, md, name="ul-other", start_values=dict(section, speed_ratio=0.5), initialize=False
    )
    (before,) = inst.get("U_L")  # in initialization mode: computed on demand
    inst.fmu.exitInitializationMode()
    U_L, U = inst.get("U_L", "U")  # noqa: N806
    inst.close()
    print(f"U_L of {section} = {U_L!r} (library {ref!r})")
    assert before == U_L == ref
    assert U == 0.5 * ref  # speed_ratio > 0 sets U, which reads back as the U in use
    assert abs(U_L / paper - 1) > 0.05  # not the paper case's value: the section did change it


def test_speed_ratio_gives_the_lco_of_U_set_to_ratio_times_U_L(fmu_dir, md, U_L):
    """Consistency check: speed_ratio = 0.3 (with another U set, which it overrides) and
    U = 0.3 U_L give bit-identical runs, hence the same LCO extremes."""
    n = 20000  # tau = 1000, the LCO record of test_fmu.test_lco_equals_library
    a = Instance(fmu_dir, md, name="ratio", start_values={"speed_ratio": 0.3, "U": 1.0})
    b = Instance(fmu_dir, md, name="direct", start_values={"U": 0.3 * U_L})
    assert a.get("U") == b.get("U") == [0.3 * U_L]
    assert "speed_ratio = 0.3 sets U" in a.log()
    ra, rb = a.run(DT, n, names=("alpha", "alphadot")), b.run(DT, n, names=("alpha", "alphadot"))
    a.close()
    b.close()
    t = DT * np.arange(n + 1)
    ea, eb = pitch_extremes(t, ra[:, 0], ra[:, 1]), pitch_extremes(t, rb[:, 0], rb[:, 1])
    print(f"LCO extremes [deg]: speed_ratio 0.3 {ea.tolist()}, U = 0.3 U_L {eb.tolist()}")
    assert np.array_equal(ra, rb)
    assert np.array_equal(ea, eb)
    assert 0.5 < ea[0] < 2.0 and -2.0 < ea[1] < -0.3  # the paper's LCO of about 1 deg


def test_changing_speed_ratio_during_the_run_equals_changing_U(fmu_dir, md, U_L):
    n1, n2 = 2000, 400
    a = Instance(fmu_dir, md, name="ratio-run", start_values={"speed_ratio": 0.3})
    b = Instance(fmu_dir, md, name="U-run", start_values={"U": 0.3 * U_L})
    first = [x.run(DT, n1) for x in (a, b)]
    a.set(speed_ratio=0.6)
    b.set(U=0.6 * U_L)
    assert a.get("U") == b.get("U") == [0.6 * U_L]
    second = [x.run(DT, n2) for x in (a, b)]
    assert "U changed from" in a.log()
    a.close()
    b.close()
    assert np.array_equal(first[0], first[1]) and np.array_equal(second[0], second[1])
    assert np.abs(second[0][-1, :4] - second[0][0, :4]).max() > 0  # the run went on


def test_U_while_speed_ratio_is_positive_is_an_error_and_speed_ratio_zero_keeps_U(fmu_dir, md, U_L):
    inst = Instance(fmu_dir, md, name="ratio-wins", start_values={"speed_ratio": 0.4})
    inst.run(DT, 10)
    assert status_of(lambda: inst.set(U=2.0)) == FMI_ERROR
    assert "U is set by speed_ratio = 0.4" in inst.errors() and "set speed_ratio = 0" in inst.errors()
    assert inst.get("U") == [0.4 * U_L]
    inst.run(DT, 10)  # the instance goes on
    inst.set(speed_ratio=0.0)  # back to U: U stays where it is ...
    assert inst.get("U", "speed_ratio") == [0.4 * U_L, 0.0]
    inst.set(U=2.0)  # ... and can be set again
    assert inst.get("U") == [2.0]
    assert status_of(lambda: inst.set(speed_ratio=-0.1)) == FMI_ERROR
    assert "speed_ratio = -0.1 is outside its valid range [0, inf)" in inst.errors()
    assert status_of(lambda: inst.set(speed_ratio=500.0)) == FMI_ERROR
    assert "speed_ratio = 500 gives U = speed_ratio U_L" in inst.errors()
    assert inst.get("U", "speed_ratio") == [2.0, 0.0]
    inst.close()


def test_speed_ratio_of_a_section_without_flutter_speed_is_an_error_naming_it(fmu_dir, md):
    """x_alpha = -0.1 (mass centre ahead of the elastic axis): no crossing in U = [0.05, 20]."""
    with pytest.raises(RuntimeError, match="no crossing"):  # the library agrees there is none
        ar.flutter_speed(section=ar.SectionParams(x_alpha=-0.1))
    bad = Instance(
        fmu_dir, md, name="no-UL", start_values={"x_alpha": -0.1, "speed_ratio": 0.3}, initialize=False
    )
    assert status_of(bad.fmu.exitInitializationMode) == FMI_ERROR
    log = bad.errors()
    assert "invalid parameter: speed_ratio = 0.3 needs the linear flutter speed U_L" in log, bad.log()
    assert "set speed_ratio = 0 and give U directly" in log
    bad.close()
    ok = Instance(fmu_dir, md, name="no-UL-U", start_values={"x_alpha": -0.1, "U": 3.0})  # U alone works
    assert ok.errors() == "" and "U_L is NaN" in ok.log()
    assert math.isnan(ok.get("U_L")[0]) and ok.get("U") == [3.0]
    ok.run(DT, 10)
    ok.close()


def test_U_L_and_speed_ratio_survive_a_state_round_trip(fmu_dir, md, U_L):
    inst = Instance(fmu_dir, md, name="ratio-state", start_values={"speed_ratio": 0.3})
    inst.run(DT, 100)
    blob = inst.fmu.serializeFMUstate(inst.fmu.getFMUstate())
    inst.t = 100 * DT
    cont = inst.run(DT, 100)
    inst.close()
    other = Instance(fmu_dir, md, name="ratio-state-2", start_values={"U": 1.0})
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(blob))
    assert other.get("U", "speed_ratio", "U_L") == [0.3 * U_L, 0.3, U_L]
    other.t = 100 * DT
    assert np.array_equal(other.run(DT, 100), cont)
    other.close()


# -- the PitchController FMU and the shared FMI layer ------------------------------------------


def test_controller_unknown_value_reference_is_an_error_not_fatal(controller_dir):
    from fmpy import read_model_description

    md = read_model_description(str(controller_dir))
    inst = Instance(controller_dir, md, name="ctl-bad-vr")
    vr = (fmpy.fmi2.fmi2ValueReference * 1)(9999)
    real = (fmpy.fmi2.fmi2Real * 1)(0.0)
    assert inst.raw("fmi2GetReal", vr, 1, real) == FMI_ERROR
    assert inst.raw("fmi2SetReal", vr, 1, real) == FMI_ERROR
    assert "no variable has value reference 9999" in inst.errors()
    state = ctypes.c_void_p()  # the controller has no FMU states: refused, not a Python error
    assert inst.raw("fmi2GetFMUstate", ctypes.byref(state)) == FMI_ERROR
    assert "fmi2GetFMUstate is not supported: canGetAndSetFMUstate = false" in inst.errors()
    inst.set(alpha=0.1, alphadot=-0.2)
    # the PDGains law with the defaults k_alpha = 0.5, k_alphadot = 0.2: the instance goes on
    assert inst.get("moment_ext")[0] == pytest.approx(-(0.5 * 0.1 - 0.2 * 0.2), rel=1e-15)
    assert inst.raw("fmi2DoStep", 0.0, 0.1, 1) == FMI_OK
    inst.close()


def test_controller_gains_are_tunable_during_the_run(controller_dir):
    """A gain changed during the run acts from the next command on; a bad one is fmi2Error naming
    it, and the law in use stays."""
    from fmpy import read_model_description

    md = read_model_description(str(controller_dir))
    inst = Instance(controller_dir, md, name="ctl-tune")
    inst.set(alpha=0.1)
    before = inst.get("moment_ext")[0]
    inst.raw("fmi2DoStep", 0.0, 0.1, 1)
    inst.set(k_alpha=1.0)  # twice the default 0.5
    assert inst.get("moment_ext")[0] == pytest.approx(2.0 * before, rel=1e-15)
    assert status_of(lambda: inst.set(limit=0.0)) == FMI_ERROR
    assert "limit = 0 is outside its valid range" in inst.errors() and inst.get("limit") == [1e3]
    assert inst.get("moment_ext")[0] == pytest.approx(2.0 * before, rel=1e-15)
    inst.close()


LOAD_BOTH = textwrap.dedent(
    """
    import json, sys
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    out = {}
    for d in sys.argv[1:]:
        md = read_model_description(d)
        f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="x")
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        f.exitInitializationMode()
        f.doStep(0.0, 0.05)
        vrs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
        out[md.modelName] = {"outputs": f.getReal(vrs)}
    for script in ("aeroelastic_airfoil_fmu", "pitch_controller_fmu"):
        # the slave script is loaded under a private name: _<script>_<digest>
        private = [m for k, m in sys.modules.items() if k.startswith(f"_{script}_") and "_entry_" not in k]
        layer = private[0].fmi_layer
        mark = getattr(layer, "COPY_MARK", None)
        out[script] = {"file": layer.__file__, "name": layer.__name__, "mark": mark}
    print(json.dumps(out))
    """
)


@pytest.mark.parametrize("controller_first", [True, False], ids=["controller-first", "airfoil-first"])
def test_two_fmus_with_different_layer_copies_each_use_their_own(
    fmu_dir, controller_dir, tmp_path, controller_first
):
    """A changed copy of fmi_layer.py in the controller: in one process, each FMU runs its own."""
    import shutil

    ctl = tmp_path / "ctl"
    shutil.copytree(controller_dir, ctl)
    layer = ctl / "resources" / "fmi_layer.py"
    layer.write_text(layer.read_text() + '\nCOPY_MARK = "the controller\'s copy"\n')
    dirs = [str(ctl), str(fmu_dir)] if controller_first else [str(fmu_dir), str(ctl)]
    proc = subprocess.run(
        [sys.executable, "-c", LOAD_BOTH, *dirs], capture_output=True, text=True, timeout=300, cwd=tmp_path
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    air, con = out["aeroelastic_airfoil_fmu"], out["pitch_controller_fmu"]
    assert Path(air["file"]).parent == Path(fmu_dir) / "resources" and air["mark"] is None
    assert Path(con["file"]).parent == ctl / "resources" and con["mark"] == "the controller's copy"
    assert air["name"] != con["name"] and air["name"].startswith("_fmi_layer_")
    n_out = len(OUTPUTS) + 2  # and the later beta, hinge_moment
    assert len(out["AeroelasticAirfoil"]["outputs"]) == n_out and out["PitchController"]["outputs"]
