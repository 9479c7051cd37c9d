"""Misuse from the plain C host (``tests/c_host``), each case in a forked child of one host process
(the host's ``fork`` block): calls out of FMI 2.0's sequence, NULL arguments, wrong sizes, made-up
and stale pointers, huge steps. Each must return fmi2Error (not fmi2Fatal, not a crash, not a
hang) with the cause in the log; terminate and free then still work, and after all cases a
fresh instance in the parent process runs as in a process of its own.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from c_host_support import ALPHA0, CC, DT, ERROR, Fmu, HostRun, outputs_of, run_host, single_run

pytest.importorskip("fmpy")

pytestmark = [pytest.mark.skipif(CC is None, reason="no C compiler (cc) to build the C FMI host")]
NOT_A_STATE = "is not an FMU state of this FMU"
#: seconds a case's child may take before it counts as hung (a case takes ~0.1-1 s here)
CASE_SECONDS = 60


@dataclass
class Misuse:
    """One misuse case: script lines (after instantiation), the tagged calls that must return
    fmi2Error, and the text the instance's logged error must contain (None: nothing to log to)."""

    lines: list
    tags: list
    message: str | None


def airfoil_misuse(a: Fmu) -> dict:
    """The cases of test_fmi_misuse.py's FMI misuse table (through fmpy there), from C. Each is
    run in its own instance slot ``{slot}``; the instance is named after the case."""
    s = "{slot}"
    init = [f"setup {s} 0", f"enter {s}", f"exit {s}"]
    dt = repr(DT)
    alpha = a.vr["alpha"]
    return {
        "unknown-vr-get": Misuse(
            [*init, f"@get getr {s} 9999"], ["get"], "no variable has value reference 9999"
        ),
        "unknown-vr-set": Misuse(
            [*init, f"@set setr {s} 9999 1.0"], ["set"], "no variable has value reference 9999"
        ),
        "set-an-output": Misuse(
            [*init, f"@set setr {s} {a.vr['alpha']} 0.1"], ["set"], "alpha is an output and cannot be set"
        ),
        "real-of-an-integer": Misuse(
            [*init, f"@get getr {s} {a.vr['n_chord']}"], ["get"], f"value reference {a.vr['n_chord']}"
        ),
        "mu-zero": Misuse(
            [f"setup {s} 0", f"enter {s}", f"@set setr {s} {a.vr['mu']} 0.0", f"@exit exit {s}"],
            ["set|exit"],
            "mu = 0 is outside its valid range (0, inf)",
        ),
        "U-negative": Misuse(
            [f"setup {s} 0", f"enter {s}", f"@set setr {s} {a.vr['U']} -1.0", f"@exit exit {s}"],
            ["set|exit"],
            "U = -1 is outside its valid range (0, 1000]",
        ),
        "n_modes-splits-a-pair": Misuse(
            [f"setup {s} 0", f"enter {s}", f"@set seti {s} {a.vr['n_modes']} 3", f"@exit exit {s}"],
            ["set|exit"],
            "n_modes = 3 splits a complex-conjugate pair of aerodynamic modes; use 2 or 4",
        ),
        "relaxation-one": Misuse(
            [f"setup {s} 0", f"enter {s}", f"@set setr {s} {a.vr['relaxation']} 1.0", f"@exit exit {s}"],
            ["set|exit"],
            "relaxation = 1 is outside its valid range [0, 1)",
        ),
        "alpha0-too-large": Misuse(
            [f"setup {s} 0", f"enter {s}", f"@set setr {s} {a.vr['alpha0']} 1.05", f"@exit exit {s}"],
            ["set|exit"],
            "alpha0 = 1.05 is outside its valid range",
        ),
        "doStep-before-setup": Misuse([f"@step step {s} 0 {dt}"], ["step"], "instantiated phase"),
        "doStep-in-initialization": Misuse(
            [f"setup {s} 0", f"enter {s}", f"@step step {s} 0 {dt}"], ["step"], "initialization phase"
        ),
        "exit-twice": Misuse([*init, f"@exit2 exit {s}"], ["exit2"], "called in the step phase"),
        "bad-step-sizes": Misuse(
            [*init, *(f"@step{k} step {s} 0 {x}" for k, x in enumerate((-DT, 0.0, "nan", "inf", "-inf")))],
            [f"step{k}" for k in range(5)],
            "must be positive and finite",
        ),
        "fixed-mu-after-init": Misuse(
            [*init, f"@set setr {s} {a.vr['mu']} 50.0"],
            ["set"],
            "mu is a fixed parameter and cannot be changed after initialization",
        ),
        "fixed-n_chord-after-init": Misuse(
            [*init, f"@set seti {s} {a.vr['n_chord']} 20"],
            ["set"],
            "n_chord is a fixed parameter and cannot be changed after initialization",
        ),
        "fixed-static_correction-after-init": Misuse(
            [*init, f"@set setb {s} {a.vr['static_correction']} 0"],
            ["set"],
            "static_correction is a fixed parameter and cannot be changed after initialization",
        ),
        "doStep-after-terminate": Misuse(
            [*init, f"step {s} 0 {dt}", f"terminate {s}", f"@step step {s} {dt} {dt}"],
            ["step"],
            "fmi2DoStep called in the terminated phase",
        ),
        "nan-start-time": Misuse([f"@setup setup {s} nan"], ["setup"], "start time must be finite"),
        "flipped-state-bytes": Misuse(
            [*init, f"step {s} 0 {dt}", f"getstate {s} {s}", f"serialize {s} {s} {s}", f"flip {s}"]
            + [f"@deser deserialize {s} {s} {s}", f"@set setstate {s} {s}"],
            ["deser|set"],
            "damage check fails",
        ),
        "garbage-state-bytes": Misuse(
            [*init, f"text {s} not-a-state", f"@deser deserialize {s} {s} {s}", f"@set setstate {s} {s}"],
            ["deser|set"],
            "not a serialised AeroelasticAirfoil FMU state",
        ),
        # calls out of FMI 2.0's sequence
        "terminate-twice": Misuse(
            [*init, f"terminate {s}", f"@t2 terminate {s}"],
            ["t2"],
            "fmi2Terminate called in the terminated phase",
        ),
        "enter-twice": Misuse(
            [f"setup {s} 0", f"enter {s}", f"@e2 enter {s}"],
            ["e2"],
            "EnterInitializationMode called in the initialization phase",
        ),
        "setup-after-initialization": Misuse(
            [*init, f"@s2 setup {s} 5"], ["s2"], "fmi2SetupExperiment called in the step phase"
        ),
        "nan-communication-point": Misuse(
            [*init, f"@step step {s} nan {dt}"], ["step"], "communication point must be finite"
        ),
        "huge-step": Misuse([*init, f"@step step {s} 0 1e9"], ["step"], "at most 100000"),
        "cancel-step": Misuse([*init, f"@c cancel {s}"], ["c"], "no step to cancel"),
        "unknown-log-category": Misuse(
            [*init, f"@d debug {s} 1 logEvents"], ["d"], "is not a log category of this FMU"
        ),
        # NULL arguments and wrong sizes, after a step (the served-from-memory path)
        "getReal-null-value-after-a-step": Misuse(
            [*init, f"step {s} 0 {dt}", f"@g getr_nullvalue {s} {alpha}"], ["g"], "the array value is NULL"
        ),
        "getReal-null-vr-after-a-step": Misuse(
            [*init, f"step {s} 0 {dt}", f"@g getr_nullvr {s} 1"], ["g"], "the array vr is NULL"
        ),
        "freeFMUstate-null": Misuse([*init, f"@f freestate_null {s}"], ["f"], "argument FMUstate is NULL"),
        "setFMUstate-null": Misuse([*init, f"@f setstate_null {s}"], ["f"], NOT_A_STATE),
        "setFMUstate-made-up": Misuse([*init, f"@f setstate_junk {s}"], ["f"], NOT_A_STATE),
        "serializedSize-null": Misuse(
            [*init, f"getstate {s} {s}", f"@z size_null {s} {s}"], ["z"], "the argument size is NULL"
        ),
        "serialize-too-small": Misuse(
            [*init, f"getstate {s} {s}", f"@z serialize_short {s} {s}"], ["z"], "smaller than the state"
        ),
        "deSerialize-huge-sizes": Misuse(
            [*init, *(f"@d{k} deser_size {s} {n}" for k, n in enumerate((2**31, 2**40, 2**63, 2**64 - 1)))],
            [f"d{k}" for k in range(4)],
            "larger than any serialized state",
        ),
        # a freed instance: nothing to log to, fmi2Error and no crash
        "calls-after-free": Misuse(
            [*init, f"freekeep {s}", f"@step step {s} 0 {dt}", f"@t terminate {s}", f"@g getr {s} {alpha}"]
            + [f"freekeep {s}"],
            ["step", "t", "g"],
            None,
        ),
    }


def controller_misuse(c: Fmu) -> dict:
    s = "{slot}"
    init = [f"setup {s} 0", f"enter {s}", f"exit {s}"]
    return {
        "controller-unknown-vr-get": Misuse([*init, f"@get getr {s} 9999"], ["get"], "9999"),
        "controller-unknown-vr-set": Misuse([*init, f"@set setr {s} 9999 1.0"], ["set"], "9999"),
        "controller-zero-limit": Misuse(
            [f"setup {s} 0", f"enter {s}", f"@set setr {s} {c.vr['limit']} 0.0", f"@exit exit {s}"],
            ["set|exit"],
            "limit",
        ),
    }


def misuse_script(fmu: Fmu, lib: int, cases: dict, first_slot: int) -> list[str]:
    """Each case in a fork block: instantiate, the case, terminate, free (in the child)."""
    script = []
    for slot, (name, case) in enumerate(cases.items(), start=first_slot):
        script += [f"@{name} fork {CASE_SECONDS}", f'inst {slot} {lib} {name} cs {fmu.guid} "{fmu.uri}" 1']
        script += [line.replace("{slot}", str(slot)).replace("@", f"@{name}.", 1) for line in case.lines]
        if case.message is not None:
            script += [f"@{name}.terminate terminate {slot}", f"free {slot}"]
        script.append("end")
    return script


@pytest.fixture(scope="module")
def misuse_run(c_host, c_airfoil, c_controller, c_host_env, tmp_path_factory) -> HostRun:
    """All misuse cases in one host process, each in a forked child; then a fresh airfoil
    instance in the parent runs 20 steps."""
    a_cases, c_cases = airfoil_misuse(c_airfoil), controller_misuse(c_controller)
    script = [c_airfoil.load(0), c_controller.load(1)]
    script += misuse_script(c_airfoil, 0, a_cases, 1)
    script += misuse_script(c_controller, 1, c_cases, 1 + len(a_cases))
    script += [
        *c_airfoil.start(0, 0, "after-misuse", {"alpha0": ALPHA0}),
        f"@after run 0 {DT!r} 20 {outputs_of(c_airfoil)}",
    ]
    script += c_airfoil.stop(0)
    return run_host(c_host, script, c_host_env, tmp_path_factory.mktemp("misuse"))


_FAKE_NAMES = ("alpha", "n_chord", "mu", "U", "n_modes", "relaxation", "alpha0", "static_correction", "limit")


def _misuse_ids():
    fake = Fmu(Path("."), "x", "g", {n: 0 for n in _FAKE_NAMES}, {})
    return [*airfoil_misuse(fake), *controller_misuse(fake)]


@pytest.mark.parametrize("name", _misuse_ids())
def test_misuse_from_c_returns_fmi2error_with_a_logged_message_in_a_process_of_its_own(
    name, misuse_run, c_airfoil, c_controller
):
    """Each misuse returns fmi2Error (not fmi2Fatal, not a crash, not a hang) with the cause in the
    log; fmi2Terminate and fmi2FreeInstance then still work on the instance."""
    r = misuse_run
    cases = {**airfoil_misuse(c_airfoil), **controller_misuse(c_controller)}
    case = cases[name]
    ended = r.children.get(name)
    assert ended == "exit 0", f"{name}: the child ended with {ended}: {r.describe()}"
    for tag in case.tags:
        options = [f"{name}.{t}" for t in tag.split("|")]
        got = {t: r.status[t] for t in options if t in r.status}
        assert got, f"no status for {options}: {r.describe()}"
        assert max(got.values()) == ERROR, f"{name}: statuses {got}, expected fmi2Error (3)"
    if case.message is not None:
        logged = r.log_of(name, ERROR)
        assert case.message in logged, f"{name}: the logged errors do not say {case.message!r}:\n{logged}"
    if name == "serialize-too-small":
        assert r.untouched[f"{name}.z"] == 1, "the buffer was written"


def test_misuse_process_exits_normally_and_a_fresh_instance_still_runs(
    misuse_run, c_host, c_airfoil, c_host_env, tmp_path
):
    r = misuse_run
    assert r.completed, r.describe()
    assert r.status["after"] == 0
    solo = single_run(c_host, c_airfoil, c_host_env, tmp_path, {"alpha0": ALPHA0}, 20)
    assert np.array_equal(r.table("after"), solo)


def test_null_instance_calls_return_fmi2error(c_host, c_airfoil, c_controller, c_host_env, tmp_path):
    script = [c_airfoil.load(0), c_controller.load(1), "@air null 0", "@ctl null 1"]
    r = run_host(c_host, script, c_host_env, tmp_path)
    assert r.completed, r.describe()
    null = {t: s for t, s in r.status.items() if t.startswith(("air.", "ctl."))}
    assert len(null) == 14 and set(null.values()) == {ERROR}, null
