"""Run FMI API cases each in a process of its own, cheaply: one process per family of cases loads
the FMU once, then forks a child per case.

A careless FMI host must never crash or hang the FMU, so each case runs in a forked child of
a warmed-up family process (the FMU's library loaded, numpy, scipy and the bundled library
imported): a crash (a signal) or a hang (no answer within :data:`CASE_TIMEOUT`) fails that
case alone, and the next case starts from the clean parent. After its action each child also
checks that a fresh instance in the same process still reproduces the reference run. A family
process is itself a subprocess of pytest (``run_family``), so nothing here can take pytest down.

A test module declares a :class:`Family`, registers its cases (``@family.case(name, expect)``
or ``family.add``), and a fixture runs it once with :func:`run_family`; one test per case then
checks ``case.expect(result)``. ``Context`` has what the cases use: the extracted FMU, its model
description, the reference run, fresh instances (``tests/fmu_instance.py``) and raw calls into
the FMU's library through ctypes.
"""

from __future__ import annotations

import ctypes
import importlib
import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
#: A case that has not answered after this many seconds has hung (cases take 0.02-2 s here).
CASE_TIMEOUT = 60.0
DT = 0.05
ERROR = 3  # fmi2Error
REFERENCE_STEPS = 20


@dataclass(frozen=True)
class Case:
    """One case: what the host does (``action(ctx)`` -> JSON-able dict, in the child) and what
    must have happened (``expect(result)`` -> bool, in pytest)."""

    name: str
    action: Callable
    expect: Callable


@dataclass
class Family:
    """The cases one family process runs, in order; ``setup(ctx)`` (optional) runs once in the
    family process before the children are forked (its results in ``ctx.extra``)."""

    name: str
    cases: dict = field(default_factory=dict)
    setup: Callable | None = None
    #: after each case, also check that a fresh instance reproduces the reference run (a family
    #: whose cases check that their own instance goes on exactly can leave it out)
    check_fresh: bool = True

    def add(self, name: str, action: Callable, expect: Callable) -> None:
        assert name not in self.cases, name
        self.cases[name] = Case(name, action, expect)

    def case(self, name: str, expect: Callable):
        def register(action):
            self.add(name, action, expect)
            return action

        return register


class Context:
    """The extracted FMU and what the cases share."""

    def __init__(self, fmu_path: Path, where: Path):
        from fmpy import extract, read_model_description

        self.fmu_path = Path(fmu_path)
        self.fdir = Path(extract(str(fmu_path), str(where)))
        self.md = read_model_description(str(fmu_path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        ident = self.md.coSimulation.modelIdentifier
        self.lib = ctypes.CDLL(str(self.fdir / "binaries" / "linux64" / f"{ident}.so"))
        self.extra: dict = {}
        ref = self.fresh(name="reference")
        self.reference = ref.run(DT, REFERENCE_STEPS)
        ref.close()

    def fresh(self, **kw):
        from fmu_instance import Instance

        return Instance(self.fdir, self.md, **kw)

    def same_as_reference(self, inst, start_step: int = 0) -> bool:
        """The instance, at step ``start_step`` of the reference run, continues it exactly."""
        inst.t = start_step * DT
        rest = inst.run(DT, REFERENCE_STEPS - start_step)
        return bool(np.array_equal(rest, self.reference[start_step:]))

    def call(self, function: str, restype, *args):
        """A raw call of ``function`` of the FMU's library with ctypes arguments (the types given
        by the arguments themselves: c_void_p, POINTER(...), c_size_t, c_double, ...)."""
        f = getattr(self.lib, function)
        f.restype = restype
        f.argtypes = [type(a) for a in args]
        return f(*args)

    def status(self, function: str, *args) -> int:
        return int(self.call(function, ctypes.c_int, *args))

    def fresh_ok(self) -> bool:
        inst = self.fresh(name="after")
        out = inst.run(DT, REFERENCE_STEPS)
        ok = bool(np.array_equal(out, self.reference)) and inst.errors() == ""
        inst.close()
        return ok


def _child(case: Case, ctx: Context, fd: int, check_fresh: bool) -> None:
    """In the forked child: run the case, check a fresh instance, write the result, exit at once
    (no exit handlers: they belong to the family process)."""
    try:
        result = dict(case.action(ctx))
        result["fresh_ok"] = ctx.fresh_ok() if check_fresh else True
    except BaseException as exc:  # the case's own bug, reported (a crash of the FMU is a signal)
        result = {"exception": f"{type(exc).__name__}: {exc}"}
    data = json.dumps(result, default=float).encode()
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]
    os.close(fd)
    os._exit(0)


def _await(pid: int, fd: int, timeout: float) -> dict:
    """The child's result, or why there is none (a signal, a hang, an exit code)."""
    chunks, deadline, hung = [], time.monotonic() + timeout, False
    while True:
        ready, _, _ = select.select([fd], [], [], max(0.0, deadline - time.monotonic()))
        if not ready:
            hung = True
            os.kill(pid, signal.SIGKILL)
            break
        chunk = os.read(fd, 1 << 16)
        if not chunk:
            break
        chunks.append(chunk)
    os.close(fd)
    _, status = os.waitpid(pid, 0)
    record = {"hung": hung, "signal": os.WTERMSIG(status) if os.WIFSIGNALED(status) else 0}
    record["exit"] = os.WEXITSTATUS(status) if os.WIFEXITED(status) else None
    try:
        record["result"] = json.loads(b"".join(chunks)) if chunks else None
    except ValueError:
        record["result"] = None
    return record


def serve(module: str, family: str, fmu_path: str) -> None:
    """The family process: every case of ``module.family`` in a forked child; a CASE line each."""
    sys.path.insert(0, str(TESTS))
    fam = getattr(importlib.import_module(module), family)
    with tempfile.TemporaryDirectory() as tmp:
        ctx = Context(Path(fmu_path), Path(tmp))
        if fam.setup is not None:
            fam.setup(ctx)
        for name, case in fam.cases.items():
            sys.stdout.flush()
            read, write = os.pipe()
            pid = os.fork()
            if pid == 0:
                os.close(read)
                _child(case, ctx, write, fam.check_fresh)
            os.close(write)
            record = _await(pid, read, CASE_TIMEOUT)
            print("CASE" + json.dumps({"name": name, **record}, default=float), flush=True)
    print("DONE", flush=True)


FAMILY_PROCESS = """
import sys
sys.path.insert(0, {tests!r})
import fmi_harness
fmi_harness.serve({module!r}, {family!r}, sys.argv[1])
"""


def run_family(module: str, family: str, fmu_path, timeout: float = 600.0) -> tuple:
    """(the family process, name -> its record) for the cases of ``module.family``."""
    code = FAMILY_PROCESS.format(tests=str(TESTS), module=module, family=family)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    command = [sys.executable, "-c", code, str(fmu_path)]
    proc = subprocess.run(command, capture_output=True, text=True, timeout=timeout, cwd=ROOT, env=env)
    records = {}
    for line in proc.stdout.splitlines():
        if line.startswith("CASE"):
            record = json.loads(line[4:])
            records[record["name"]] = record
    return proc, records


def check(name: str, family: Family, run) -> None:
    """The assertions of one case's test: it ran to the end in its process (no signal, no hang,
    no exception in the case), its expectation holds, and a fresh instance still works."""
    proc, records = run
    assert name in records, f"no record of the case (exit {proc.returncode}): {proc.stderr[-3000:]}"
    record = records[name]
    assert not record["hung"], f"{name}: hung (killed after {CASE_TIMEOUT} s)"
    assert record["signal"] == 0, f"{name}: the process died of signal {record['signal']}"
    result = record["result"]
    assert result is not None and "exception" not in result, f"{name}: {result}"
    assert family.cases[name].expect(result), f"{name}: {result}"
    assert result["fresh_ok"], f"{name}: a fresh instance afterwards does not reproduce the reference run"


# ---- FMU-state blobs fed to an instance (tests/test_fmi_state_blobs.py, tests/test_native_fmu_states.py)


def feed_blob(
    ctx, source: str, blob: bytes, start, drive, n0: int, n1: int, running=True, target=None
) -> dict:
    """De-serialize ``blob`` into an instance of the run ``target`` (the source's by default:
    ``start(name)`` its start values, ``drive(inst, name)`` its first ``n0`` steps), at its n0-th step
    if ``running``, else in initialization mode, and set it if that was accepted; then the instance
    runs ``n1`` steps on. The result: both statuses, the log, and whether it went on as the source
    did (``same``) and as without the attempt (``unchanged``), against ``ctx.extra[name]["after"]``."""
    target = target or source
    inst = ctx.fresh(name="target", start_values=start(target), initialize=running)
    if running:
        drive(inst, target)
    buffer = (ctypes.c_char * max(1, len(blob))).from_buffer_copy(blob or b"\0")
    state = ctypes.c_void_p()
    deser = inst.raw("fmi2DeSerializeFMUstate", buffer, len(blob), ctypes.byref(state))
    applied = inst.raw("fmi2SetFMUstate", state) if deser < ERROR else None
    if deser < ERROR:
        inst.fmu.freeFMUstate(state)
    if not running and not (applied is not None and applied < ERROR):
        inst.fmu.exitInitializationMode()
        drive(inst, target)
    inst.t = n0 * DT
    try:
        after, ran = inst.run(DT, n1), True
    except Exception:  # (a state of a run that ended takes no step)
        after, ran = None, False
    log = inst.errors()
    inst.close()
    same = ran and bool(np.array_equal(after, ctx.extra[source]["after"]))  # as the source went on
    unchanged = ran and bool(np.array_equal(after, ctx.extra[target]["after"]))  # as without the attempt
    return {"deser": deser, "set": applied, "log": log, "same": same, "unchanged": unchanged, "ran": ran}


def refused(r) -> bool:
    """fmi2Error with a message, and the run went on exactly as without the attempt."""
    return (r["deser"] == ERROR or r["set"] == ERROR) and r["log"] != "" and r["unchanged"]


def accepted(r) -> bool:
    return r["deser"] == 0 and r["set"] == 0 and r["log"] == ""
