"""The native FMU as built (``build_native.py``): its model description against the pythonfmu FMU's,
its files, its linux64 binary (glibc versions, exports), a build from its sources/, the lattice
fixed at build, another lattice, fmpy's validation and the FMI Compliance Checker where present.
"""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import native_lib
import numpy as np
import pytest
from fmpy.validation import validate_fmu
from fmu_instance import Instance

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
import build_native  # noqa: E402

DT = 0.05
FIELDS = (
    "name",
    "valueReference",
    "type",
    "causality",
    "variability",
    "initial",
    "start",
    "unit",
    "displayUnit",
    "min",
    "max",
)


@pytest.fixture(scope="module")
def native_path():
    return native_lib.native_fmu()


@pytest.fixture(scope="module")
def native_md(native_path):
    return native_lib.model_description(native_path)


def _fields(v) -> tuple:
    return tuple(getattr(v, f) for f in FIELDS)


def test_variables_are_the_pythonfmu_fmus(native_md, md):
    """Every field of every variable equal, in the same order; the descriptions too, but for the
    native FMU's notes on the inputs (their derivatives) and on the lattice (fixed at build)."""
    mine, theirs = native_md.modelVariables, md.modelVariables
    assert [v.name for v in mine] == [v.name for v in theirs]
    for a, b in zip(mine, theirs, strict=True):
        assert _fields(a) == _fields(b), (a.name, _fields(a), _fields(b))
        assert build_native.strip_native_notes(a.description) == b.description, a.name
    noted = {v.name for v in mine if v.description != build_native.strip_native_notes(v.description)}
    assert noted == {"force_ext", "moment_ext", "gust", "flap_cmd", "n_chord", "n_wake", "relaxation"}


def _structure(md) -> dict:
    def deps(unknowns):
        return {u.variable.name: sorted(d.name for d in u.dependencies) for u in unknowns}

    return {"outputs": deps(md.outputs), "initial": deps(md.initialUnknowns)}


def test_model_structure_units_categories_and_experiment_are_the_pythonfmu_fmus(native_md, md):
    assert _structure(native_md) == _structure(md)
    assert [(u.name, u.baseUnit and str(u.baseUnit)) for u in native_md.unitDefinitions] == [
        (u.name, u.baseUnit and str(u.baseUnit)) for u in md.unitDefinitions
    ]
    assert [(c.name, c.description) for c in native_md.logCategories] == [
        (c.name, c.description) for c in md.logCategories
    ]
    de, their = native_md.defaultExperiment, md.defaultExperiment
    assert (de.startTime, de.stopTime, de.stepSize) == (their.startTime, their.stopTime, their.stepSize)


def test_capabilities_and_files(native_path, native_md):
    cs = native_md.coSimulation
    assert cs.modelIdentifier == "AeroelasticAirfoilNative" and native_md.modelName == cs.modelIdentifier
    assert cs.canInterpolateInputs and cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert cs.canHandleVariableCommunicationStepSize and not cs.needsExecutionTool
    assert not cs.canRunAsynchronuously and not cs.canBeInstantiatedOnlyOncePerProcess
    with zipfile.ZipFile(native_path) as z:
        names = set(z.namelist())
        html = z.read("documentation/index.html").decode()
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    listed = [f.get("name") for f in root.find("CoSimulation").find("SourceFiles")]
    assert listed and all(f"sources/{n}" in names for n in listed)
    assert {"model.c", "fmi_native.c", "advance.c", "fmu_guard.c", "basis.c"} <= set(listed)
    assert "binaries/linux64/AeroelasticAirfoilNative.so" in names and "resources/lattice_basis.bin" in names
    assert not [n for n in names if n.startswith("resources/") and n.endswith(".py")]  # no Python at run time
    assert all(v.name in html for v in native_md.modelVariables)
    assert build_native.check_fmu(native_path) == []


def test_fmpy_validation_is_clean(native_path):
    assert validate_fmu(str(native_path)) == []


def test_linux64_binary_needs_glibc_2_17_at_most_and_exports_only_fmi2(native_path):
    """objdump -T: every GLIBC_x.y symbol version of the binary <= 2.17 (manylinux2014: loads on RHEL 7,
    RHEL 8, Ubuntu 20.04 and later); no libpython, no libstdc++; only fmi2* exported."""
    if shutil.which("objdump") is None:
        pytest.skip("objdump (binutils) is not installed")
    lib = native_lib.extracted(native_path) / "binaries" / "linux64" / "AeroelasticAirfoilNative.so"
    versions = build_native.glibc_versions(lib)
    assert versions and max(versions) <= (2, 17), versions
    needed = subprocess.run(["objdump", "-p", str(lib)], capture_output=True, text=True, check=True).stdout
    libs = set(re.findall(r"NEEDED\s+(\S+)", needed))
    assert libs <= {"libm.so.6", "libc.so.6", "libpthread.so.0"}, libs
    names = build_native.exported(lib, "linux64")
    assert names and all(n.startswith("fmi2") for n in names), sorted(names)


def test_sources_build_with_a_plain_compiler_into_the_same_fmu(native_path, native_md, tmp_path):
    """What a tool on another platform does with <SourceFiles>: every listed file compiled together
    with sources/ on the include path, libm and threads linked, no option of this project. The
    library (-O0: quick to compile) replaces the shipped binary (-O2) in a copy of the FMU and runs
    the same steps: on x86-64 both do the same IEEE operations in the same order (SSE2, no FMA
    contraction, no reassociation without -ffast-math), so the outputs are equal bit for bit."""
    cc = shutil.which("cc") or shutil.which("gcc")
    fdir = tmp_path / "fmu"
    shutil.copytree(native_lib.extracted(native_path), fdir)
    src = fdir / "sources"
    files = [str(src / f.get("name")) for f in _source_files(native_path)]
    lib = fdir / "binaries" / "linux64" / "AeroelasticAirfoilNative.so"
    lib.unlink()
    proc = subprocess.run(
        [cc, "-O0", "-shared", "-fPIC", f"-I{src}", "-o", str(lib), *files, "-lm", "-lpthread"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    runs = []
    for folder in (fdir, native_lib.extracted(native_path)):
        inst = Instance(folder, native_md, start_values=dict(speed_ratio=0.8))
        runs.append(inst.run(DT, 400))
        inst.close()
    assert np.array_equal(runs[0], runs[1])


def _source_files(fmu):
    with zipfile.ZipFile(fmu) as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    return list(root.find("CoSimulation").find("SourceFiles"))


@pytest.mark.parametrize("name, value", [("n_chord", 80), ("n_wake", 400), ("relaxation", 0.99)])
def test_lattice_variables_take_only_the_built_lattice(native_path, native_md, name, value):
    inst = Instance(native_lib.extracted(native_path), native_md, initialize=False)
    vr = inst.vr(name)
    if name == "relaxation":
        status = inst.raw("fmi2SetReal", (ctypes.c_uint * 1)(*vr), 1, (ctypes.c_double * 1)(value))
    else:
        status = inst.raw("fmi2SetInteger", (ctypes.c_uint * 1)(*vr), 1, (ctypes.c_int * 1)(value))
    assert status == 3  # fmi2Error
    assert "build_fmu.py --native --n-chord" in inst.errors() and f"{name} = {value}" in inst.errors()
    start = {"n_chord": 40, "n_wake": 200, "relaxation": 0.0}[name]  # relaxation 0: the automatic w, 0.996
    reader = inst.fmu.getReal if name == "relaxation" else inst.fmu.getInteger
    assert reader(vr) == [start]
    if name == "relaxation":  # the automatic w given explicitly is the same lattice
        assert inst.raw("fmi2SetReal", (ctypes.c_uint * 1)(*vr), 1, (ctypes.c_double * 1)(0.996)) == 0
    inst.fmu.exitInitializationMode()  # the instance goes on with the built lattice
    assert inst.run(DT, 10).shape == (11, 8)
    inst.close()


@pytest.mark.slow  # seconds to a minute on 2 cores: make test-slow, .ci/run
def test_another_lattice_is_another_build_and_agrees_with_the_pythonfmu_fmu_there(fmu_dir, md):
    """build_native(n_chord=20, n_wake=100): the lattice's start values in the model description,
    and a run that agrees with the pythonfmu FMU given n_chord = 20, n_wake = 100 within the
    issue's 1e-9 rad (measured ~1e-14; tests/test_native_fmu_agreement.py's reasons)."""
    path = native_lib.native_fmu(20, 100)
    small = native_lib.model_description(path)
    start = {v.name: v.start for v in small.modelVariables}
    assert (start["n_chord"], start["n_wake"]) == ("20", "100")
    lattice = dict(n_chord=20, n_wake=100, n_modes=20, speed_ratio=0.8)
    runs = []
    for folder, description, values in (
        (native_lib.extracted(path), small, dict(speed_ratio=0.8)),
        (fmu_dir, md, lattice),
    ):
        inst = Instance(folder, description, start_values=values)
        runs.append(inst.run(DT, 4000))
        assert inst.errors() == "", inst.errors()
        inst.close()
    assert np.abs(runs[0][:, 1] - runs[1][:, 1]).max() <= 1e-9
    assert np.abs(runs[0][:, 4] - runs[1][:, 4]).max() <= 1e-8


def _fmucheck() -> str | None:
    """The FMI Compliance Checker: $FMUCHECK, else fmuCheck.linux64 on PATH (not part of the project)."""
    path = os.environ.get("FMUCHECK") or shutil.which("fmuCheck.linux64")
    return path if path and Path(path).is_file() else None


def test_fmi_compliance_checker_reports_no_error_without_any_python_environment(native_path, tmp_path):
    """FMIL's checker, started with env -i PATH=/usr/bin:/bin (no Python, no LD_PRELOAD), simulates
    tau 0-100 and reports 0 warnings and 0 errors (the FMU's and its own)."""
    checker = _fmucheck()
    if checker is None:
        pytest.skip(
            "the FMI Compliance Checker is not available: set FMUCHECK to fmuCheck.linux64 "
            "(FMUComplianceChecker, https://github.com/modelica-tools/FMUComplianceChecker)"
        )
    out = tmp_path / "out.csv"
    proc = subprocess.run(
        [
            "env",
            "-i",
            "PATH=/usr/bin:/bin",
            checker,
            "-h",
            "0.05",
            "-s",
            "100",
            "-o",
            str(out),
            str(native_path),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text[-3000:]
    assert re.search(r"0 warning\(s\) and error\(s\)", text) and re.search(r"\b0 Error\(s\)", text), text[
        -3000:
    ]
    assert re.search(r"\b0 Warning\(s\)", text), text[-3000:]
    rows = out.read_text().splitlines()
    assert len(rows) > 400 and rows[0].startswith('"time"')
