"""The FMUs in the plain C FMI 2.0 importer (``tests/c_host``, see ``tests/c_host_support.py``):
the host compiles cleanly with the standard headers, runs with the documented environment, and
gives the runs fmpy gives on the same FMU - single runs, a coupled loop with the controller,
interleaved instances and threads, FMU states and reset.
"""

from __future__ import annotations

import math
import os
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest
from c_host_support import (
    ALPHA0,
    CC,
    DT,
    ENV_NAMES,
    OK,
    ROOT,
    computed_env,
    cosim_script,
    outputs_of,
    py_controller,
    py_cosim,
    run_host,
    single_run,
)

fmpy = pytest.importorskip("fmpy")
from fmu_instance import OUTPUTS, Instance  # noqa: E402

pytestmark = [pytest.mark.skipif(CC is None, reason="no C compiler (cc) to build the C FMI host")]


@pytest.fixture()
def compiled(c_host_compiled):
    return c_host_compiled


@pytest.fixture()
def helper(c_host_helper):
    return c_host_helper


def test_host_compiles_without_warnings_with_wall_wextra_and_the_standard_headers(compiled):
    _, proc = compiled
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.strip() == "", f"compiler warnings:\n{proc.stderr}"


def test_host_env_helper_prints_the_three_variables_of_a_working_host_environment(helper):
    """``build_fmu.py --host-env`` prints LD_PRELOAD, PYTHONHOME and PYTHONPATH as shell assignments.

    Their values must be the ones a C host needs (the fallback computed here names the same
    files): libpython of the base installation, the base prefix (a venv as PYTHONHOME kills
    the embedded interpreter), and the venv's site-packages."""
    rc, output, found = helper
    assert rc == 0, f"build_fmu.py --host-env failed or does not exist (exit {rc}):\n{output[-2000:]}"
    missing = [n for n in ENV_NAMES if n not in found]
    assert not missing, f"--host-env does not assign {missing}; it printed:\n{output}"
    want = computed_env()
    assert Path(found["LD_PRELOAD"]).is_file(), found["LD_PRELOAD"]
    assert Path(found["LD_PRELOAD"]).resolve() == Path(want["LD_PRELOAD"]).resolve()
    assert Path(found["PYTHONHOME"]).resolve() == Path(sys.base_prefix).resolve()
    paths = [Path(p).resolve() for p in found["PYTHONPATH"].split(os.pathsep) if p]
    assert Path(sysconfig.get_paths()["purelib"]).resolve() in paths, found["PYTHONPATH"]
    assert (ROOT / "fmu_src").resolve() not in paths, (
        "the FMU bundles its own code: fmu_src must not be needed"
    )


# -- runs against fmpy -------------------------------------------------------------------

#: 4000 steps of 0.05: tau 0-200, through the LCO's onset at the default U = 0.3 U_L
N_SINGLE = 4000


def test_single_run_in_the_c_host_equals_fmpy_on_the_same_fmu(
    c_host, c_airfoil, c_host_env, tmp_path, fmu_dir, md
):
    """Defaults, alpha0 = 3 deg, step 0.05, tau 0-200: C host rows equal fmpy's FMU2Slave rows.

    A consistency check of the host path (same binary, same arithmetic): 1e-12 absolute."""
    c = single_run(c_host, c_airfoil, c_host_env, tmp_path, {"alpha0": ALPHA0}, N_SINGLE)
    inst = Instance(fmu_dir, md, name="fmpy-single", start_values={"alpha0": ALPHA0})
    py = inst.run(DT, N_SINGLE)
    inst.close()
    assert c.shape == py.shape == (N_SINGLE + 1, len(OUTPUTS))
    assert np.ptp(py[:, 1]) > math.radians(1.0), "the run does not move: the comparison would be empty"
    err = np.max(np.abs(c - py))
    assert err <= 1e-12, f"max |C - fmpy| = {err:.3g}"


#: 2000 steps: tau 0-100 (about four periods of the closed loop's slowest mode)
N_COSIM = 2000


@pytest.mark.parametrize("scheme", ["gs", "jacobi"], ids=["gauss-seidel", "jacobi"])
def test_coupled_airfoil_and_controller_in_the_c_host_equal_the_same_loop_through_fmpy(
    scheme,
    c_host,
    c_airfoil,
    c_controller,
    c_host_env,
    tmp_path,
    fmu_dir,
    md,
    controller_dir,
    controller_md,
    U_L_built,
):
    """Airfoil (U = 1.1 U_L, above open-loop flutter) with the PD PitchController: the C master
    loop (Gauss-Seidel or Jacobi, as in scenarios/coupling.py) against the same loop through
    fmpy, 1e-12 absolute (consistency of the host path: same binaries, same arithmetic)."""
    U = 1.1 * U_L_built
    r = run_host(c_host, cosim_script(c_airfoil, c_controller, scheme, N_COSIM, U), c_host_env, tmp_path)
    assert r.completed and r.status["cosim"] == OK, r.describe()
    c = np.array(r.crows)
    plant = Instance(fmu_dir, md, name=f"fmpy-plant-{scheme}", start_values={"U": U, "alpha0": ALPHA0})
    ctrl = py_controller(controller_dir, controller_md, f"fmpy-controller-{scheme}")
    py = py_cosim(plant, ctrl, scheme, N_COSIM)
    plant.close()
    ctrl.close()
    assert c.shape == py.shape == (N_COSIM + 1, 5)
    assert np.max(np.abs(py[:, 4])) > 1e-3, "the controller's command is zero: nothing is coupled"
    err = np.max(np.abs(c - py))
    assert err <= 1e-12, f"max |C - fmpy| = {err:.3g} ({scheme})"


# -- several instances -------------------------------------------------------------------

#: 1000 steps (tau 0-50) for the multi-instance checks
N_MULTI = 1000


@pytest.fixture(scope="module")
def solo_runs(c_host, c_airfoil, c_host_env, tmp_path_factory, U_L_built) -> dict:
    """Single runs at U = 0.3 and 0.6 U_L, each alone in its own host process."""
    tmp = tmp_path_factory.mktemp("solo")
    values = {f: {"U": f * U_L_built, "alpha0": ALPHA0} for f in (0.3, 0.6)}
    return {f: single_run(c_host, c_airfoil, c_host_env, tmp, v, N_MULTI) for f, v in values.items()}


def test_two_interleaved_instances_with_different_U_each_equal_its_single_run(
    c_host, c_airfoil, c_host_env, tmp_path, solo_runs, U_L_built
):
    script = [c_airfoil.load(0)]
    for slot, f in enumerate((0.3, 0.6)):
        script += c_airfoil.start(slot, 0, f"inter{slot}", {"U": f * U_L_built, "alpha0": ALPHA0})
    script += ["quiet 1", f"repeat {N_MULTI}"]
    script += [f"@inter{slot} run {slot} {DT!r} 1 {outputs_of(c_airfoil)}" for slot in (0, 1)]
    script += ["end", "quiet 0", *c_airfoil.stop(0), *c_airfoil.stop(1)]
    r = run_host(c_host, script, c_host_env, tmp_path)
    assert r.completed, r.describe()
    assert not [t for t, s in r.status.items() if s != OK], r.status
    assert np.array_equal(r.table("inter0"), solo_runs[0.3])
    assert np.array_equal(r.table("inter1"), solo_runs[0.6])


def test_two_pthreads_each_driving_its_own_instance_equal_the_single_runs(
    c_host, c_airfoil, c_host_env, tmp_path, solo_runs, U_L_built
):
    script = [c_airfoil.load(0)]
    for slot, f in enumerate((0.3, 0.6)):
        script += [
            "thread",
            *c_airfoil.start(slot, 0, f"thread{slot}", {"U": f * U_L_built, "alpha0": ALPHA0}),
        ]
        script += [
            f"@run.{slot} run {slot} {DT!r} {N_MULTI} {outputs_of(c_airfoil)}",
            *c_airfoil.stop(slot),
            "end",
        ]
    script.append("join")
    r = run_host(c_host, script, c_host_env, tmp_path)
    assert r.completed, r.describe()
    assert r.status["run.0"] == r.status["run.1"] == OK, r.status
    assert np.array_equal(r.table("run.0"), solo_runs[0.3])
    assert np.array_equal(r.table("run.1"), solo_runs[0.6])


# -- FMU state and reset -----------------------------------------------------------------


def test_fmu_state_get_set_serialize_deserialize_continue_bit_identically(
    c_host, c_airfoil, c_host_env, tmp_path
):
    """After 400 steps the state is saved (and serialized); the next 400 steps are the same
    bit for bit when continued directly, after fmi2SetFMUstate, after a serialize/deserialize
    round trip in the same instance, and in a second instance from the bytes."""
    outs = outputs_of(c_airfoil)
    n = 400
    t1 = repr(n * DT)
    script = [c_airfoil.load(0), *c_airfoil.start(0, 0, "state", {"alpha0": ALPHA0})]
    script += [f"@first run 0 {DT!r} {n} {outs}", "@get getstate 0 0", "@ser serialize 0 0 0"]
    script += [f"@direct run 0 {DT!r} {n} {outs}"]
    script += ["@set setstate 0 0", f"time 0 {t1}", f"@restored run 0 {DT!r} {n} {outs}"]
    script += [
        "@deser deserialize 0 0 1",
        "@set1 setstate 0 1",
        f"time 0 {t1}",
        f"@deserialized run 0 {DT!r} {n} {outs}",
    ]
    script += [*c_airfoil.start(1, 0, "state-other")]
    script += [
        "@deser2 deserialize 1 0 2",
        "@set2 setstate 1 2",
        f"time 1 {t1}",
        f"@other run 1 {DT!r} {n} {outs}",
    ]
    script += ["@free0 freestate 0 0", "@free1 freestate 0 1", "@free2 freestate 1 2"]
    script += [*c_airfoil.stop(0), *c_airfoil.stop(1)]
    r = run_host(c_host, script, c_host_env, tmp_path)
    assert r.completed, r.describe()
    bad = {t: s for t, s in r.status.items() if s != OK}
    assert not bad, (bad, r.describe())
    direct = r.table("direct")
    assert direct.shape == (n + 1, len(OUTPUTS))
    assert np.array_equal(direct[0], r.table("first")[-1])
    restored, deserialized, other = r.table("restored"), r.table("deserialized"), r.table("other")
    assert np.array_equal(restored, direct)
    assert np.array_equal(deserialized, direct)
    assert np.array_equal(other, direct)


def test_reset_then_rerun_gives_identical_results(c_host, c_airfoil, c_host_env, tmp_path):
    outs = outputs_of(c_airfoil)
    n = 600
    script = [c_airfoil.load(0), *c_airfoil.start(0, 0, "reset", {"alpha0": ALPHA0})]
    script += [f"@first run 0 {DT!r} {n} {outs}", "@reset reset 0"]
    script += [
        "@setup2 setup 0 0",
        "@enter2 enter 0",
        c_airfoil.set(0, "alpha0", ALPHA0),
        "@exit2 exit 0",
        f"@again run 0 {DT!r} {n} {outs}",
        *c_airfoil.stop(0),
    ]
    r = run_host(c_host, script, c_host_env, tmp_path)
    assert r.completed, r.describe()
    bad = {t: s for t, s in r.status.items() if s != OK}
    assert not bad, (bad, r.describe())
    first, again = r.table("first"), r.table("again")
    assert first.shape == (n + 1, len(OUTPUTS))
    assert np.array_equal(again, first)
