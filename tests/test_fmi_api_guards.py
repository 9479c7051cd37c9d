"""The FMI API called as a careless C host would: NULL arrays and pointers, wrong sizes, unknown and
freed instances and FMU states, huge steps. Each case runs in a process of its own
(``tests/fmi_harness.py``); each must return fmi2Error (or what FMI 2.0 prescribes) with a message,
never crash or hang, and leave the instance usable. Listed in ``docs/reliability.md``.
"""

from __future__ import annotations

import ctypes
import time
from ctypes import POINTER, byref, c_char, c_double, c_int, c_size_t, c_uint, c_void_p

import fmi_harness
import pytest
from fmi_harness import Family
from robustness_helpers import needs_fmu

pytest.importorskip("fmpy")

OK, DISCARD, ERROR = 0, 2, 3
GUARDS = Family("guards")
NULL_VR, NULL_REAL = POINTER(c_uint)(), POINTER(c_double)()


def _started(ctx, steps: int = 1):
    """A default instance after ``steps`` steps of the reference run, and its component."""
    inst = ctx.fresh()
    inst.run(fmi_harness.DT, steps)
    return inst, c_void_p(inst.fmu.component)


def _vr(ctx, *names):
    return (c_uint * len(names))(*(ctx.vr[n] for n in names))


def _result(inst, ctx, steps: int = 1, **values) -> dict:
    """The case's result: its values, the instance's errors and whether it goes on exactly."""
    values.update(log=inst.errors(), then_runs=ctx.same_as_reference(inst, steps))
    inst.close()
    return values


def _refused(*parts):
    """fmi2Error for every status, each message part in the log, and the run goes on."""
    return lambda r: set(r["statuses"]) == {ERROR} and all(p in r["log"] for p in parts) and r["then_runs"]


# -- NULL arrays and pointers -------------------------------------------------------------


@GUARDS.case("NULL arrays of the get/set functions, after a step", _refused("is NULL but has 1 elements"))
def null_arrays(ctx):
    inst, c = _started(ctx)
    vr, real, integer = _vr(ctx, "alpha"), (c_double * 1)(), (c_int * 1)()
    statuses = [
        ctx.status("fmi2GetReal", c, NULL_VR, c_size_t(1), real),  # the served-from-memory path
        ctx.status("fmi2GetReal", c, vr, c_size_t(1), NULL_REAL),
        ctx.status("fmi2SetReal", c, _vr(ctx, "moment_ext"), c_size_t(1), NULL_REAL),
        ctx.status("fmi2GetInteger", c, NULL_VR, c_size_t(1), integer),
        ctx.status("fmi2GetBoolean", c, NULL_VR, c_size_t(1), integer),
        ctx.status("fmi2SetInteger", c, NULL_VR, c_size_t(1), integer),
    ]
    return _result(inst, ctx, statuses=statuses)


@GUARDS.case("nvr = 0 with NULL arrays does nothing", lambda r: set(r["statuses"]) == {OK} and r["then_runs"])
def empty_calls(ctx):
    inst, c = _started(ctx)
    statuses = [
        ctx.status("fmi2GetReal", c, NULL_VR, c_size_t(0), NULL_REAL),
        ctx.status("fmi2SetReal", c, NULL_VR, c_size_t(0), NULL_REAL),
    ]
    return _result(inst, ctx, statuses=statuses)


@GUARDS.case(
    "a reserved value reference (the front's probe, the channel) from the importer",
    _refused("no variable has value reference 2147418115", "reserved by the FMU"),
)
def reserved_references(ctx):
    inst, c = _started(ctx)
    probe, integer = (c_uint * 1)(0x7FFF0003), (c_int * 1)()
    channel, text = (c_uint * 1)(0x7FFF0002), (ctypes.c_char_p * 1)(b"4096")
    statuses = [
        ctx.status("fmi2GetInteger", c, probe, c_size_t(1), integer),
        ctx.status("fmi2SetString", c, channel, c_size_t(1), text),
    ]
    return _result(inst, ctx, statuses=statuses)


@GUARDS.case("NULL pointer arguments of the state and status functions", _refused("the argument"))
def null_pointers(ctx):
    inst, c = _started(ctx)
    state, size, real, boolean = c_void_p(), c_size_t(), c_double(), c_int()
    inst.fmu.fmi2GetFMUstate(inst.fmu.component, byref(state))
    statuses = [
        ctx.status("fmi2GetFMUstate", c, POINTER(c_void_p)()),
        ctx.status("fmi2FreeFMUstate", c, POINTER(c_void_p)()),
        ctx.status("fmi2SerializedFMUstateSize", c, state, POINTER(c_size_t)()),
        ctx.status("fmi2SerializeFMUstate", c, state, POINTER(c_char)(), c_size_t(10)),
        ctx.status("fmi2DeSerializeFMUstate", c, POINTER(c_char)(), c_size_t(10), POINTER(c_void_p)()),
        ctx.status("fmi2DeSerializeFMUstate", c, (c_char * 64)(), c_size_t(64), POINTER(c_void_p)()),
        ctx.status("fmi2GetRealStatus", c, c_int(2), POINTER(c_double)()),
        ctx.status("fmi2GetBooleanStatus", c, c_int(3), POINTER(c_int)()),
    ]
    del size, real, boolean
    inst.fmu.freeFMUstate(state)
    return _result(inst, ctx, statuses=statuses)


# -- FMU states: unknown, freed, sizes ------------------------------------------------------


@GUARDS.case(
    "freeFMUstate sets the pointer to NULL, a second free and a freed state are refused",
    lambda r: (
        r["first"] == OK
        and r["nulled"]
        and r["null_again"] == OK
        and set(r["statuses"]) == {ERROR}
        and "is not an FMU state of this FMU" in r["log"]
        and r["then_runs"]
    ),
)
def free_twice(ctx):
    inst, c = _started(ctx)
    state = c_void_p()
    inst.fmu.fmi2GetFMUstate(inst.fmu.component, byref(state))
    stale = c_void_p(state.value)
    first = ctx.status("fmi2FreeFMUstate", c, POINTER(c_void_p)(state))
    nulled = state.value is None
    null_again = ctx.status("fmi2FreeFMUstate", c, POINTER(c_void_p)(state))  # *state == NULL: ignored
    size = c_size_t()
    statuses = [
        ctx.status("fmi2FreeFMUstate", c, POINTER(c_void_p)(c_void_p(stale.value))),
        ctx.status("fmi2SetFMUstate", c, stale),
        ctx.status("fmi2SerializedFMUstateSize", c, stale, POINTER(c_size_t)(size)),
    ]
    return _result(inst, ctx, first=first, nulled=nulled, null_again=null_again, statuses=statuses)


@GUARDS.case("setFMUstate with NULL or a made-up pointer", _refused("is not an FMU state of this FMU"))
def made_up_states(ctx):
    inst, c = _started(ctx)
    junk = (c_char * 256)()
    statuses = [
        ctx.status("fmi2SetFMUstate", c, c_void_p()),
        ctx.status("fmi2SetFMUstate", c, c_void_p(ctypes.addressof(junk))),
        ctx.status("fmi2SetFMUstate", c, c_void_p(id(ctx))),  # a Python object, not a state
    ]
    return _result(inst, ctx, statuses=statuses)


@GUARDS.case(
    "serializeFMUstate into a buffer smaller, equal and larger than the state",
    lambda r: (
        r["small"] == ERROR
        and r["untouched"]
        and r["exact"] == OK
        and r["large"] == OK
        and r["tail_untouched"]
        and r["same_bytes"]
        and "smaller than the state" in r["log"]
        and r["then_runs"]
    ),
)
def serialize_sizes(ctx):
    inst, c = _started(ctx)
    state, size = c_void_p(), c_size_t()
    inst.fmu.fmi2GetFMUstate(inst.fmu.component, byref(state))
    ctx.status("fmi2SerializedFMUstateSize", c, state, POINTER(c_size_t)(size))
    n = size.value
    small = (c_char * n)(*([b"\x7f"] * n))
    r_small = ctx.status("fmi2SerializeFMUstate", c, state, small, c_size_t(n - 1))
    exact, large = (c_char * n)(), (c_char * (n + 64))(*([b"\x7f"] * (n + 64)))
    r_exact = ctx.status("fmi2SerializeFMUstate", c, state, exact, c_size_t(n))
    r_large = ctx.status("fmi2SerializeFMUstate", c, state, large, c_size_t(n + 64))
    inst.fmu.freeFMUstate(state)
    return _result(
        inst,
        ctx,
        small=r_small,
        untouched=bytes(small) == b"\x7f" * n,
        exact=r_exact,
        large=r_large,
        tail_untouched=bytes(large)[n:] == b"\x7f" * 64,
        same_bytes=bytes(large)[:n] == bytes(exact),
    )


@GUARDS.case(
    "deSerializeFMUstate of a 64-byte buffer declared as 2^31, 2^40, 2^63 and SIZE_MAX bytes",
    _refused("larger than any serialized state of this instance"),
)
def huge_declared_sizes(ctx):
    inst, c = _started(ctx)
    buf, state = (c_char * 64)(), c_void_p()
    sizes = (2**31, 2**40, 2**63, 2**64 - 1, 256 * 2**20)
    out = POINTER(c_void_p)(state)
    statuses = [ctx.status("fmi2DeSerializeFMUstate", c, buf, c_size_t(s), out) for s in sizes]
    return _result(inst, ctx, statuses=statuses)


@GUARDS.case(
    "getFMUstate over a previous state frees it (the old pointer is refused afterwards)",
    lambda r: r["get"] == [OK, OK] and r["changed"] and r["old_refused"] == ERROR and r["then_runs"],
)
def get_state_over_a_state(ctx):
    inst, c = _started(ctx)
    state = c_void_p()
    first = ctx.status("fmi2GetFMUstate", c, POINTER(c_void_p)(state))
    old = c_void_p(state.value)
    second = ctx.status("fmi2GetFMUstate", c, POINTER(c_void_p)(state))
    changed = state.value != old.value
    old_refused = ctx.status("fmi2SetFMUstate", c, old)
    inst.fmu.freeFMUstate(state)
    return _result(inst, ctx, get=[first, second], changed=changed, old_refused=old_refused)


# -- instances: freed and made up -------------------------------------------------------------


@GUARDS.case(
    "calls on a freed instance, and freeing it twice",
    lambda r: set(r["statuses"]) == {ERROR} and r["value_untouched"],
)
def freed_instance(ctx):
    inst, c = _started(ctx)
    inst.fmu.terminate()
    inst.fmu.freeInstance()
    real = (c_double * 1)(-123.0)
    vr = _vr(ctx, "alpha")
    statuses = [
        ctx.status("fmi2DoStep", c, c_double(0.05), c_double(0.05), c_int(1)),
        ctx.status("fmi2Terminate", c),
        ctx.status("fmi2GetReal", c, vr, c_size_t(1), real),
        ctx.status("fmi2SetReal", c, _vr(ctx, "moment_ext"), c_size_t(1), real),
        ctx.status("fmi2Reset", c),
    ]
    ctx.call("fmi2FreeInstance", None, c)  # a second free: nothing
    return {"statuses": statuses, "value_untouched": real[0] == -123.0}


@GUARDS.case("calls on made-up instance pointers", lambda r: set(r["statuses"]) == {ERROR})
def made_up_instances(ctx):
    junk = (c_char * 4096)()
    statuses = []
    for c in (c_void_p(ctypes.addressof(junk)), c_void_p(id(ctx)), c_void_p(1)):
        statuses += [
            ctx.status("fmi2DoStep", c, c_double(0.0), c_double(0.05), c_int(1)),
            ctx.status("fmi2GetReal", c, _vr(ctx, "alpha"), c_size_t(1), (c_double * 1)()),
            ctx.status("fmi2SetDebugLogging", c, c_int(1), c_size_t(0), POINTER(ctypes.c_char_p)()),
        ]
        ctx.call("fmi2FreeInstance", None, c)
    return {"statuses": statuses}


# -- steps and unsupported functions ---------------------------------------------------------


@GUARDS.case(
    "a huge communication step is refused at once, a long one is taken",
    lambda r: (
        r["huge"] == [ERROR, ERROR]
        and r["seconds"] < 5.0
        and r["long"] == OK
        and "at most 100000" in r["log"]
        and r["then_runs"]
    ),
)
def huge_step(ctx):
    inst, c = _started(ctx)
    t0 = time.perf_counter()
    huge = [ctx.status("fmi2DoStep", c, c_double(0.05), c_double(h), c_int(1)) for h in (1e9, 1e300)]
    seconds = time.perf_counter() - t0
    result = _result(inst, ctx, huge=huge, seconds=seconds)
    other = ctx.fresh()
    result["long"] = other.raw("fmi2DoStep", 0.0, 1e3, 1)  # 10^4 internal steps of 0.1
    other.close()
    return result


@GUARDS.case(
    "fmi2CancelStep, output derivatives, directional derivatives",
    _refused("no step to cancel", "maxOutputDerivativeOrder = 0", "providesDirectionalDerivative = false"),
)
def unsupported(ctx):
    inst, c = _started(ctx)
    vr, one, real = _vr(ctx, "gust"), (c_int * 1)(1), (c_double * 1)(0.1)
    out = _vr(ctx, "lift")
    statuses = [
        ctx.status("fmi2CancelStep", c),
        ctx.status("fmi2GetRealOutputDerivatives", c, out, c_size_t(1), one, real),
        ctx.status("fmi2GetDirectionalDerivative", c, out, c_size_t(1), vr, c_size_t(1), real, real),
    ]
    return _result(inst, ctx, statuses=statuses)


@GUARDS.case(
    "fmi2SetRealInputDerivatives: NULL arrays, unknown value references, non-inputs, orders other "
    "than 1, a non-finite derivative, after termination",
    _refused(
        "the array vr is NULL",
        "the array order is NULL",
        "the array value is NULL",
        "no variable has value reference 99999",
        "lift is not an input",
        "mu is not an input",
        "order 2 of gust is not valid",
        "order 0 of force_ext is not valid",
        "the derivative of gust must be finite",
        "called in the terminated phase",
    ),
)
def input_derivative_guards(ctx):
    inst, c = _started(ctx)
    one, two, zero = (c_int * 1)(1), (c_int * 1)(2), (c_int * 1)(0)
    real, nan = (c_double * 1)(0.1), (c_double * 1)(float("nan"))
    gust, n1 = _vr(ctx, "gust"), c_size_t(1)
    call = "fmi2SetRealInputDerivatives"
    statuses = [
        ctx.status(call, c, POINTER(c_uint)(), n1, one, real),
        ctx.status(call, c, gust, n1, POINTER(c_int)(), real),
        ctx.status(call, c, gust, n1, one, POINTER(c_double)()),
        ctx.status(call, c, (c_uint * 1)(99999), n1, one, real),
        ctx.status(call, c, _vr(ctx, "lift"), n1, one, real),
        ctx.status(call, c, _vr(ctx, "mu"), n1, one, real),
        ctx.status(call, c, gust, n1, two, real),
        ctx.status(call, c, _vr(ctx, "force_ext"), n1, zero, real),
        ctx.status(call, c, gust, n1, one, nan),
    ]
    result = _result(inst, ctx, statuses=statuses)  # each refused call left the run as it was
    other = ctx.fresh()
    other.fmu.terminate()
    result["statuses"].append(other.raw(call, gust, n1, one, real))
    result["log"] += other.errors()
    other.fmu.freeInstance()  # (terminated already)
    return result


@GUARDS.case(
    "status queries: the kinds this FMU has, and fmi2Discard for the others",
    lambda r: (
        r["kinds"] == [OK, OK, DISCARD, DISCARD, DISCARD]
        and abs(r["last"] - r["t"]) < 1e-12
        and r["terminated"] == 0
        and r["then_runs"]
    ),
)
def status_kinds(ctx):
    inst, c = _started(ctx, 3)
    real, boolean, status, integer = c_double(), c_int(7), c_int(), c_int()
    kinds = [
        ctx.status("fmi2GetRealStatus", c, c_int(2), POINTER(c_double)(real)),  # fmi2LastSuccessfulTime
        ctx.status("fmi2GetBooleanStatus", c, c_int(3), POINTER(c_int)(boolean)),  # fmi2Terminated
        ctx.status("fmi2GetStatus", c, c_int(0), POINTER(c_int)(status)),  # fmi2DoStepStatus
        ctx.status("fmi2GetIntegerStatus", c, c_int(0), POINTER(c_int)(integer)),
        ctx.status("fmi2GetStringStatus", c, c_int(0), POINTER(ctypes.c_char_p)(ctypes.c_char_p())),
    ]
    return _result(inst, ctx, 3, kinds=kinds, last=real.value, t=3 * fmi_harness.DT, terminated=boolean.value)


@pytest.fixture(scope="module")
def guards_run(fmu_path):
    return fmi_harness.run_family(__name__, "GUARDS", fmu_path)


@needs_fmu
@pytest.mark.parametrize("name", list(GUARDS.cases))
def test_fmi_guard(name, guards_run):
    fmi_harness.check(name, GUARDS, guards_run)


@needs_fmu
def test_the_guards_family_process_survives_to_the_end(guards_run):
    proc, records = guards_run
    assert proc.returncode == 0 and proc.stdout.rstrip().endswith("DONE"), proc.stderr[-3000:]
    assert set(records) == set(GUARDS.cases)
