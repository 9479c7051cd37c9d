#!/usr/bin/env python3
"""Build the FMUs: ``dist/AeroelasticAirfoil.fmu`` and ``dist/PitchController.fmu`` (pythonfmu) and
``dist/AeroelasticAirfoilNative.fmu`` (the model in C, :mod:`build_native`). FMI 2.0 co-simulation.

Usage::

    python build_fmu.py [--dest DIR] [--no-status-front] [--no-controller] [--no-native]
    python build_fmu.py --native [--n-chord M --n-wake N]   # the native FMU alone, of another lattice
    python build_fmu.py --host-env      # the environment a non-Python host needs, as shell exports

Both FMUs go through one pipeline (:func:`build_fmu`), described per FMU by an
:class:`FmuSpec`:

1. Stage the resources: :data:`BUNDLED` (the ``airfoil_rom`` package source and the slaves'
   FMI modules, so that the FMU needs only numpy and scipy in the importer's Python) and a
   build record: for the airfoil a data folder ``airfoil_fmu_data/`` with the default lattice's
   basis (``airfoil_rom.export_basis``, so that initialisation does not compute a matrix
   logarithm) and ``build.json`` (the start values, among them the stated default U
   :data:`build_facts.DEFAULT_U`, the linear flutter speed U_L of the default model computed here by the
   library, and the digest of the bundled sources).
2. ``pythonfmu.FmuBuilder.build_FMU`` with the FMU's capability flags. The slave's ``to_xml``
   adds units, min/max, UnitDefinitions and a complete ModelStructure to what pythonfmu writes.
3. Give the model description a GUID that is its own digest (:func:`build_facts.stable_guid`): the GUID
   changes when, and only when, the model description does.
4. Compile the front ``fmu_src/fmi_front/*.c`` (needs a C compiler, ``$CC`` or ``cc``;
   ``-Wall -Wextra``, any warning fails the build) with a generated ``front_config.h``: the
   GUID, variables and log categories of the model description and the slave's reserved
   value references and channel layout. ``docs/fmi_host.md`` describes what the front does.
5. Rewrite the zip: the front becomes ``binaries/linux64/<id>.so`` (pythonfmu's library next to
   it as ``<id>_pythonfmu.so``); other platforms' binaries (pythonfmu's ``win64`` DLL, without
   the front) are removed; ``slavemodule.txt`` names a stub that loads the slave script under a
   private name (:func:`entry_stub`); ``documentation/index.html`` is added.
6. Check the model description (every variable with description and unit, the capability
   flags, the files) and ``fmpy.validation.validate_fmu``; any problem fails the build.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import importlib.util
import json
import os
import platform
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree

ROOT = Path(__file__).resolve().parent
SRC = ROOT / "fmu_src"
FRONT = SRC / "fmi_front"
PYTHONFMU_VERSION = "0.7.0"
if str(SRC) not in sys.path:
    sys.path.insert(0, str(SRC))

import build_native  # noqa: E402  (beside this file: the native FMU's build)
from build_facts import DEFAULT_U, DEFAULT_U_FRACTION, stable_guid  # noqa: E402  (beside this file)

#: Project files (folders or modules, under fmu_src/) bundled into every FMU's resources/.
BUNDLED = ("airfoil_rom", "fmi_layer.py", "fmi_description.py", "fmi_states.py", "fmi_calls.py")

#: The only platform whose binary is built (the front) and tested; others are not shipped.
PLATFORM = "linux64"

#: Flags passed to the C compiler; a warning fails the build.
CFLAGS = ("-std=gnu11", "-shared", "-fPIC", "-O2", "-Wall", "-Wextra", "-fvisibility=hidden")

_TYPES = ("Real", "Integer", "Boolean", "String")
_CAUSALITY = {
    "parameter": "FMU_PARAMETER",
    "calculatedParameter": "FMU_CALCULATED_PARAMETER",
    "input": "FMU_INPUT",
    "output": "FMU_OUTPUT",
    "local": "FMU_LOCAL",
    "independent": "FMU_INDEPENDENT",
}


@dataclass(frozen=True)
class FmuSpec:
    """What differs between the FMUs: the slave script, its build flags, its resources and checks."""

    identifier: str
    script: Path
    #: capability flags for ``FmuBuilder.build_FMU`` (named like the FMI attributes)
    flags: dict = field(default_factory=dict)
    #: ``stage(folder, status_front) -> (extra resource folders or files, info for the summary)``
    stage: Callable | None = None
    #: the variable table the model description must declare (records with ``name``)
    table: Callable | None = None
    #: files the FMU must contain, besides the front and the script
    required: tuple = ()
    #: sections of documentation/index.html: (heading, paragraphs)
    notes: tuple = ()


def _airfoil_stage(stage: Path, status_front: bool) -> tuple[list[Path], dict]:
    """The data folder: the default lattice's basis and build.json (start values, U_L, digest)."""
    import airfoil_rom as ar
    from airfoil_rom.cosim import spec

    slave = _load_script(AIRFOIL)
    data = stage / slave.DATA_DIR
    data.mkdir()
    lattice = ar.LatticeParams()
    basis_file = ar.export_basis(lattice, data)
    U_L = ar.flutter_speed(section=ar.SectionParams(), lattice=lattice, rom=ar.RomParams()).speed
    if abs(DEFAULT_U / (DEFAULT_U_FRACTION * U_L) - 1.0) > 1e-3:
        raise RuntimeError(f"DEFAULT_U = {DEFAULT_U} is not {DEFAULT_U_FRACTION} U_L ({U_L:.6g})")
    info = {
        "model": AIRFOIL.identifier,
        "library_version": ar.__version__,
        "source_digest": slave.fmi_layer.source_digest(stage / slave.PACKAGE_DIR),
        "U_flutter": U_L,
        "U_default": DEFAULT_U,
        "parameter_defaults": spec.parameter_defaults(U=DEFAULT_U),
        "lattice": dataclasses.asdict(lattice),
        "basis_file": basis_file.name,
        "status_front": status_front,
        "python_built_with": platform.python_version(),
    }
    (data / slave.BUILD_INFO).write_text(json.dumps(info, indent=2, sort_keys=True) + "\n")
    return [data], {"info": info, "summary": f"U_L = {U_L:.10g}, default U = {DEFAULT_U:g}"}


def _controller_stage(stage: Path, status_front: bool) -> tuple[list[Path], dict]:
    import airfoil_rom as ar

    slave = _load_script(CONTROLLER)
    path = stage / slave.BUILD_INFO
    path.write_text(json.dumps({"version": ar.__version__, "status_front": status_front}, indent=2) + "\n")
    return [path], {"summary": ""}


def _airfoil_table():
    from airfoil_rom.cosim import spec

    return spec.declaration_order()


def _controller_table():
    from airfoil_rom.cosim import control_spec

    return control_spec.declaration_order()


_HOST = (
    "It runs in the importer's CPython 3.10-3.13 on Linux x86-64, which must import numpy and scipy; "
    "the project's code and pythonfmu are bundled in resources/ and imported under private names "
    "(the host's modules and sys.path are left as they were). A non-Python host sets LD_PRELOAD to "
    "the shared libpython, PYTHONHOME to its installation (never a virtual environment) and "
    "PYTHONPATH to the site-packages with numpy and scipy: python build_fmu.py --host-env prints them.",
)
_CALLS = (
    "The FMI calls are checked first: NULL arrays, unknown value references and FMU states, sizes, "
    "and FMI 2.0's call sequence are fmi2Error with a logged message, and the instance stays usable. "
    "Warnings and errors reach the logger whatever loggingOn; information messages (logInfo) only "
    "with logging on. fmi2DoStep is synchronous (canRunAsynchronuously = false): fmi2CancelStep has "
    "nothing to cancel.",
)
_DERIVATIVES = (
    "Input derivatives of order 1 (fmi2SetRealInputDerivatives, canInterpolateInputs = true) make an "
    "input linear over the following steps, until the next set of its value or derivative; without "
    "them the inputs are held, but for the uniform gust, which a causal first-order hold takes from "
    "its previous value to the new one over the next step (docs/gust.md). Another order, an unknown "
    "value reference or a non-input is fmi2Error.",
)

AIRFOIL = FmuSpec(
    identifier="AeroelasticAirfoil",
    script=SRC / "aeroelastic_airfoil_fmu.py",
    flags={
        "canHandleVariableCommunicationStepSize": True,
        "canGetAndSetFMUstate": True,
        "canSerializeFMUstate": True,
        "canInterpolateInputs": True,  # through the status front (pythonfmu's binary refuses them)
    },
    stage=_airfoil_stage,
    table=_airfoil_table,
    required=("resources/airfoil_rom/__init__.py", "resources/airfoil_rom/cosim/session.py",
              "resources/airfoil_fmu_data/build.json"),
    notes=(
        ("Host set-up", _HOST),
        ("Calls", _CALLS + _DERIVATIVES),
        (
            "Limits",
            (
                "A divergent motion (|alpha| = 60 deg or |h/b| = 100) ends the run: fmi2DoStep returns "
                "fmi2Discard, fmi2GetBooleanStatus(fmi2Terminated) is true and "
                "fmi2GetRealStatus(fmi2LastSuccessfulTime) is the time reached.",
                "One fmi2DoStep takes at most 100000 internal steps of at most max_step; a longer step "
                "is refused with fmi2Error (the run goes on).",
                "FMU states are checked in full before they are restored: a damaged or forged state, or "
                "one with other fixed parameters than the instance, is refused with fmi2Error. Their "
                "SHA-256 trailer is a damage check, not a proof of origin.",
            ),
        ),
    ),
)
CONTROLLER = FmuSpec(
    identifier="PitchController",
    script=SRC / "pitch_controller_fmu.py",
    flags={"canHandleVariableCommunicationStepSize": True},
    stage=_controller_stage,
    table=_controller_table,
    required=("resources/airfoil_rom/control.py", "resources/pitch_controller_build.json"),
    notes=(("Host set-up", _HOST), ("Calls", _CALLS)),
)
SPECS = {spec.identifier: spec for spec in (AIRFOIL, CONTROLLER)}


def _load_script(spec: FmuSpec):
    """The slave module of ``spec`` (imported from fmu_src/ under its own name)."""
    import importlib

    return importlib.import_module(spec.script.stem)


def _layer(spec: FmuSpec = None):
    """The slaves' fmi_layer (as the slave script loaded it: under its private name)."""
    return _load_script(spec or AIRFOIL).fmi_layer


# -- the front ---------------------------------------------------------------------------------


def _c_string(text: str) -> str:
    return json.dumps(text)  # ASCII with C-compatible escapes


def front_config(md_xml: bytes, spec: FmuSpec) -> str:
    """``front_config.h`` for the FMU ``spec`` whose modelDescription.xml is ``md_xml``."""
    layer = _layer(spec)
    root = ElementTree.fromstring(md_xml)
    rows = []
    for slot, sv in enumerate(root.iter("ScalarVariable")):
        kind = next((c.tag for c in sv if c.tag in _TYPES), None)
        causality = _CAUSALITY[sv.get("causality", "local")]
        rows.append((int(sv.get("valueReference")), _TYPES.index(kind), causality, slot, sv.get("name")))
    if any(slot != vr for vr, _, _, slot, _ in rows):
        raise RuntimeError("the value references are not the ModelVariables indices the channel's slots are")
    rows.sort()  # by (vr, type): the front looks variables up by binary search
    row = "    {{{}u, FMU_{}, {}, {}, {}}},"
    variables = [row.format(v, _TYPES[t].upper(), c, k, _c_string(n)) for v, t, c, k, n in rows]
    categories = [c.get("name") for c in root.iter("Category")]
    can_state = root.find("CoSimulation").get("canGetAndSetFMUstate") == "true"
    can_interpolate = root.find("CoSimulation").get("canInterpolateInputs") == "true"
    lines = [
        f"/* generated by build_fmu.py for {spec.identifier}; do not edit */",
        f"#define SHIM_INNER {_c_string(spec.identifier + '_pythonfmu.so')}",
        f"#define SHIM_GUID {_c_string(root.get('guid'))}",
        f"#define SHIM_CHANNEL_VR {layer.CHANNEL_VR}u",
        f"#define SHIM_PROBE_VR {layer.PROBE_VR}u",
        f"#define SHIM_CHANNEL_MAGIC {layer.CHANNEL_MAGIC}u",
        f"#define SHIM_CHANNEL_SLOTS {layer.CHANNEL_SLOTS}",
        f"#define SHIM_CHANNEL_SIZE {layer.ctypes.sizeof(layer.Channel)}",
        f"#define SHIM_CAN_GET_SET_STATE {int(can_state)}",
        f"#define SHIM_CAN_INTERPOLATE_INPUTS {int(can_interpolate)}",
        f"#define SHIM_DERIVATIVE_VR_BASE {layer.DERIVATIVE_VR_BASE}u",
        *(f"#define SHIM_PHASE_{name.upper()} {code}" for name, code in layer.PHASES.items()),
        "#define SHIM_VARIABLES { \\",
        " \\\n".join(variables) + " \\",
        "}",
        "#define SHIM_LOG_CATEGORIES {" + ", ".join(_c_string(c) for c in categories) + "}",
        "",
    ]
    return "\n".join(lines)


def compile_front(out_dir: Path, config: str, identifier: str, cc: str | None = None) -> Path:
    """Compile the front with ``config`` (front_config.h) into ``out_dir``; RuntimeError if that
    is not possible or the compiler warns."""
    if platform.system() != "Linux" or platform.machine() not in ("x86_64", "AMD64"):
        raise RuntimeError(
            f"the status front is built for Linux x86-64 only, not {platform.system()} {platform.machine()}"
        )
    cc = cc or os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise RuntimeError("no C compiler found (set $CC)")
    (out_dir / "front_config.h").write_text(config)
    lib = out_dir / f"{identifier}.so"
    # -z nodelete: like pythonfmu's library (which C++ unique symbols keep loaded), the front
    # stays loaded until the process exits, so its exit handler runs at exit, not at dlclose
    cmd = [cc, *CFLAGS, "-Wl,-z,nodelete", f"-I{out_dir}", f"-I{FRONT / 'include'}", "-o", str(lib)]
    cmd += [str(p) for p in sorted(FRONT.glob("*.c"))] + ["-ldl", "-lpthread", "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0 or proc.stderr.strip():
        raise RuntimeError(f"compiling the status front failed or warned:\n{' '.join(cmd)}\n{proc.stderr}")
    return lib


# -- the zip ------------------------------------------------------------------------------------


def entry_stub(module: str, class_name: str, digest: str) -> str:
    """The module pythonfmu's library imports (named in slavemodule.txt): it loads the slave
    script ``module``.py beside it under the private name ``_<module>_<digest>``.

    pythonfmu 0.7.0 imports this module with the resources folder at the front of sys.path
    (which the front removes again at once) and executes its source again at every
    fmi2Instantiate, keeping the classes that run defines alive and dropping one reference to
    the module's dict that it does not own. On this stub each instantiation costs one lookup,
    the only class kept is the slave's own, the stub gives its dict the reference back, and no
    module of the FMU is imported under a public name.
    """
    return (
        f'"""pythonfmu entry module of this FMU (written by build_fmu.py): loads {module}.py privately."""\n'
        "import ctypes as _ctypes\n\n"
        "# pythonfmu 0.7.0 releases one reference to this dict after each execution of this file\n"
        "_ctypes.pythonapi.Py_IncRef(_ctypes.py_object(globals()))\n"
        "import importlib.util as _util  # noqa: E402\n"
        "import sys as _sys  # noqa: E402\n\n"
        f'_name = "_{module}_{digest}"\n'
        "if _name not in _sys.modules:\n"
        f'    _spec = _util.spec_from_file_location(_name, __file__.rsplit("/", 1)[0] + "/{module}.py")\n'
        "    _sys.modules[_name] = _util.module_from_spec(_spec)\n"
        "    try:\n"
        "        _spec.loader.exec_module(_sys.modules[_name])\n"
        "    except BaseException:\n"
        "        del _sys.modules[_name]\n"
        "        raise\n"
        f"{class_name} = _sys.modules[_name].{class_name}\n"
    )


def _rewrite_zip(fmu: Path, replace: dict[str, bytes], drop: Callable[[str], bool] = lambda n: False):
    """Rewrite ``fmu`` with entries replaced/added from ``replace``, and without those ``drop``
    selects (compressed)."""
    tmp = fmu.with_suffix(".tmp")
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if item.filename in replace or drop(item.filename):
                continue
            zout.writestr(item.filename, zin.read(item.filename), zipfile.ZIP_DEFLATED)
        for name, payload in replace.items():
            zout.writestr(name, payload, zipfile.ZIP_DEFLATED)
    os.replace(tmp, fmu)


def _other_platform(name: str) -> bool:
    parts = name.split("/")
    return len(parts) > 2 and parts[0] == "binaries" and parts[1] != PLATFORM


def _documentation(md_xml: bytes, spec: FmuSpec) -> bytes:
    """documentation/index.html from the model description (tools/variable_table.py's rows)."""
    path = ROOT / "tools" / "variable_table.py"
    module_spec = importlib.util.spec_from_file_location("_variable_table", path)
    table = importlib.util.module_from_spec(module_spec)
    module_spec.loader.exec_module(table)
    return table.html_document(md_xml, [(h, list(p)) for h, p in spec.notes]).encode()


def finish_zip(fmu: Path, spec: FmuSpec, md_xml: bytes, front: Path | None) -> None:
    """The stable GUID's model description, the front in, pythonfmu's library renamed, other
    platforms out, the entry stub and the documentation in."""
    slave = _load_script(spec)
    base = f"binaries/{PLATFORM}/{spec.identifier}"
    with zipfile.ZipFile(fmu) as z:
        inner = z.read(f"{base}.so")
    class_name = _slave_class(md_xml, slave, spec)
    digest = hashlib.sha256(spec.script.read_bytes()).hexdigest()[:16]
    stub = f"_{spec.script.stem}_entry_{digest}"
    replace = {
        "modelDescription.xml": md_xml,
        "resources/slavemodule.txt": stub.encode(),
        f"resources/{stub}.py": entry_stub(spec.script.stem, class_name, digest).encode(),
        "documentation/index.html": _documentation(md_xml, spec),
    }
    if front is not None:
        replace[f"{base}.so"] = front.read_bytes()
        replace[f"{base}_pythonfmu.so"] = inner
    _rewrite_zip(fmu, replace, drop=_other_platform)


def _slave_class(md_xml: bytes, slave, spec: FmuSpec) -> str:
    """The name of the script's Fmi2Slave class whose model name the FMU has."""
    from pythonfmu import Fmi2Slave

    classes = [
        name
        for name, obj in vars(slave).items()
        if isinstance(obj, type) and issubclass(obj, Fmi2Slave) and obj.__module__ == slave.__name__
    ]
    model = ElementTree.fromstring(md_xml).get("modelName")
    if model in classes:
        return model
    if len(classes) != 1:
        raise RuntimeError(f"{spec.script.name}: cannot tell the slave class among {classes}")
    return classes[0]


# -- checks -------------------------------------------------------------------------------------


def _flags(spec: FmuSpec, status_front: bool = True) -> dict:
    """The CoSimulation flags of ``spec`` as built: input derivatives only through the status front."""
    return {k: v for k, v in spec.flags.items() if status_front or k != "canInterpolateInputs"}


def check_model_description(fmu: Path, spec: FmuSpec = AIRFOIL, status_front: bool = True) -> list[str]:
    """This project's own checks of modelDescription.xml and the files (beyond fmpy's validation)."""
    ident = spec.identifier
    with zipfile.ZipFile(fmu) as z:
        md_xml = z.read("modelDescription.xml")
        names = set(z.namelist())
    root = ElementTree.fromstring(md_xml)
    problems = []
    if root.get("modelName") != ident:
        problems.append(f"modelName is {root.get('modelName')!r}")
    for attr in ("version", "license", "author"):
        if not root.get(attr):
            problems.append(f"the model description has no {attr}")
    if root.find("DefaultExperiment") is None:
        problems.append("no DefaultExperiment")
    if stable_guid(md_xml)[1] != root.get("guid"):
        problems.append("the GUID is not the model description's digest")
    cs = root.find("CoSimulation")
    if cs is None or cs.get("modelIdentifier") != ident:
        problems.append("no CoSimulation element with modelIdentifier " + ident)
    else:
        expected = {"canRunAsynchronuously": False, "canInterpolateInputs": False}
        expected.update(_flags(spec, status_front))
        for flag, value in expected.items():
            if cs.get(flag) != str(value).lower():
                problems.append(f"CoSimulation {flag} is {cs.get(flag)!r}, not {str(value).lower()!r}")
    for tag in ("UnitDefinitions", "ModelStructure/InitialUnknowns", "LogCategories"):
        if root.find(tag) is None:
            problems.append(f"no {tag}")
    declared = {}
    for sv in root.iter("ScalarVariable"):
        declared[sv.get("name")] = sv
        if not sv.get("description"):
            problems.append(f"variable {sv.get('name')} has no description")
        real = sv.find("Real")
        if real is not None and not real.get("unit"):
            problems.append(f"variable {sv.get('name')} has no unit")
    if spec.table is not None:
        for v in spec.table():
            node = declared.get(v.name)
            if node is None:
                problems.append(f"variable {v.name} is missing")
                continue
            typed = next(iter(node))
            for bound, attr in ((v.lo, "min"), (v.hi, "max")):
                if bound is not None and typed.get(attr) is None:
                    problems.append(f"variable {v.name} has a range but no {attr}")
    needed = [f"binaries/{PLATFORM}/{ident}.so", f"resources/{spec.script.name}", "resources/slavemodule.txt"]
    needed += [f"resources/{name}" for name in BUNDLED if (SRC / name).is_file()]
    needed += list(spec.required) + ["documentation/index.html"]
    problems += [f"{n} is missing from the FMU" for n in needed if n not in names]
    others = sorted({n.split("/")[1] for n in names if _other_platform(n)})
    if others:
        problems.append(f"binaries for platforms that are not built and tested here: {others}")
    return problems


# -- the pipeline --------------------------------------------------------------------------------


def _stage(spec: FmuSpec, stage: Path, status_front: bool) -> tuple[list[Path], dict]:
    """Copy BUNDLED into ``stage`` and run the FMU's own staging; (project files, info)."""
    project_files = []
    for name in BUNDLED:
        src, dst = SRC / name, stage / name
        if src.is_dir():
            shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info"))
        else:
            shutil.copyfile(src, dst)
        project_files.append(dst)
    extra = {"summary": ""}
    if spec.stage is not None:
        folders, extra = spec.stage(stage, status_front)
        project_files += folders
    return project_files, extra


def build_fmu(
    spec: FmuSpec, dest: str | os.PathLike, status_front: bool = True, verbose: bool = True
) -> Path:
    """Build the FMU ``spec`` into ``dest`` (a folder, or a file name ending in .fmu); return its path."""
    import pythonfmu
    from fmpy.validation import validate_fmu
    from pythonfmu import FmuBuilder

    t0 = time.perf_counter()
    if pythonfmu.__version__ != PYTHONFMU_VERSION:
        print(f"warning: for pythonfmu {PYTHONFMU_VERSION}, not {pythonfmu.__version__}", file=sys.stderr)
    dest = Path(dest)
    target = dest if dest.suffix == ".fmu" else dest / f"{spec.identifier}.fmu"
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"{spec.identifier}_build_") as tmp:
        tmp = Path(tmp)
        stage = tmp / "stage"
        stage.mkdir()
        project_files, extra = _stage(spec, stage, status_front)
        files = dict(project_files=project_files, needsExecutionTool=True, **_flags(spec, status_front))
        out = Path(FmuBuilder.build_FMU(spec.script, dest=tmp / "out", **files))
        with zipfile.ZipFile(out) as z:
            md_xml, _ = stable_guid(z.read("modelDescription.xml"))
        front = compile_front(tmp, front_config(md_xml, spec), spec.identifier) if status_front else None
        finish_zip(out, spec, md_xml, front)
        problems = check_model_description(out, spec, status_front) + validate_fmu(str(out))
        if problems:
            raise RuntimeError(f"the {spec.identifier} FMU is not valid:\n  " + "\n  ".join(problems))
        part = target.with_name(target.name + ".part")
        shutil.copyfile(out, part)
        os.replace(part, target)
    if verbose:
        print(
            f"wrote {target} ({target.stat().st_size / 1024:.0f} KiB) in {time.perf_counter() - t0:.1f} s"
            + (f": {extra['summary']}" if extra.get("summary") else "")
            + f"; status front {'on' if front is not None else 'OFF'}; validate_fmu: no problem"
        )
    return target


def build(dest: str | os.PathLike = ROOT / "dist", status_front: bool = True, verbose: bool = True) -> Path:
    """Build ``AeroelasticAirfoil.fmu`` into ``dest`` (a folder, or a file name ending in .fmu)."""
    return build_fmu(AIRFOIL, dest, status_front=status_front, verbose=verbose)


def build_controller(dest: str | os.PathLike = ROOT / "dist", verbose: bool = True) -> Path:
    """Build ``PitchController.fmu`` (PD structural feedback, airfoil_rom bundled) into ``dest``."""
    return build_fmu(CONTROLLER, dest, verbose=verbose)


# -- the host environment ------------------------------------------------------------------------


def host_env() -> dict[str, str]:
    """The environment a non-Python FMI host needs to run these FMUs with this interpreter.

    ``LD_PRELOAD``: the shared libpython of the base installation (pythonfmu's library does
    not link it); ``PYTHONHOME``: that base installation (``sys.base_prefix``, never a virtual
    environment, which has no standard library); ``PYTHONPATH``: this environment's
    site-packages (numpy, scipy). RuntimeError if the interpreter has no shared libpython.
    """
    libdir, soname = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")
    lib = Path(libdir or "", soname or "")
    if not sysconfig.get_config_var("Py_ENABLE_SHARED") or not lib.is_file():
        raise RuntimeError(
            f"{sys.executable} has no shared libpython ({lib} not found): a non-Python host needs a "
            "CPython built with --enable-shared"
        )
    paths = sysconfig.get_paths()
    site = [paths["purelib"]] + ([paths["platlib"]] if paths["platlib"] != paths["purelib"] else [])
    return {"LD_PRELOAD": str(lib), "PYTHONHOME": sys.base_prefix, "PYTHONPATH": os.pathsep.join(site)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--dest", default=str(ROOT / "dist"), help="output folder or .fmu file (default: dist/)")
    p.add_argument(
        "--no-status-front",
        action="store_true",
        help="ship pythonfmu's binary alone (errors then surface as fmi2Discard or fmi2Fatal, not fmi2Error)",
    )
    p.add_argument("--no-controller", action="store_true", help="do not build PitchController.fmu")
    p.add_argument(
        "--no-native", action="store_true", help="do not build AeroelasticAirfoilNative.fmu (the model in C)"
    )
    p.add_argument(
        "--native",
        action="store_true",
        help="build only AeroelasticAirfoilNative.fmu, the model in C, with the lattice of --n-chord, "
        "--n-wake, --relaxation (its lattice is fixed at build)",
    )
    build_native.add_arguments(p)
    p.add_argument(
        "--host-env",
        action="store_true",
        help="print the environment a non-Python host needs (shell export lines) and exit",
    )
    args = p.parse_args(argv)
    if args.host_env:
        import shlex

        try:
            env = host_env()
        except RuntimeError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
        for name, value in env.items():
            print(f"export {name}={shlex.quote(value)}")
        return 0
    platforms = tuple(args.platforms.split(",")) if args.platforms else None
    dest = Path(args.dest)
    folder = dest.parent if dest.suffix == ".fmu" else dest
    if args.native:
        build_native.build_native(dest, args.n_chord, args.n_wake, args.relaxation, platforms=platforms)
        return 0
    build(dest, status_front=not args.no_status_front)
    if not args.no_controller:
        build_controller(folder)
    if not args.no_native:
        build_native.build_native(folder, args.n_chord, args.n_wake, args.relaxation, platforms=platforms)
    return 0


if __name__ == "__main__":
    sys.exit(main())
