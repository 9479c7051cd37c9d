#!/usr/bin/env python3
"""Build ``dist/AeroelasticAirfoilNative.fmu``: the aeroelastic airfoil as an FMI 2.0 co-simulation FMU in C.

Usage::

    python build_native.py [--dest DIR] [--n-chord 40] [--n-wake 200] [--relaxation W]
                           [--platforms linux64,win64]

The model runs in C with no Python at run time (``fmu_src/native``, the kernel
``fmu_src/airfoil_rom/kernel``, the FMI front's units ``fmu_src/fmi_front/fmu_{guard,log,registry,uri}``).
:func:`build_native`: the lattice basis into ``resources/``; the model description (the pythonfmu
slave's variables and structure, this FMU's name, capabilities, lattice and ``<SourceFiles>``);
``native_config.h`` generated from ``airfoil_rom.cosim.spec`` (checked against the model
description and the C sources); the linux64 binary (glibc <= 2.17, only ``fmi2*`` exported) and
the win64 one (msvcrt and KERNEL32 only); ``sources/``, ``documentation/index.html``, the zip and
its checks (``fmpy.validation.validate_fmu`` among them). docs/native.md describes each step.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path
from xml.etree import ElementTree

ROOT = Path(__file__).resolve().parent
SRC = ROOT / "fmu_src"
NATIVE = SRC / "native"
KERNEL = SRC / "airfoil_rom" / "kernel"
FRONT = SRC / "fmi_front"
if str(SRC) not in sys.path:
    sys.path.insert(0, str(SRC))
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from build_facts import DEFAULT_U, stable_guid  # noqa: E402  (beside this file)

IDENTIFIER = "AeroelasticAirfoilNative"
BASIS_FILE = "lattice_basis.bin"
#: the FMI front's units the native FMU links (the rest of fmu_src/fmi_front is the pythonfmu front)
FRONT_UNITS = ("fmu_guard", "fmu_log", "fmu_registry", "fmu_uri")
#: build-only headers of one platform (force-included, not part of a build from sources/)
BUILD_ONLY = ("glibc_compat.h",)
PLATFORMS = {"linux64": ("gcc", ".so"), "win64": ("x86_64-w64-mingw32-gcc", ".dll")}
WARNINGS = ("-Wall", "-Wextra", "-Werror")
LINUX_FLAGS = (
    "-std=c11",
    "-O2",
    "-fPIC",
    "-shared",
    "-fvisibility=hidden",
    "-DAK_API=",
    "-DNATIVE_GLIBC_COMPAT",
    "-include",
    "glibc_compat.h",
)
#: mingw: C99 printf (%zu) from mingw's own stdio; GCC's printf format checks are Microsoft's
#: there, so they are left to the linux64 build (the same sources)
WIN_FLAGS = (
    "-std=c11",
    "-O2",
    "-shared",
    "-DAK_API=",
    "-D__USE_MINGW_ANSI_STDIO=1",
    "-Wno-format",
    "-include",
    "win_compat.h",
    "-static",
    "-static-libgcc",
)
#: the newest glibc symbol version the linux64 binary may need (manylinux2014, RHEL 7)
GLIBC_TARGET = (2, 17)
#: the DLLs the win64 binary may import: the C runtime and the system
WIN_IMPORTS = {"KERNEL32.dll", "msvcrt.dll"}

_DESCRIPTION = (
    "Aeroelastic typical-section airfoil in plunge and pitch with a freeplay + cubic pitch spring, coupled "
    "to a "
    "reduced-order (R-mode) continuous-time unsteady vortex-lattice model (Zhao & Hu, J. Sound Vib. 276 "
    "(2004) "
    "491-510). Dimensionless: time is tau = omega_alpha t, lengths in semichords b, speed U = U_inf/(b "
    "omega_alpha). "
    "Native: the model in C (no Python, no numpy at run time; binaries for linux64 and win64, C sources in "
    "sources/); the lattice n_chord = {M}, n_wake = {W}, relaxation = {w} is fixed at build; inputs held "
    "over a "
    "communication step or, with fmi2SetRealInputDerivatives (order 1), linear over it."
)
_INPUT_NOTE = " [native FMU: with fmi2SetRealInputDerivatives (order 1) linear over the next step instead]"
_LATTICE_NOTE = (
    " [native FMU: fixed at build to {value}; another lattice is another build, build_native.py --n-chord M"
    " --n-wake N]"
)


def _table():
    """The FMU's variable table (one import: the table may move to a lower module)."""
    from airfoil_rom.cosim import spec

    return spec


def _slave_module():
    """The pythonfmu FMU's slave script, whose variables this FMU declares."""
    import importlib

    return importlib.import_module("aeroelastic_airfoil_fmu")


def _variable_table_tool():
    path = ROOT / "tools" / "variable_table.py"
    spec = importlib.util.spec_from_file_location("_variable_table_native", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# -- 1-2: the basis and the model description ------------------------------------------------------------


def _lattice(n_chord: int, n_wake: int, relaxation: float | None, shedding: str):
    """The lattice built (LatticeParams: relaxation None or 0 is the automatic w of n_chord)."""
    import airfoil_rom as ar

    return ar.LatticeParams(n_chord=n_chord, n_wake=n_wake, relaxation=relaxation or 0.0, shedding=shedding)


def _automatic_relaxation(lattice) -> float:
    from airfoil_rom.parameters import auto_relaxation

    return auto_relaxation(lattice.n_chord)


def model_description(lattice) -> bytes:
    """The model description: the pythonfmu slave's (its to_xml, as pythonfmu's builder calls it,
    with the start values build_fmu gives it), renamed, with this FMU's capabilities, lattice and
    sources, and a GUID that is its digest."""
    import airfoil_rom

    spec = _table()
    slave = _slave_module()
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / slave.DATA_DIR
        data.mkdir()
        info = {
            "parameter_defaults": spec.parameter_defaults(U=DEFAULT_U),
            "library_version": airfoil_rom.__version__,
        }
        (data / slave.BUILD_INFO).write_text(json.dumps(info))
        root = slave.AeroelasticAirfoil(instance_name="native-build", resources=tmp).to_xml()
    root.set("modelName", IDENTIFIER)
    root.set("generationTool", "airfoil-rom-fmu build_native.py")
    root.set("description", _DESCRIPTION.format(M=lattice.n_chord, W=lattice.n_wake, w=lattice.relaxation))
    cs = root.find("CoSimulation")
    cs.attrib.clear()
    cs.attrib.update(
        modelIdentifier=IDENTIFIER,
        needsExecutionTool="false",
        canHandleVariableCommunicationStepSize="true",
        canInterpolateInputs="true",
        maxOutputDerivativeOrder="0",
        canRunAsynchronuously="false",
        canBeInstantiatedOnlyOncePerProcess="false",
        canNotUseMemoryManagementFunctions="true",
        canGetAndSetFMUstate="true",
        canSerializeFMUstate="true",
        providesDirectionalDerivative="false",
    )
    files = ElementTree.SubElement(cs, "SourceFiles")
    for name in _source_names(".c"):
        ElementTree.SubElement(files, "File", name=name)
    auto = lattice.relaxation == _automatic_relaxation(lattice)  # relaxation 0 asks for the built w
    start = {
        "n_chord": lattice.n_chord,
        "n_wake": lattice.n_wake,
        "relaxation": 0.0 if auto else lattice.relaxation,
    }
    built = dict(
        start, relaxation=f"{lattice.relaxation!r}" + (" (0: the automatic w, this one)" if auto else "")
    )
    for sv in root.iter("ScalarVariable"):
        name, typed = sv.get("name"), next(iter(sv))
        if name in built:
            typed.set("start", repr(start[name]) if isinstance(start[name], float) else str(start[name]))
            sv.set("description", sv.get("description") + _LATTICE_NOTE.format(value=built[name]))
        elif sv.get("causality") == "input":
            sv.set("description", sv.get("description") + _INPUT_NOTE)
    md_xml = ElementTree.tostring(root, encoding="utf-8", xml_declaration=True)
    return stable_guid(md_xml)[0]


def strip_native_notes(description: str) -> str:
    """A variable's description without this FMU's note (the pythonfmu FMU's text)."""
    return re.sub(r" \[native FMU: [^\]]*\]$", "", description or "")


# -- 3: native_config.h ---------------------------------------------------------------------------------

_CAUSALITY = {
    "parameter": "FMU_PARAMETER",
    "calculatedParameter": "FMU_CALCULATED_PARAMETER",
    "input": "FMU_INPUT",
    "output": "FMU_OUTPUT",
}
_TYPE = {"real": "FMU_REAL", "integer": "FMU_INTEGER", "boolean": "FMU_BOOLEAN"}


def _c(x) -> str:
    """A C double literal that reads back as the same double (NAN, INFINITY spelled so)."""
    x = float(x)
    if x != x:
        return "NAN"
    if x in (float("inf"), float("-inf")):
        return "INFINITY" if x > 0 else "-INFINITY"
    return repr(x)


def _start(sv) -> float:
    typed = next(iter(sv))
    start = typed.get("start")
    if start is None:
        return float("nan")
    return {"true": 1.0, "false": 0.0}.get(start, None) if typed.tag == "Boolean" else float(start)


#: The header of the table's range checks (:func:`ranges_header`), written beside the sources
#: for this build and for the units' tests (tests/native_lib.py).
RANGES_HEADER = "parameter_ranges.h"


def ranges_header() -> str:
    """``parameter_ranges.h``: for every real parameter of the table a macro
    ``NAT_CHECK_<name>(msg, len, value)``, status.c's ``nat_check_range`` with the table's name and
    bounds, so that the C units write no parameter's name or range of their own."""
    from airfoil_rom.parameter_table import PARAMETER_TABLE

    def bound(x):
        return ("0", "0.0") if x is None else ("1", _c(float(x)))

    lines = [
        "/* generated by build_native.py from airfoil_rom.parameter_table; do not edit */",
        "/* NAT_CHECK_<name>(msg, len, value): status.h's nat_check_range with the table's bounds */",
        "#ifndef NATIVE_PARAMETER_RANGES_H",
        "#define NATIVE_PARAMETER_RANGES_H",
        "",
    ]
    for p in PARAMETER_TABLE:
        if p.kind != "real":
            continue
        (has_lo, lo), (has_hi, hi) = bound(p.lo), bound(p.hi)
        bounds = f"{has_lo}, {lo}, {int(p.lo_open)}, {has_hi}, {hi}, {int(p.hi_open)}"
        check = f'nat_check_range((msg), (len), "{p.name}", (value), {bounds})'
        lines.append(f"#define NAT_CHECK_{p.name}(msg, len, value) {check}")
    return "\n".join(lines + ["", "#endif", ""])


def config_header(md_xml: bytes, lattice) -> str:
    """``native_config.h`` for the model description ``md_xml`` and ``lattice``."""
    spec = _table()
    from airfoil_rom.integrator import ALPHA_LIMIT, H_LIMIT

    root = ElementTree.fromstring(md_xml)
    order = spec.declaration_order()
    svs = list(root.iter("ScalarVariable"))
    names = [sv.get("name") for sv in svs]
    if names != [v.name for v in order] or [int(sv.get("valueReference")) for sv in svs] != list(
        range(len(svs))
    ):
        raise RuntimeError(
            "the model description's variables are not the table's declaration order (vr = index)"
        )
    used = set(re.findall(r"\bNV_(\w+)", "".join(p.read_text() for p in NATIVE.glob("model*.c"))))
    missing = [n for n in names if n not in used]
    if missing:
        raise RuntimeError(
            f"the native model (fmu_src/native/model*.c) does not implement the table's {missing}"
        )
    session = [v.name for v in spec.PARAMETERS if v.session]
    rows, specs = [], []
    for slot, (v, sv) in enumerate(zip(order, svs, strict=True)):
        has_lo, has_hi = v.lo is not None, v.hi is not None
        rows.append(f'    {{{slot}u, {_TYPE[v.kind]}, {_CAUSALITY[v.causality]}, {slot}, "{v.name}"}},')
        checked = v.causality == "parameter" and (has_lo or has_hi)
        specs.append(
            f"    {{{_TYPE[v.kind]}, {_CAUSALITY[v.causality]}, {int(v.variability == 'tunable')}, "
            f"{int(v.session and v.causality == 'parameter')}, {int(checked)}, {_c(_start(sv))}, "
            f"{int(has_lo)}, {int(v.lo_open)}, {int(has_hi)}, {int(v.hi_open)}, "
            f'{_c(v.lo if has_lo else 0.0)}, {_c(v.hi if has_hi else 0.0)}, "{v.name}"}},'
        )
    categories = ", ".join(f'"{c.get("name")}"' for c in root.iter("Category"))
    slave = _slave_module()
    lines = [
        f"/* generated by build_native.py from airfoil_rom.cosim.spec for {IDENTIFIER}; do not edit */",
        "#ifndef NATIVE_CONFIG_H",
        "#define NATIVE_CONFIG_H",
        f'#define NATIVE_GUID "{root.get("guid")}"',
        f"#define NATIVE_N_VARIABLES {len(order)}",
        *(f"#define NV_{v.name} {slot}" for slot, v in enumerate(order)),
        "/* fmu_guard's table (by value reference) and the model's (by slot = value reference) */",
        "#define NATIVE_VARIABLE_TABLE { \\",
        " \\\n".join(rows) + " \\",
        "}",
        "#define NATIVE_VARIABLE_SPECS { \\",
        " \\\n".join(specs) + " \\",
        "}",
        "/* the session's parameters in validate_parameters' order */",
        "#define NATIVE_SESSION_ORDER {" + ", ".join(f"NV_{n}" for n in session) + "}",
        f"#define NATIVE_LOG_CATEGORIES {{{categories}}}",
        f'#define NATIVE_BASIS_FILE "{BASIS_FILE}"',
        f"#define NATIVE_N_CHORD {lattice.n_chord}",
        f"#define NATIVE_N_WAKE {lattice.n_wake}",
        f"#define NATIVE_RELAXATION {_c(lattice.relaxation)}",
        f"#define NATIVE_AUTO_RELAXATION {_c(_automatic_relaxation(lattice))}",
        f'#define NATIVE_SHEDDING "{lattice.shedding}"',
        f"#define NATIVE_SHEDDING_CODE {0 if lattice.shedding == 'paper' else 1}",
        f"#define NATIVE_INPUT_LIMIT {_c(spec.INPUT_LIMIT)}",
        f"#define NATIVE_GUST_LIMIT {_c(spec.GUST_LIMIT)}",
        f"#define NATIVE_FLAP_CMD_LIMIT {_c(spec.FLAP_CMD_LIMIT)}",
        f"#define NATIVE_ALPHA_LIMIT {_c(ALPHA_LIMIT)}",
        f"#define NATIVE_H_LIMIT {_c(H_LIMIT)}",
        f"#define NATIVE_MAX_INTERNAL_STEPS {int(slave.MAX_INTERNAL_STEPS)}",
        "#endif",
        "",
    ]
    return "\n".join(lines)


# -- 4: the binaries ----------------------------------------------------------------------------------


def _sources() -> list[Path]:
    """Every C source and header of the FMU (flat in sources/: the names do not collide)."""
    files = sorted(NATIVE.glob("*.[ch]")) + sorted(p for p in KERNEL.glob("*.[ch]") if p.name != "pyinit.c")
    for unit in FRONT_UNITS:
        files += [FRONT / f"{unit}.c", FRONT / f"{unit}.h"]
    files += sorted((FRONT / "include").glob("*.h"))
    names = [p.name for p in files]
    if len(set(names)) != len(names):
        raise RuntimeError(
            f"two sources have the same name: {sorted(n for n in names if names.count(n) > 1)}"
        )
    return files


def _source_names(suffix: str) -> list[str]:
    return [p.name for p in _sources() if p.suffix == suffix and p.name not in BUILD_ONLY]


def _run(cmd: list[str], what: str) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0 or proc.stderr.strip():
        raise RuntimeError(f"{what} failed or warned:\n{' '.join(cmd)}\n{proc.stderr}")


def compile_binary(platform: str, src_dir: Path, out: Path, jobs: int = 2) -> Path:
    """Compile the FMU's library for ``platform`` from the flat sources in ``src_dir`` (each file
    on its own, ``jobs`` at a time, then linked)."""
    from concurrent.futures import ThreadPoolExecutor

    cc, _ = PLATFORMS[platform]
    if shutil.which(cc) is None:
        raise RuntimeError(
            f"{platform}: the compiler {cc} is not installed (Debian: apt-get install "
            f"{'gcc' if platform == 'linux64' else 'gcc-mingw-w64-x86-64'})"
        )
    flags = [*(LINUX_FLAGS if platform == "linux64" else WIN_FLAGS), *WARNINGS, f"-I{src_dir}"]
    flags = [f for f in flags if f not in ("-shared", "-static", "-static-libgcc")]
    objects = out.parent / f"objects-{platform}"
    objects.mkdir(exist_ok=True)
    jobs_ = [(src_dir / n, objects / (Path(n).stem + ".o")) for n in _source_names(".c")]
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        for f in [
            pool.submit(_run, [cc, *flags, "-c", str(c), "-o", str(o)], f"compiling {c.name} for {platform}")
            for c, o in jobs_
        ]:
            f.result()
    objs = [str(o) for _, o in jobs_]
    if platform == "linux64":
        exports = out.parent / "exports.map"
        exports.write_text("{ global: fmi2*; local: *; };\n")
        cmd = [
            cc,
            "-shared",
            "-o",
            str(out),
            *objs,
            f"-Wl,--version-script={exports}",
            "-Wl,--no-undefined",
            "-lm",
            "-lpthread",
        ]
    else:
        cmd = [cc, "-shared", "-static", "-static-libgcc", "-o", str(out), *objs, "-lm", "-lpthread"]
    _run(cmd, f"linking the {platform} binary")
    return out


def glibc_versions(lib: Path) -> list[tuple[int, ...]]:
    """The GLIBC symbol versions the library needs (``objdump -T``)."""
    text = subprocess.run(["objdump", "-T", str(lib)], capture_output=True, text=True, check=True).stdout
    return sorted({tuple(int(x) for x in m.split(".")) for m in re.findall(r"\(GLIBC_([0-9.]+)\)", text)})


def win_imports(dll: Path) -> set[str]:
    """The DLLs the win64 binary imports (``objdump -p``)."""
    objdump = shutil.which("x86_64-w64-mingw32-objdump") or "objdump"
    text = subprocess.run([objdump, "-p", str(dll)], capture_output=True, text=True, check=True).stdout
    return set(re.findall(r"DLL Name: (\S+)", text))


def exported(lib: Path, platform: str) -> set[str]:
    """The functions the binary exports."""
    if platform == "linux64":
        text = subprocess.run(["objdump", "-T", str(lib)], capture_output=True, text=True, check=True).stdout
        return {line.split()[-1] for line in text.splitlines() if " .text" in line and "DF" in line}
    objdump = shutil.which("x86_64-w64-mingw32-objdump") or "objdump"
    text = subprocess.run([objdump, "-p", str(lib)], capture_output=True, text=True, check=True).stdout
    part = text.split("[Ordinal/Name Pointer] Table", 1)[-1].split("\n\n", 1)[0]
    return set(re.findall(r"\]\s+(\w+)", part))


def check_binary(lib: Path, platform: str) -> list[str]:
    """Problems of a binary: the glibc versions (linux64) or the imported DLLs (win64), the exports."""
    problems = []
    if platform == "linux64":
        newest = max(glibc_versions(lib), default=(0,))
        if newest > GLIBC_TARGET:
            problems.append(
                f"{lib.name} needs GLIBC_{'.'.join(map(str, newest))}, newer than the target "
                f"{'.'.join(map(str, GLIBC_TARGET))}"
            )
    else:
        extra = win_imports(lib) - WIN_IMPORTS
        if extra:
            problems.append(f"{lib.name} imports {sorted(extra)} (only {sorted(WIN_IMPORTS)} allowed)")
    others = sorted(n for n in exported(lib, platform) if not n.startswith("fmi2"))
    if others:
        problems.append(f"{lib.name} exports {others[:5]} besides the fmi2 functions")
    return problems


# -- 5: the zip and the checks ----------------------------------------------------------------------


_NOTES = (
    (
        "Host set-up",
        (
            "None: the binaries need only the C runtime and libm (linux64: glibc 2.17 or later; win64: "
            "msvcrt). A tool on another platform builds the C sources in sources/ (listed in "
            "<SourceFiles>: compile them together with the folder on the include path, link libm and "
            "the threads library).",
        ),
    ),
    (
        "Calls",
        (
            "The FMI calls are checked first: NULL arrays, unknown value references and FMU states, sizes, "
            "and "
            "FMI 2.0's call sequence are fmi2Error with a logged message, and the instance stays usable. "
            "Warnings "
            "and errors reach the logger whatever loggingOn; information messages (logInfo) only with "
            "logging "
            "on. fmi2DoStep is synchronous (canRunAsynchronuously = false): fmi2CancelStep has nothing to "
            "cancel. Inputs are held over a communication step; fmi2SetRealInputDerivatives (order 1) makes "
            "them "
            "linear over the next fmi2DoStep (canInterpolateInputs = true).",
        ),
    ),
    (
        "Limits",
        (
            "The lattice is fixed at build: n_chord, n_wake and relaxation accept only the built values "
            "(python build_fmu.py --native --n-chord M --n-wake N builds another).",
            "A divergent motion (|alpha| = 60 deg or |h/b| = 100) ends the run: fmi2DoStep returns "
            "fmi2Discard, "
            "fmi2GetBooleanStatus(fmi2Terminated) is true and fmi2GetRealStatus(fmi2LastSuccessfulTime) is "
            "the "
            "time reached.",
            "One fmi2DoStep takes at most 100000 internal steps of at most max_step; a longer step is "
            "refused "
            "with fmi2Error (the run goes on).",
            "FMU states are checked in full before they are restored: a damaged or forged state, or one with "
            "other fixed parameters than the instance, is refused with fmi2Error. Their CRC-32 is a damage "
            "check, not a proof of origin.",
        ),
    ),
)


def _documentation(md_xml: bytes) -> bytes:
    from fmpy import read_model_description

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "modelDescription.xml"
        path.write_bytes(md_xml)
        md = read_model_description(str(path), validate=False)
    return _variable_table_tool().html_page(md, [(h, list(p)) for h, p in _NOTES]).encode()


def check_fmu(fmu: Path) -> list[str]:
    """This module's checks of the built FMU (beyond fmpy's validation)."""
    problems = []
    with zipfile.ZipFile(fmu) as z:
        names = set(z.namelist())
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    if stable_guid(ElementTree.tostring(root, encoding="utf-8", xml_declaration=True))[1] != root.get("guid"):
        problems.append("the GUID is not the model description's digest")
    listed = {f.get("name") for f in root.iter("File")}
    needed = {f"sources/{n}" for n in _source_names(".c") + _source_names(".h")} | {f"resources/{BASIS_FILE}"}
    needed |= {"modelDescription.xml", "documentation/index.html", "sources/native_config.h"}
    needed.add(f"sources/{RANGES_HEADER}")
    problems += [f"{n} is missing from the FMU" for n in sorted(needed - names)]
    problems += [
        f"<SourceFiles> lists {n}, which sources/ lacks"
        for n in sorted(listed)
        if f"sources/{n}" not in names
    ]
    if not any(n.startswith("binaries/") for n in names):
        problems.append("no binary")
    return problems


def build_native(
    dest: str | os.PathLike = ROOT / "dist",
    n_chord: int = 40,
    n_wake: int = 200,
    relaxation: float | None = None,
    shedding: str = "paper",
    platforms: tuple[str, ...] | None = None,
    verbose: bool = True,
) -> Path:
    """Build the native FMU into ``dest`` (a folder, or a file name ending in .fmu); return its path.

    ``platforms``: the binaries to build (default: linux64, and win64 if its compiler is installed;
    a platform named explicitly whose compiler is missing is an error).
    """
    from fmpy.validation import validate_fmu

    from airfoil_rom.native_basis import write_native_basis

    t0 = time.perf_counter()
    if platforms is None:
        platforms = tuple(p for p in PLATFORMS if p == "linux64" or shutil.which(PLATFORMS[p][0]))
    unknown = [p for p in platforms if p not in PLATFORMS]
    if unknown:
        raise ValueError(f"unknown platform(s) {unknown}; valid: {sorted(PLATFORMS)}")
    lattice = _lattice(n_chord, n_wake, relaxation, shedding)
    dest = Path(dest)
    target = dest if dest.suffix == ".fmu" else dest / f"{IDENTIFIER}.fmu"
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"{IDENTIFIER}_build_") as tmp:
        tmp = Path(tmp)
        src = tmp / "sources"
        src.mkdir()
        for f in _sources():
            shutil.copyfile(f, src / f.name)
        basis = write_native_basis(tmp / BASIS_FILE, lattice)
        md_xml = model_description(lattice)
        (src / "native_config.h").write_text(config_header(md_xml, lattice))
        (src / RANGES_HEADER).write_text(ranges_header())
        binaries, problems = {}, []
        for platform in platforms:
            suffix = PLATFORMS[platform][1]
            lib = compile_binary(platform, src, tmp / f"{IDENTIFIER}{suffix}")
            problems += check_binary(lib, platform)
            binaries[f"binaries/{platform}/{IDENTIFIER}{suffix}"] = lib.read_bytes()
        out = tmp / f"{IDENTIFIER}.fmu"
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", md_xml)
            for name, payload in binaries.items():
                z.writestr(name, payload)
            z.write(basis, f"resources/{BASIS_FILE}")
            for f in sorted(src.iterdir()):
                if f.name not in BUILD_ONLY:
                    z.write(f, f"sources/{f.name}")
            z.writestr("documentation/index.html", _documentation(md_xml))
        problems += check_fmu(out) + validate_fmu(str(out))
        if problems:
            raise RuntimeError(f"the {IDENTIFIER} FMU is not valid:\n  " + "\n  ".join(problems))
        part = target.with_name(target.name + ".part")
        shutil.copyfile(out, part)
        os.replace(part, target)
    if verbose:
        print(
            f"wrote {target} ({target.stat().st_size / 1024:.0f} KiB) in {time.perf_counter() - t0:.1f} s: "
            f"{', '.join(platforms)}; lattice n_chord = {lattice.n_chord}, n_wake = {lattice.n_wake}, "
            f"relaxation = {lattice.relaxation:g}; validate_fmu: no problem"
        )
    return target


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The native build's options (for build_fmu.py --native too)."""
    p.add_argument("--n-chord", type=int, default=40, help="M, chord elements of the lattice (default 40)")
    p.add_argument("--n-wake", type=int, default=200, help="wake elements of the lattice (default 200)")
    p.add_argument(
        "--relaxation", type=float, default=None, help="w of the last wake element (default 0.996)"
    )
    p.add_argument(
        "--platforms",
        default=None,
        help="comma-separated binaries to build (default: linux64, and win64 if x86_64-w64-mingw32-gcc "
        "is installed)",
    )


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--dest", default=str(ROOT / "dist"), help="output folder or .fmu file name (default: dist/)"
    )
    add_arguments(p)
    args = p.parse_args(argv)
    platforms = tuple(args.platforms.split(",")) if args.platforms else None
    build_native(args.dest, args.n_chord, args.n_wake, args.relaxation, platforms=platforms)
    return 0


if __name__ == "__main__":
    sys.exit(main())
