"""The C host (``tests/c_host``) as the tests drive it: compiling it, writing its scripts, running
it and parsing what it prints. The fixtures (the compiled host, its environment, the FMUs as it
sees them) are in ``tests/conftest.py``; the tests in ``tests/test_c_host_*.py``.

Most FMI toolchains are C or C++ importers. The host here is compiled by the test with
``cc -Wall -Wextra``: it dlopens ``binaries/linux64/<modelIdentifier>.so`` of the extracted
FMU, dlsyms the fmi2 functions, gives a logger callback that prints status, category and
message, instantiates with the GUID and a ``file:`` URI of ``resources/`` and runs the calls
of a small script. The script is written here, in Python, from ``modelDescription.xml``
(value references, GUID, start values): the C code knows nothing about the models.

The host runs with the environment a user must set for a C host: the output of
``python build_fmu.py --host-env`` where that helper exists, else the same three variables
computed here: ``LD_PRELOAD`` = the base interpreter's libpython, ``PYTHONHOME`` =
``sys.base_prefix`` (not the venv), ``PYTHONPATH`` = the venv's site-packages (numpy, scipy;
the FMUs bundle their own code).

Reals cross the pipe as C99 hexadecimal floats (``%a``), so comparisons between runs of the
host are exact. Comparisons with fmpy (a Python host of the same binary) are a consistency
check of the C host path: same binary, same arithmetic, so they are expected to agree to
rounding; the tolerance asked for is 1e-12 absolute (the measured difference is 0).

Every host run has a timeout, so a hang fails its test instead of hanging CI; a crash shows
as a negative return code (the signal) and fails only the test that ran it.
"""

from __future__ import annotations

import math
import os
import re
import shlex
import shutil
import subprocess
import sys
import sysconfig
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
HOST_SOURCES = sorted((TESTS / "c_host").glob("*.c"))
FMI_HEADERS = ROOT / "fmu_src" / "fmi_front" / "include"
CC = os.environ.get("CC") or shutil.which("cc")

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
DT = 0.05
ALPHA0 = math.radians(3.0)
MEASURED = ("h", "alpha", "hdot", "alphadot")
#: a host run that takes longer than this has hung (one run takes ~0.5-2 s here)
TIMEOUT = 300
OUTPUTS = ("h", "alpha", "hdot", "alphadot", "lift", "moment", "Qh", "Qa")

# -- running the host ------------------------------------------------------------------


@dataclass
class HostRun:
    """One run of the C host: its exit code and its output, parsed."""

    returncode: int
    stdout: str
    stderr: str
    seconds: float
    status: dict = field(default_factory=dict)  # tag -> status of the FMI call
    logs: list = field(default_factory=list)  # (instance, status, category, message)
    insts: dict = field(default_factory=dict)  # slot -> "OK" / "NULL"
    rows: dict = field(default_factory=dict)  # run tag -> rows (outputs after k steps; row 0 before)
    crows: list = field(default_factory=list)  # co-simulation rows
    reals: dict = field(default_factory=dict)
    rss_kb: list = field(default_factory=list)
    children: dict = field(default_factory=dict)  # fork tag -> "exit 0" / "signal 11" / "hung"
    untouched: dict = field(default_factory=dict)  # serialize_short tag -> 1 if nothing written

    @property
    def completed(self) -> bool:
        return self.returncode == 0 and self.stdout.rstrip().endswith("END")

    def table(self, tag: str) -> np.ndarray:
        """The rows of the run(s) tagged ``tag``; a run repeated under one tag continues the
        previous one, so its row 0 (the previous run's last row) is kept only once."""
        return np.array(self.rows.get(tag, []), dtype=float)

    def log_of(self, instance: str, min_status: int = OK) -> str:
        return "\n".join(m for i, s, _, m in self.logs if i == instance and s >= min_status)

    def describe(self) -> str:
        return (
            f"exit code {self.returncode}; stdout (tail):\n{self.stdout[-2500:]}\n"
            f"stderr (tail):\n{self.stderr[-2500:]}"
        )


def _real(text: str) -> float:
    try:
        return float.fromhex(text)
    except ValueError:
        return float(text)  # nan, -nan, inf


def parse(proc: subprocess.CompletedProcess, seconds: float) -> HostRun:
    run = HostRun(proc.returncode, proc.stdout, proc.stderr, seconds)
    for line in proc.stdout.splitlines():
        kind, _, rest = line.partition(" ")
        if kind == "S":
            tag, st = rest.rsplit(" ", 1)
            run.status[tag] = int(st)
        elif kind == "LOG":
            head, _, message = rest.partition(" | ")
            instance, st, category = head.rsplit(" ", 2)
            run.logs.append((instance, int(st), category, message))
        elif kind == "INST":
            slot, result = rest.split()
            run.insts[int(slot)] = result
        elif kind == "ROW":
            parts = rest.split()
            tag, k = parts[0], int(parts[1])
            rows = run.rows.setdefault(tag, [])
            if k == 0 and rows:
                continue  # a repeated run continues the previous one: its row 0 is that one's last
            rows.append([_real(x) for x in parts[2:]])
        elif kind == "CROW":
            run.crows.append([_real(x) for x in rest.split()[1:]])
        elif kind == "REAL":
            tag, value = rest.split()
            run.reals[tag] = _real(value)
        elif kind == "RSS":
            run.rss_kb.append(int(rest))
        elif kind == "CHILD":
            tag, _, how = rest.partition(" ")
            run.children[tag] = how
        elif kind == "UNTOUCHED":
            tag, value = rest.split()
            run.untouched[tag] = int(value)
    return run


def run_host(host: Path, script: list[str], env: dict, tmp_path: Path, timeout=TIMEOUT) -> HostRun:
    """Run the C host on ``script`` (a list of lines) with ``env``; a hang fails the test."""
    path = tmp_path / f"script-{time.monotonic_ns()}.txt"
    path.write_text("\n".join(script) + "\n")
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(
            [str(host), str(path)], capture_output=True, text=True, env=env, timeout=timeout, cwd=tmp_path
        )
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"the C host hung (no exit within {timeout} s); stdout tail: {str(exc.stdout)[-2000:]}")
    return parse(proc, time.perf_counter() - t0)


# -- the host environment ----------------------------------------------------------------

ENV_NAMES = ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH")


def helper_env() -> tuple[int, str, dict]:
    """``python build_fmu.py --host-env``: exit code, output, and the variables it assigns.

    Lines of the form ``NAME=value`` or ``export NAME=value`` (shell quoting) are read."""
    try:
        proc = subprocess.run(
            [sys.executable, str(ROOT / "build_fmu.py"), "--host-env"],
            capture_output=True,
            text=True,
            timeout=120,
            cwd=ROOT,
        )
    except subprocess.TimeoutExpired:
        return -1, "timed out", {}
    found = {}
    if proc.returncode == 0:
        for line in proc.stdout.splitlines():
            try:
                words = shlex.split(line, comments=True)
            except ValueError:
                continue
            if words and words[0] == "export":
                words = words[1:]
            for w in words:
                name, eq, value = w.partition("=")
                if eq and re.fullmatch(r"[A-Z_][A-Z0-9_]*", name):
                    found[name] = value
    return proc.returncode, proc.stdout + proc.stderr, found


def computed_env() -> dict:
    """The C host environment computed from this interpreter (the fallback of the helper)."""
    libdir = Path(sysconfig.get_config_var("LIBDIR"))
    soname = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    site = [sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]]
    return {
        "LD_PRELOAD": str(libdir / soname),
        "PYTHONHOME": sys.base_prefix,
        "PYTHONPATH": os.pathsep.join(dict.fromkeys(site)),
    }


# -- the host binary and the FMUs -------------------------------------------------------


def compile_host(out: Path) -> subprocess.CompletedProcess:
    """Compile the host with the standard FMI 2.0 headers the FMUs' front uses."""
    cmd = [CC, "-std=c11", "-O2", "-Wall", "-Wextra", f"-I{FMI_HEADERS}", "-o", str(out)]
    cmd += [str(p) for p in HOST_SOURCES] + ["-ldl", "-lpthread", "-lm"]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


@dataclass
class Fmu:
    """An extracted FMU as the host sees it: folder, identifier, GUID, value references."""

    dir: Path
    model_identifier: str
    guid: str
    vr: dict
    types: dict

    @property
    def uri(self) -> str:
        return (self.dir / "resources").as_uri()

    def load(self, lib: int) -> str:
        return f'load {lib} "{self.dir}" {self.model_identifier}'

    def set(self, slot: int, name: str, value) -> str:
        t = self.types[name]
        cmd = {"Real": "setr", "Integer": "seti", "Boolean": "setb"}[t]
        if t == "Real":
            value = float(value).hex()
        return f"@{name}.{slot} {cmd} {slot} {self.vr[name]} {int(value) if t != 'Real' else value}"

    def vrs(self, *names) -> str:
        return ",".join(str(self.vr[n]) for n in names)

    def start(self, slot, lib, name, values=None, uri=None, logging=1) -> list[str]:
        """Instantiate, set up, set ``values`` in initialization mode, exit it."""
        lines = [
            f'inst {slot} {lib} {name} cs {self.guid} "{uri or self.uri}" {logging}',
            f"@setup.{slot} setup {slot} 0",
            f"@enter.{slot} enter {slot}",
        ]
        lines += [self.set(slot, k, v) for k, v in (values or {}).items()]
        return lines + [f"@exit.{slot} exit {slot}"]

    def stop(self, slot) -> list[str]:
        return [f"@terminate.{slot} terminate {slot}", f"free {slot}"]


def fmu_of(unzipdir: Path, md) -> Fmu:
    return Fmu(
        dir=Path(unzipdir),
        model_identifier=md.coSimulation.modelIdentifier,
        guid=md.guid,
        vr={v.name: v.valueReference for v in md.modelVariables},
        types={v.name: v.type for v in md.modelVariables},
    )


def outputs_of(fmu: Fmu) -> str:
    return fmu.vrs(*OUTPUTS)


def single_run(host, airfoil, env, tmp_path, values, n, name="solo") -> np.ndarray:
    script = [airfoil.load(0), *airfoil.start(0, 0, name, values)]
    script += [f"@run run 0 {DT!r} {n} {outputs_of(airfoil)}", *airfoil.stop(0)]
    r = run_host(host, script, env, tmp_path)
    assert r.completed and r.status["run"] == OK, r.describe()
    return r.table("run")


def py_controller(unzipdir, md, name):
    """PitchController through fmpy's FMU2Slave (the Python side of the coupling comparison),
    initialised with its defaults: an :class:`airfoil_rom.fmu_runner.FmuInstance`."""
    from airfoil_rom.fmu_runner import FmuInstance

    ctrl = FmuInstance(unzipdir=unzipdir, model_description=md, instance_name=name)
    ctrl.start()
    return ctrl


def py_cosim(plant, ctrl, scheme: str, n: int) -> np.ndarray:
    """The master loop of scenarios/coupling.py (cosim_fmpy), written again: rows of
    (h, alpha, hdot, alphadot, applied moment) at t_k = k dt."""
    vr_meas, vr_m = plant.vr(*MEASURED), plant.vr("moment_ext")
    c_in, c_out = [ctrl.vr(x) for x in MEASURED], [ctrl.vr("moment_ext")]
    out, prev = [], None
    for k in range(n + 1):
        meas = plant.fmu.getReal(vr_meas)
        ctrl.fmu.setReal(c_in, meas)
        fresh = ctrl.fmu.getReal(c_out)[0]
        if scheme == "gs":
            m = fresh
        else:
            m, prev = (fresh if prev is None else prev), fresh
        out.append([*meas, m])
        if k == n:
            break
        plant.fmu.setReal(vr_m, [m])
        plant.fmu.doStep(k * DT, DT)
        ctrl.fmu.doStep(k * DT, DT)
    return np.array(out)


def cosim_script(airfoil, controller, scheme, n, U, order=("airfoil", "controller")) -> list[str]:
    """Load and start both FMUs in ``order`` (slots: airfoil 0, controller 1), couple them, stop."""
    parts = {
        "airfoil": [airfoil.load(0), *airfoil.start(0, 0, "airfoil", {"U": U, "alpha0": ALPHA0})],
        "controller": [controller.load(1), *controller.start(1, 1, "controller")],
    }
    script = parts[order[0]] + parts[order[1]]
    script.append(
        f"@cosim cosim {scheme} 0 1 {DT!r} {n} {airfoil.vrs(*MEASURED)} {airfoil.vrs('moment_ext')} "
        f"{controller.vrs(*MEASURED)} {controller.vrs('moment_ext')}"
    )
    return script + airfoil.stop(0) + controller.stop(1)


def expect_null_instance(r: HostRun, what: str, must_say) -> None:
    """The host survived, fmi2Instantiate returned NULL and an error was logged saying ``must_say``."""
    assert r.returncode == 0, f"the host died ({what}): {r.describe()}"
    assert r.completed, r.describe()
    assert r.insts.get(0) == "NULL", f"fmi2Instantiate did not return NULL ({what}): {r.describe()}"
    logged = "\n".join(m for _, s, _, m in r.logs if s >= ERROR)
    assert logged, f"nothing logged at fmi2Error or worse ({what}): {r.describe()}"
    assert re.search(must_say, logged, re.IGNORECASE), (
        f"the log does not say {must_say!r} ({what}):\n{logged}"
    )
