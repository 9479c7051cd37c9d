"""The native FMU's C units (``fmu_src/native``) built into a shared library and called through ctypes.

The tests compile every ``fmu_src/native/*.c`` with the system C compiler (``gcc -std=c99 -Wall
-Wextra -Werror -O2``, the flags the units must pass) into a temporary folder once per test
process, and wrap the entry points in small Python functions that return numpy arrays. A test that
cannot build the library skips with the compiler's reason.

The structs below mirror ``basis.h``, ``assembly.h`` and ``flutter.h`` field for field; every entry
point has its argument types declared (ctypes would otherwise pass a ``size_t`` as a 32-bit int).
"""

from __future__ import annotations

import atexit
import ctypes
import functools
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

from airfoil_rom.parameters import FlapParams, RomParams, SectionParams

NATIVE_DIR = Path(__file__).resolve().parents[1] / "fmu_src" / "native"
#: the C units of part 1 (linear algebra, basis, assembly, U_L, status): no FMI, no kernel, no
#: globals. The FMU's own files (model*.c: the model over the kernel; fmi_native*.c: the FMI entry
#: points and their registries; win_compat.c) need the generated native_config.h and are built by
#: build_native.py (tests/test_native_fmu*.py); the units here need only its parameter_ranges.h.
UNIT_SOURCES = tuple(
    p for p in sorted(NATIVE_DIR.glob("*.c")) if not p.name.startswith(("model", "fmi_native", "win_compat"))
)
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-O2"]
MSG_LEN = 1024
#: the library's status codes (status.h)
NAT_OK, NAT_EINVAL, NAT_ENOMEM, NAT_ESINGULAR, NAT_EBASIS, NAT_ENOCONV, NAT_EDEFECTIVE, NAT_ENOFLUTTER = (
    range(8)
)

_D = ctypes.POINTER(ctypes.c_double)
_VP = ctypes.c_void_p
_SECTION_FIELDS = ("mu", "a", "x_alpha", "r_alpha", "omega_ratio", "zeta_h", "zeta_alpha")


class NativeError(RuntimeError):
    """A failed call: ``code`` is the status of status.h, the message the unit's."""

    def __init__(self, code: int, message: str):
        super().__init__(message)
        self.code = code


class CBasis(ctypes.Structure):
    _fields_ = [(n, ctypes.c_int) for n in ("n_chord", "n_wake", "shedding", "n_nyquist")]
    _fields_ += [(n, ctypes.c_double) for n in ("relaxation", "logm_error", "dx")]
    _fields_ += [(n, _D) for n in ("P", "PKwPsi", "PKwBcinvCc", "Bq", "lam_diag", "lam_off")]
    _fields_ += [("second_of_pair", ctypes.POINTER(ctypes.c_ubyte)), ("block_", _VP)]


class CSection(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in _SECTION_FIELDS]


class CRom(ctypes.Structure):
    _fields_ = [("n_modes", ctypes.c_int), ("static_correction", ctypes.c_int)]


class CFlap(ctypes.Structure):
    _fields_ = [("enabled", ctypes.c_int)] + [(n, ctypes.c_double) for n in ("hinge", "omega", "zeta")]


class CConfig(ctypes.Structure):
    _fields_ = [("section", CSection), ("rom", CRom), ("flap", CFlap), ("gust_convected", ctypes.c_int)]
    _fields_ += [("U", ctypes.c_double)]


_SYSTEM_INTS = ("n_aero", "n_dof", "n", "n_chord", "n_in", "i_h", "i_alpha", "i_beta", "i_hdot")
_SYSTEM_INTS += ("i_alphadot", "i_betadot", "gust_convected")


class CSystem(ctypes.Structure):
    _fields_ = [(n, ctypes.c_int) for n in _SYSTEM_INTS]
    _fields_ += [(n, ctypes.c_double) for n in ("U", "dx", "hinge", "inv_inertia")]
    _fields_ += [(n, _D) for n in ("A_bar", "B_bar", "A0", "A_lin", "e", "B_in", "B_g", "T_g", "B_ghat")]
    _fields_ += [(n, _D) for n in ("Ga_g", "Ly", "Lyd")]
    _fields_ += [("Lg", ctypes.c_double * 3), ("Lgd", ctypes.c_double * 3)]
    _fields_ += [(n, _D) for n in ("B_G", "T_G", "B_Ghat", "Ga_G", "Lg_G", "Lgd_G", "x_colloc", "delays")]
    _fields_ += [("block_", _VP), ("capacity_", ctypes.c_size_t)]


class CFlutterOptions(ctypes.Structure):
    _fields_ = [("U_min", ctypes.c_double), ("U_max", ctypes.c_double), ("n_grid", ctypes.c_int)]
    _fields_ += [("xtol", ctypes.c_double), ("rtol", ctypes.c_double)]


class CFlutterPoint(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("speed", "frequency", "bracket_lo", "bracket_hi")]
    _fields_ += [("n_evaluations", ctypes.c_int)]


_SIZE, _INT, _DBL, _MSG = ctypes.c_size_t, ctypes.c_int, ctypes.c_double, ctypes.c_char_p
_SIGNATURES = {
    "nat_inverse": [_INT, _VP, _VP, _MSG, _SIZE],
    "nat_solve": [_INT, _VP, _VP, _INT, _MSG, _SIZE],
    "nat_cinverse": [_INT, _VP, _VP, _MSG, _SIZE],
    "nat_eigvals": [_INT, _VP, _VP, _VP, _MSG, _SIZE],
    "nat_eig": [_INT, _VP, _VP, _VP, _VP, _MSG, _SIZE],
    "nat_eig_complex": [_INT, _VP, _VP, _VP, _MSG, _SIZE],
    "nat_cond2": [_INT, _VP, _VP, _VP, _MSG, _SIZE],
    "nat_eig_decompose": [_INT, _VP, _DBL, _VP, _VP, _VP, _VP, _MSG, _SIZE],
    "nat_basis_parse": [ctypes.c_char_p, _SIZE, _VP, _MSG, _SIZE],
    "nat_basis_load": [ctypes.c_char_p, _VP, _MSG, _SIZE],
    "nat_basis_free": [_VP],
    "nat_basis_check_modes": [_VP, _INT, _MSG, _SIZE],
    "nat_crc32": [ctypes.c_char_p, _SIZE],
    "nat_config_check": [_VP, _VP, _MSG, _SIZE],
    "nat_system_assemble": [_VP, _VP, _VP, _MSG, _SIZE],
    "nat_system_free": [_VP],
    "nat_flutter_default_options": [_VP],
    "nat_flutter_speed": [_VP, _VP, _VP, _VP, _VP, _MSG, _SIZE],
    "nat_flap_geometry": [_INT, _DBL, _VP, _VP, _MSG, _SIZE],
}


def _build_script():
    """The project's build_native module (beside fmu_src/, not a package)."""
    import sys

    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    import build_native

    return build_native


@functools.cache
def generated_include() -> str:
    """The -I flag of a folder with the units' generated header (build_native.ranges_header: the
    parameter table's range checks), written once per test process."""
    build_native = _build_script()
    folder = Path(tempfile.mkdtemp(prefix="native-generated-"))
    atexit.register(shutil.rmtree, folder, True)
    (folder / build_native.RANGES_HEADER).write_text(build_native.ranges_header())
    return f"-I{folder}"


@functools.lru_cache(maxsize=1)
def _build() -> tuple[ctypes.CDLL | None, str, tuple[Path, ...]]:
    """(library, why not, object files): each unit compiled with CFLAGS, two at a time, then linked."""
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        return None, "no C compiler (gcc or cc) on PATH to build fmu_src/native", ()
    folder = Path(tempfile.mkdtemp(prefix="native-units-"))
    atexit.register(shutil.rmtree, folder, True)
    include = generated_include()
    sources = UNIT_SOURCES
    objects = tuple(folder / (src.stem + ".o") for src in sources)
    procs = []
    for src, obj in zip(sources, objects, strict=True):
        if len(procs) >= 2:
            procs.pop(0).wait()
        cmd = [cc, *CFLAGS, include, "-fPIC", "-c", str(src), "-o", str(obj)]
        procs.append(subprocess.Popen(cmd, stderr=subprocess.DEVNULL))  # messages: the re-run below
    for p in procs:
        p.wait()
    lib = folder / "libnative_units.so"
    link = subprocess.run(
        [cc, "-shared", "-o", str(lib), *map(str, objects), "-lm"], capture_output=True, text=True
    )
    if not all(o.exists() for o in objects) or link.returncode != 0:
        # report the first unit that does not compile, with the compiler's messages
        for src in sources:
            cmd = [cc, *CFLAGS, include, "-fPIC", "-c", str(src), "-o", os.devnull]
            proc = subprocess.run(cmd, capture_output=True, text=True)
            if proc.returncode != 0:
                raise RuntimeError(f"{cc} {' '.join(CFLAGS)} {src.name} failed:\n{proc.stderr}")
        raise RuntimeError(f"linking {lib.name} failed:\n{link.stderr}")
    dll = ctypes.CDLL(str(lib))
    for name, args in _SIGNATURES.items():
        fn = getattr(dll, name)
        fn.argtypes = args
        fn.restype = ctypes.c_ulong if name == "nat_crc32" else (None if name.endswith("_free") else _INT)
    dll.nat_flutter_default_options.restype = None
    return dll, "", objects


def native_lib() -> ctypes.CDLL:
    """The built library; skips the calling test (with the reason) where there is no compiler."""
    dll, why, _ = _build()
    if dll is None:
        pytest.skip(why)
    return dll


def native_objects() -> tuple[Path, ...]:
    """The object files the library was linked from (compiled with CFLAGS and -fPIC)."""
    native_lib()
    return _build()[2]


def _ptr(a: np.ndarray) -> int:
    return a.ctypes.data


def _check(rc: int, msg) -> None:
    if rc != NAT_OK:
        raise NativeError(rc, msg.value.decode())


def _real(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float)


# ---- linalg ------------------------------------------------------------------------------------


def inverse(a) -> np.ndarray:
    a = _real(a)
    out = np.empty_like(a)
    msg = ctypes.create_string_buffer(MSG_LEN)
    _check(native_lib().nat_inverse(a.shape[0], _ptr(a), _ptr(out), msg, MSG_LEN), msg)
    return out


def cinverse(a) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=complex)
    out = np.empty_like(a)
    msg = ctypes.create_string_buffer(MSG_LEN)
    _check(native_lib().nat_cinverse(a.shape[0], _ptr(a), _ptr(out), msg, MSG_LEN), msg)
    return out


def eigvals(a) -> np.ndarray:
    """Eigenvalues-only path (nat_eigvals), as complex."""
    a = _real(a)
    n = a.shape[0]
    wr, wi = np.empty(n), np.empty(n)
    msg = ctypes.create_string_buffer(MSG_LEN)
    _check(native_lib().nat_eigvals(n, _ptr(a), _ptr(wr), _ptr(wi), msg, MSG_LEN), msg)
    return wr + 1j * wi


def eig_real(a) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """nat_eig: (wr, wi, v) in LAPACK dgeev's real layout."""
    a = _real(a)
    n = a.shape[0]
    wr, wi, v = np.empty(n), np.empty(n), np.empty((n, n))
    msg = ctypes.create_string_buffer(MSG_LEN)
    _check(native_lib().nat_eig(n, _ptr(a), _ptr(wr), _ptr(wi), _ptr(v), msg, MSG_LEN), msg)
    return wr, wi, v


def eig(a) -> tuple[np.ndarray, np.ndarray]:
    """nat_eig_complex: (d, V) as numpy.linalg.eig returns them."""
    a = _real(a)
    n = a.shape[0]
    d, v = np.empty(n, complex), np.empty((n, n), complex)
    msg = ctypes.create_string_buffer(MSG_LEN)
    _check(native_lib().nat_eig_complex(n, _ptr(a), _ptr(d), _ptr(v), msg, MSG_LEN), msg)
    return d, v


def cond2(v, w) -> float:
    v, w = np.ascontiguousarray(v, complex), np.ascontiguousarray(w, complex)
    c = ctypes.c_double()
    msg = ctypes.create_string_buffer(MSG_LEN)
    _check(native_lib().nat_cond2(v.shape[0], _ptr(v), _ptr(w), ctypes.addressof(c), msg, MSG_LEN), msg)
    return c.value


def eig_decompose(a, max_cond: float = 1e12):
    """nat_eig_decompose: (code, message, d, V, V^-1, cond); the arrays are filled also on NAT_EDEFECTIVE."""
    a = _real(a)
    n = a.shape[0]
    d, v, vinv = np.empty(n, complex), np.empty((n, n), complex), np.empty((n, n), complex)
    c = ctypes.c_double(np.nan)
    msg = ctypes.create_string_buffer(MSG_LEN)
    rc = native_lib().nat_eig_decompose(
        n, _ptr(a), max_cond, _ptr(d), _ptr(v), _ptr(vinv), ctypes.addressof(c), msg, MSG_LEN
    )
    return rc, msg.value.decode(), d, v, vinv, c.value


def flap_geometry(n_chord: int, hinge: float) -> tuple[float, int]:
    """nat_flap_geometry: (the hinge used, the first flap panel)."""
    used, first = ctypes.c_double(), ctypes.c_int()
    msg = ctypes.create_string_buffer(MSG_LEN)
    rc = native_lib().nat_flap_geometry(
        n_chord, hinge, ctypes.addressof(used), ctypes.addressof(first), msg, MSG_LEN
    )
    _check(rc, msg)
    return used.value, first.value


# ---- basis, assembly, flutter ----------------------------------------------------------------------


class NativeBasis:
    """A parsed basis file (nat_basis_parse of ``data``); ``close()`` or a ``with`` block frees it."""

    def __init__(self, data: bytes):
        self.lib = native_lib()
        self.c = CBasis()
        msg = ctypes.create_string_buffer(MSG_LEN)
        _check(self.lib.nat_basis_parse(data, len(data), ctypes.addressof(self.c), msg, MSG_LEN), msg)

    @classmethod
    def load(cls, path) -> NativeBasis:
        self = cls.__new__(cls)
        self.lib = native_lib()
        self.c = CBasis()
        msg = ctypes.create_string_buffer(MSG_LEN)
        rc = self.lib.nat_basis_load(str(path).encode(), ctypes.addressof(self.c), msg, MSG_LEN)
        _check(rc, msg)
        return self

    def array(self, name: str) -> np.ndarray:
        m, nw = self.c.n_chord, self.c.n_wake
        shape = {"P": (m, m), "PKwPsi": (m, nw), "PKwBcinvCc": (m, m), "Bq": (nw, m)}.get(name, (nw,))
        return np.ctypeslib.as_array(getattr(self.c, name), shape=shape).copy()

    def check_modes(self, n_modes: int) -> None:
        msg = ctypes.create_string_buffer(MSG_LEN)
        _check(self.lib.nat_basis_check_modes(ctypes.addressof(self.c), n_modes, msg, MSG_LEN), msg)

    def close(self) -> None:
        self.lib.nat_basis_free(ctypes.addressof(self.c))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def c_section(section: SectionParams | None) -> CSection:
    section = SectionParams() if section is None else section
    return CSection(*(getattr(section, f) for f in _SECTION_FIELDS))


def c_config(U, section=None, rom=None, flap=None, gust_convected=False) -> CConfig:
    """The C configuration of the library's arguments (flap None: the 2-DOF model)."""
    rom = RomParams() if rom is None else rom
    f = CFlap(0, 0.6, 20.0, 0.7) if flap is None else CFlap(1, flap.hinge, flap.omega, flap.zeta)
    return CConfig(
        c_section(section), CRom(rom.n_modes, int(rom.static_correction)), f, int(gust_convected), U
    )


def _array(ptr, *shape) -> np.ndarray:
    return np.ctypeslib.as_array(ptr, shape=shape).copy()


def system_arrays(s: CSystem) -> dict:
    """The assembled system's arrays and indices as a dict of numpy arrays and ints."""
    n, M = s.n, s.n_chord
    out = {name: getattr(s, name) for name in _SYSTEM_INTS}
    out.update(U=s.U, hinge=s.hinge, inv_inertia=s.inv_inertia, Lg=np.array(s.Lg[:]), Lgd=np.array(s.Lgd[:]))
    for name in ("A_bar", "B_bar", "A0", "A_lin"):
        out[name] = _array(getattr(s, name), n, n)
    for name in ("e", "B_g", "T_g", "B_ghat"):
        out[name] = _array(getattr(s, name), n)
    out.update(B_in=_array(s.B_in, n, s.n_in), Ga_g=_array(s.Ga_g, M), x_colloc=_array(s.x_colloc, M))
    out.update(Ly=_array(s.Ly, n, 3), Lyd=_array(s.Lyd, n, 3))
    if s.gust_convected:
        for name in ("B_G", "T_G", "B_Ghat"):
            out[name] = _array(getattr(s, name), n, M)
        out.update(Ga_G=_array(s.Ga_G, M, M), Lg_G=_array(s.Lg_G, M, 3), delays=_array(s.delays, M))
        out["Lgd_G"] = _array(s.Lgd_G, M, 3)
    return out


def assemble(
    basis: NativeBasis, U, section=None, rom=None, flap: FlapParams | None = None, gust_convected=False
):
    """nat_system_assemble: the system's arrays (:func:`system_arrays`); NativeError on failure."""
    s = CSystem()
    cfg = c_config(U, section, rom, flap, gust_convected)
    msg = ctypes.create_string_buffer(MSG_LEN)
    lib = basis.lib
    try:
        rc = lib.nat_system_assemble(
            ctypes.addressof(s), ctypes.addressof(basis.c), ctypes.addressof(cfg), msg, MSG_LEN
        )
        _check(rc, msg)
        return system_arrays(s)
    finally:
        lib.nat_system_free(ctypes.addressof(s))


def flutter_speed(basis: NativeBasis, section=None, rom=None, **options):
    """nat_flutter_speed: (code, message, point); ``options`` override the library's defaults."""
    rom = RomParams() if rom is None else rom
    opt = CFlutterOptions()
    basis.lib.nat_flutter_default_options(ctypes.addressof(opt))
    for key, value in options.items():
        setattr(opt, key, value)
    sec, crom, pt = c_section(section), CRom(rom.n_modes, int(rom.static_correction)), CFlutterPoint()
    msg = ctypes.create_string_buffer(MSG_LEN)
    args = (ctypes.addressof(basis.c), ctypes.addressof(sec), ctypes.addressof(crom), ctypes.addressof(opt))
    rc = basis.lib.nat_flutter_speed(*args, ctypes.addressof(pt), msg, MSG_LEN)
    return rc, msg.value.decode(), pt


# ---- the native FMU as built (build_native.py) ----------------------------------------------------------

ROOT = NATIVE_DIR.parents[1]


@functools.cache
def native_fmu(n_chord: int = 40, n_wake: int = 200, platforms: tuple[str, ...] = ("linux64",)) -> Path:
    """The native FMU of this lattice, built once per test process into a temporary folder (the
    binaries of ``platforms``); skips without gcc."""
    if shutil.which("gcc") is None:
        pytest.skip("no gcc to build the native FMU")
    build_native = _build_script()
    folder = Path(tempfile.mkdtemp(prefix="native-fmu-"))
    atexit.register(shutil.rmtree, folder, True)
    return build_native.build_native(
        folder, n_chord=n_chord, n_wake=n_wake, platforms=platforms, verbose=False
    )


@functools.cache
def extracted(fmu: Path) -> Path:
    """The FMU extracted once per test process."""
    from fmpy import extract

    folder = Path(tempfile.mkdtemp(prefix="fmu-x-"))
    atexit.register(shutil.rmtree, folder, True)
    return Path(extract(str(fmu), str(folder)))


@functools.cache
def model_description(fmu: Path):
    from fmpy import read_model_description

    return read_model_description(str(fmu))
