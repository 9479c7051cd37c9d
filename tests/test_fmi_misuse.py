"""FMI 2.0's call sequence, and calls out of it, each case in a process of its own
(``tests/fmi_harness.py``). A call that FMI 2.0's state machine does not allow in the instance's
phase is fmi2Error with a message naming the call, the phase and where it is allowed; nothing
changes, and the run goes on bit for bit. Listed in ``docs/reliability.md``.
"""

from __future__ import annotations

import ctypes
import math

import fmi_harness
import numpy as np
import pytest
from fmi_harness import DT, Family
from robustness_helpers import needs_fmu, status_of

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated  # noqa: E402
from fmu_instance import FMI_DISCARD, FMI_ERROR, FMI_OK, FMI_WARNING, OUTPUTS  # noqa: E402

MISUSE = Family("misuse")


def _case(name, expect):
    return MISUSE.case(name, expect)


def _errors_say(r, *parts) -> bool:
    return all(p in r["log"] for p in parts)


@_case(
    "doStep before setupExperiment",
    lambda r: (
        r["status"] == FMI_ERROR
        and _errors_say(r, "fmi2DoStep called in the instantiated phase", "after fmi2ExitInitializationMode")
    ),
)
def before_setup(ctx):
    inst = ctx.fresh(setup=False)
    status = inst.raw("fmi2DoStep", 0.0, DT, 1)
    inst.fmu.freeInstance()
    return {"status": status, "log": inst.errors()}


@_case(
    "doStep in initialization mode",
    lambda r: (
        r["status"] == FMI_ERROR
        and r["then_runs"]
        and _errors_say(r, "fmi2DoStep called in the initialization phase")
    ),
)
def in_initialization(ctx):
    inst = ctx.fresh(initialize=False)
    status = inst.raw("fmi2DoStep", 0.0, DT, 1)
    inst.fmu.exitInitializationMode()
    return {"status": status, "log": inst.errors(), "then_runs": ctx.same_as_reference(inst)}


@_case(
    "exitInitializationMode twice",
    lambda r: (
        r["status"] == FMI_ERROR
        and r["then_runs"]
        and _errors_say(r, "fmi2ExitInitializationMode called in the step phase")
    ),
)
def exit_twice(ctx):
    inst = ctx.fresh()
    status = inst.raw("fmi2ExitInitializationMode")
    return {"status": status, "log": inst.errors(), "then_runs": ctx.same_as_reference(inst)}


@_case(
    "enterInitializationMode twice, then the initialization goes on",
    lambda r: (
        r["status"] == FMI_ERROR
        and r["then_runs"]
        and _errors_say(r, "EnterInitializationMode called in the initialization phase")
    ),
)
def enter_twice(ctx):
    inst = ctx.fresh(initialize=False)
    status = inst.raw("fmi2EnterInitializationMode")
    inst.fmu.exitInitializationMode()
    return {"status": status, "log": inst.errors(), "then_runs": ctx.same_as_reference(inst)}


@_case(
    "enterInitializationMode after initialization",
    lambda r: (
        r["status"] == FMI_ERROR
        and r["then_runs"]
        and _errors_say(r, "fmi2EnterInitializationMode called in the step phase")
    ),
)
def enter_after_init(ctx):
    inst = ctx.fresh()
    status = inst.raw("fmi2EnterInitializationMode")
    return {"status": status, "log": inst.errors(), "then_runs": ctx.same_as_reference(inst)}


@_case(
    "setupExperiment after enterInitializationMode and after initialization",
    lambda r: (
        r["statuses"] == [FMI_ERROR, FMI_ERROR]
        and r["then_runs"]
        and _errors_say(r, "fmi2SetupExperiment called in the step phase")
    ),
)
def setup_late(ctx):
    inst = ctx.fresh(initialize=False)
    statuses = [inst.raw("fmi2SetupExperiment", 0, 0.0, 5.0, 0, 0.0)]
    inst.fmu.exitInitializationMode()
    statuses.append(inst.raw("fmi2SetupExperiment", 0, 0.0, 7.0, 0, 0.0))  # the start time stays 0
    return {"statuses": statuses, "log": inst.errors(), "then_runs": ctx.same_as_reference(inst)}


@_case(
    "setupExperiment with a NaN start time",
    lambda r: r["status"] == FMI_ERROR and _errors_say(r, "start time must be finite"),
)
def nan_start_time(ctx):
    inst = ctx.fresh(setup=False)
    status = inst.raw("fmi2SetupExperiment", 0, 0.0, math.nan, 0, 0.0)
    inst.fmu.freeInstance()
    return {"status": status, "log": inst.errors()}


@_case(
    "doStep with a bad step size or communication point",
    lambda r: (
        r["statuses"] == [FMI_ERROR] * 8
        and r["then_runs"]
        and _errors_say(r, "must be positive and finite", "point must be finite")
    ),
)
def bad_steps(ctx):
    inst = ctx.fresh()
    inst.run(DT, 10)
    sizes = (-DT, 0.0, -0.0, -math.inf, math.inf, math.nan)
    statuses = [inst.raw("fmi2DoStep", inst.t, h, 1) for h in sizes]
    statuses += [inst.raw("fmi2DoStep", t, DT, 1) for t in (math.nan, math.inf)]
    return {"statuses": statuses, "log": inst.errors(), "then_runs": ctx.same_as_reference(inst, 10)}


@_case("doStep with a tiny step", lambda r: r["status"] == FMI_OK and r["finite"])
def tiny_step(ctx):
    inst = ctx.fresh()
    status = inst.raw("fmi2DoStep", 0.0, 1e-300, 1)
    out = inst.get(*OUTPUTS)
    inst.close()
    return {"status": status, "finite": bool(np.all(np.isfinite(out)))}


@_case(
    "doStep at a wrong communication point",
    lambda r: r["status"] == FMI_WARNING and r["equal"] and "continuing from the FMU's state" in r["warning"],
)
def wrong_communication_point(ctx):
    inst = ctx.fresh()
    status = inst.raw("fmi2DoStep", 123.0, DT, 1)
    inst.t = DT
    rest = inst.run(DT, fmi_harness.REFERENCE_STEPS - 1)
    warning = inst.log(FMI_WARNING)
    inst.close()
    return {"status": status, "warning": warning, "equal": bool(np.array_equal(rest, ctx.reference[1:]))}


# n_chord, n_modes read back 40, 0 (n_modes = 0: the automatic R; the R used is logged)
@_case(
    "fixed parameters set after initialization",
    lambda r: (
        set(r["statuses"].values()) == {FMI_ERROR}
        and r["same_value"] == FMI_OK
        and r["ints"] == [40, 0]
        and r["then_runs"]
        and _errors_say(r, "n_chord is a fixed parameter and cannot be changed after initialization")
    ),
)
def fixed_after_init(ctx):
    inst = ctx.fresh()
    inst.run(DT, 10)
    changes = (("mu", 50.0), ("alpha0", 0.0), ("max_step", 0.5), ("n_chord", 20), ("n_modes", 10))
    statuses = {n: status_of(lambda n=n, v=v: inst.set(**{n: v})) for n, v in changes}
    statuses["static_correction"] = status_of(lambda: inst.set(static_correction=False))
    same = status_of(lambda: inst.set(mu=100.0, n_chord=40, static_correction=True))
    ints = inst.fmu.getInteger(inst.vr("n_chord", "n_modes"))
    return {
        "statuses": statuses,
        "same_value": same,
        "ints": ints,
        "log": inst.errors(),
        "then_runs": ctx.same_as_reference(inst, 10),
    }


@_case(
    "terminate twice, then step, set and exit",
    lambda r: (
        r["terminate"] == [FMI_OK, FMI_ERROR]
        and r["others"] == [FMI_ERROR] * 3
        and r["kept"]
        and _errors_say(r, "fmi2Terminate called in the terminated phase", "DoStep called in the terminated")
    ),
)
def terminate_twice(ctx):
    inst = ctx.fresh()
    last = inst.run(DT, 10)[-1]
    terminate = [inst.raw("fmi2Terminate"), inst.raw("fmi2Terminate")]
    others = [
        inst.raw("fmi2DoStep", inst.t, DT, 1),
        status_of(lambda: inst.set(U=2.0)),
        inst.raw("fmi2ExitInitializationMode"),
    ]
    kept = bool(np.array_equal(inst.get(*OUTPUTS), last))
    inst.fmu.freeInstance()
    return {"terminate": terminate, "others": others, "kept": kept, "log": inst.errors()}


@_case(
    "the calls after a discarded step",
    lambda r: (
        r["discard"] == FMI_DISCARD
        and r["terminated"]
        and r["get"] == FMI_OK
        and r["refused"] == [FMI_ERROR, FMI_ERROR]
        and r["terminate"] == FMI_OK
        and _errors_say(r, "fmi2DoStep called in the failed phase", "fmi2SetReal called in the failed phase")
    ),
)
def after_discard(ctx):
    inst = ctx.fresh(start_values={"alpha_s": 0.0, "eta_k": 0.0, "U": 10.0})
    discard = status_of(lambda: inst.run(0.5, 400))
    terminated = bool(inst.fmu.getBooleanStatus(fmi2Terminated))
    last = inst.fmu.getRealStatus(fmi2LastSuccessfulTime)
    get = status_of(lambda: inst.get(*OUTPUTS))
    refused = [inst.raw("fmi2DoStep", inst.t, 0.5, 1), status_of(lambda: inst.set(moment_ext=0.1))]
    terminate = inst.raw("fmi2Terminate")
    inst.fmu.freeInstance()
    return {
        "discard": discard,
        "terminated": terminated,
        "last": last,
        "get": get,
        "refused": refused,
        "terminate": terminate,
        "log": inst.errors(),
    }


@_case(
    "reset after a discarded step",
    lambda r: r["discard"] == FMI_DISCARD and r["status"] == FMI_OK and r["then_runs"],
)
def reset_after_discard(ctx):
    inst = ctx.fresh(start_values={"alpha_s": 0.0, "eta_k": 0.0, "U": 10.0})
    discard = status_of(lambda: inst.run(0.5, 400))
    status = inst.raw("fmi2Reset")
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.fmu.exitInitializationMode()
    return {"discard": discard, "status": status, "then_runs": ctx.same_as_reference(inst)}


@_case(
    "get before initialization mode, and set of a tunable parameter after terminate",
    lambda r: (
        r["statuses"] == [FMI_ERROR, FMI_ERROR]
        and _errors_say(r, "GetReal called in the instantiated phase", "SetReal called in the terminated")
    ),
)
def get_too_early_set_too_late(ctx):
    inst = ctx.fresh(setup=False)
    statuses = [status_of(lambda: inst.get("alpha"))]
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.fmu.exitInitializationMode()
    inst.fmu.terminate()
    statuses.append(status_of(lambda: inst.set(U=2.0)))
    inst.fmu.freeInstance()
    return {"statuses": statuses, "log": inst.errors()}


@_case(
    "setDebugLogging with a category the FMU does not declare",
    lambda r: (
        r["status"] == FMI_ERROR
        and r["then_runs"]
        and _errors_say(r, "'logEvents' is not a log category of this FMU", "logInfo")
    ),
)
def unknown_category(ctx):
    inst = ctx.fresh()
    categories = (ctypes.c_char_p * 2)(b"logAll", b"logEvents")
    status = inst.raw("fmi2SetDebugLogging", 1, 2, categories)
    return {"status": status, "log": inst.errors(), "then_runs": ctx.same_as_reference(inst)}


@_case(
    "setFMUstate from an instance with another lattice",
    lambda r: (
        r["running"] == FMI_ERROR
        and r["fresh"] == FMI_OK
        and r["n_chord"] == 20
        and r["equal"]
        and r["equal_serialized"]
        and _errors_say(r, "differs from this instance's fixed parameter")
    ),
)
def foreign_lattice_state(ctx):
    src = ctx.fresh(name="src", start_values={"n_chord": 20, "n_wake": 100, "n_modes": 12})
    src.run(DT, 100)
    state = src.fmu.getFMUstate()
    blob = src.fmu.serializeFMUstate(state)
    cont = src.run(DT, 50)
    dst = ctx.fresh(name="dst")  # running: its fixed parameters are the defaults
    dst.run(DT, 10)
    running = dst.raw("fmi2SetFMUstate", state)
    log = dst.errors()
    dst.close()
    fresh = ctx.fresh(name="fresh", initialize=False)  # before initialization: it can take them
    status = fresh.raw("fmi2SetFMUstate", state)
    n_chord = fresh.fmu.getInteger(fresh.vr("n_chord"))[0]
    fresh.t = 100 * DT
    equal = bool(np.array_equal(fresh.run(DT, 50), cont))
    other = ctx.fresh(name="other", initialize=False)
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(blob))
    other.t = 100 * DT
    equal_ser = bool(np.array_equal(other.run(DT, 50), cont))
    for inst in (src, fresh, other):
        inst.close()
    return {
        "running": running,
        "fresh": status,
        "n_chord": n_chord,
        "equal": equal,
        "equal_serialized": equal_ser,
        "log": log,
    }


@_case("setFMUstate with a state of a freed instance", lambda r: r["status"] == FMI_OK and r["then_runs"])
def state_of_freed_instance(ctx):
    src = ctx.fresh(name="src")
    src.run(DT, 10)
    state = src.fmu.getFMUstate()
    src.close()
    dst = ctx.fresh(name="dst")
    status = dst.raw("fmi2SetFMUstate", state)
    return {"status": status, "then_runs": ctx.same_as_reference(dst, 10)}


@_case(
    "a state from initialization mode restored after a run",
    lambda r: r["status"] == FMI_OK and r["exit"] == FMI_OK and r["then_runs"],
)
def pre_init_state_after_a_run(ctx):
    inst = ctx.fresh(initialize=False)
    state = inst.fmu.getFMUstate()  # in initialization mode, no model yet
    inst.fmu.exitInitializationMode()
    inst.run(DT, 30)
    status = inst.raw("fmi2SetFMUstate", state)
    exit_ = inst.raw("fmi2ExitInitializationMode")
    return {"status": status, "exit": exit_, "then_runs": ctx.same_as_reference(inst)}


@_case("NULL instance", lambda r: set(r["statuses"]) == {FMI_ERROR})
def null_instance(ctx):
    vr, val, state = (ctypes.c_uint * 1)(0), (ctypes.c_double * 1)(0.0), ctypes.c_void_p()
    null = ctypes.c_void_p()
    statuses = [
        ctx.status("fmi2DoStep", null, ctypes.c_double(0.0), ctypes.c_double(DT), ctypes.c_int(1)),
        ctx.status("fmi2ExitInitializationMode", null),
        ctx.status("fmi2Terminate", null),
        ctx.status("fmi2Reset", null),
        ctx.status("fmi2GetReal", null, vr, ctypes.c_size_t(1), val),
        ctx.status("fmi2SetReal", null, vr, ctypes.c_size_t(1), val),
        ctx.status("fmi2GetFMUstate", null, ctypes.pointer(state)),
    ]
    ctx.call("fmi2FreeInstance", None, null)
    return {"statuses": statuses}


@_case(
    "wrong variable access",
    lambda r: (
        set(r["statuses"].values()) == {FMI_ERROR}
        and r["then_runs"]
        and _errors_say(
            r,
            "alpha is an output and cannot be set",
            "no variable has value reference 9999",
            "reserved by the FMU",
            "U_L is a calculated parameter and cannot be set",
        )
    ),
)
def wrong_variables(ctx):
    inst = ctx.fresh()
    statuses = {
        "set output": status_of(lambda: inst.set(alpha=0.1)),
        "set calculated parameter": status_of(lambda: inst.set(U_L=5.0)),
        "get unknown vr": status_of(lambda: inst.fmu.getReal([9999])),
        "set unknown vr": status_of(lambda: inst.fmu.setReal([9999], [1.0])),
        "Real of an Integer": status_of(lambda: inst.fmu.getReal(inst.vr("n_chord"))),
        "Integer of a Real": status_of(lambda: inst.fmu.getInteger(inst.vr("mu"))),
        "setString": status_of(lambda: inst.fmu.setString([0], ["x"])),
        # the front's reserved reference with a made-up address: refused, nothing written
        "setString of the channel": status_of(lambda: inst.fmu.setString([0x7FFF0002], ["4096"])),
    }
    return {"statuses": statuses, "log": inst.errors(), "then_runs": ctx.same_as_reference(inst)}


@_case("freeInstance without terminate, 50 states not freed", lambda r: r["states"] == 50)
def free_without_terminate(ctx):
    inst = ctx.fresh()
    inst.run(DT, 5)
    states = [inst.fmu.getFMUstate() for _ in range(50)]  # never freed by the host
    inst.fmu.freeInstance()
    return {"states": len(states)}


@pytest.fixture(scope="module")
def misuse_run(fmu_path):
    return fmi_harness.run_family(__name__, "MISUSE", fmu_path)


@needs_fmu
@pytest.mark.parametrize("name", list(MISUSE.cases))
def test_fmi_misuse(name, misuse_run):
    fmi_harness.check(name, MISUSE, misuse_run)


@needs_fmu
def test_the_misuse_family_process_survives_to_the_end(misuse_run):
    proc, records = misuse_run
    assert proc.returncode == 0 and proc.stdout.rstrip().endswith("DONE"), proc.stderr[-3000:]
    assert set(records) == set(MISUSE.cases)
