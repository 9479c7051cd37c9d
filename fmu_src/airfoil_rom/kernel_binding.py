"""ctypes binding of the compiled stepping kernel (``kernel/*.c``, built by ``pip install``).

:class:`Kernel` owns one ``ak_kernel``: the region data of a :class:`~airfoil_rom.piecewise.PiecewiseSystem`,
its state (time, region, eigen-coordinates z), the inputs with their slopes, the convected gust's
delay line and the variational matrix. It is a thin layer: every call maps to one C function of
``kernel/airfoil_kernel.h`` (documented in docs/kernel.md); errors come back as status codes that
:class:`~airfoil_rom.integrator.PiecewiseIntegrator` turns into exceptions.

The library is found beside this file (the extension suffix of the running interpreter), so the
package loads it under any import name (the FMU bundles the package under a private name).
"""

from __future__ import annotations

import ctypes as C
import importlib.machinery
import math
from pathlib import Path

import numpy as np

from .kernel_digest import source_digest

__all__ = [
    "Kernel",
    "KernelError",
    "OutputMap",
    "load_library",
    "entry_points",
    "OK",
    "DIVERGED",
    "TOO_MANY_EVENTS",
    "CHANNELS",
    "N_OUTPUTS",
]

OK, DIVERGED, TOO_MANY_EVENTS, BAD_ARGUMENT, NO_MEMORY, DEFECTIVE, NOT_READY = range(7)
#: input channels before the per-point gust: force_ext, moment_ext, gust (uniform), flap_cmd
CHANNELS = 4
KNOT_SIZE = 8
_MESSAGES = {
    BAD_ARGUMENT: "an argument out of its range",
    NO_MEMORY: "out of memory",
    DEFECTIVE: "the eigenvalues of a real matrix are not in conjugate pairs",
    NOT_READY: "a region is missing",
}


class KernelError(RuntimeError):
    """A status of the kernel that is not a property of the motion (a programming error)."""


class _Config(C.Structure):
    _fields_ = [
        ("n", C.c_int),
        ("n_points", C.c_int),
        ("i_h", C.c_int),
        ("i_alpha", C.c_int),
        ("i_alphadot", C.c_int),
        ("i_beta", C.c_int),
        ("i_betadot", C.c_int),
        ("actuator_modes", C.c_int),
        ("alpha_s", C.c_double),
        ("eta_k", C.c_double),
        ("h_max", C.c_double),
        ("alpha_limit", C.c_double),
        ("h_limit", C.c_double),
    ]


class _Info(C.Structure):
    _fields_ = [("alpha", C.c_double), ("h", C.c_double), ("t", C.c_double)]


class OutputMap(C.Structure):
    """``ak_output_map`` (kernel/outputs.c): where the outputs are in the state, U and 1/(pi mu r_alpha^2)."""

    _fields_ = [
        ("i_h", C.c_int),
        ("i_alpha", C.c_int),
        ("i_hdot", C.c_int),
        ("i_alphadot", C.c_int),
        ("i_beta", C.c_int),
        ("U", C.c_double),
        ("inv_inertia", C.c_double),
    ]


#: outputs of ``ak_outputs``: h, alpha, hdot, alphadot, c_l, c_m, Qh, Qa, beta, c_h
N_OUTPUTS = 10


_P = C.c_void_p  # array arguments: the numpy array's address (a.ctypes.data, cheap)
_K = C.c_void_p
_SIGNATURES = {
    "ak_create": (_K, [C.POINTER(_Config), C.POINTER(C.c_int)]),
    "ak_free": (None, [_K]),
    "ak_half_size": (C.c_int, [_K, C.c_int]),
    "ak_set_region": (C.c_int, [_K, C.c_int] + [_P] * 9),
    "ak_set_slope_load_rows": (C.c_int, [_K, _P]),
    "ak_set_physical_state": (C.c_int, [_K, C.c_double, _P]),
    "ak_set_raw_state": (C.c_int, [_K, C.c_double, C.c_int, _P]),
    "ak_time": (C.c_double, [_K]),
    "ak_set_time": (None, [_K, C.c_double]),
    "ak_region": (C.c_int, [_K]),
    "ak_events": (C.c_long, [_K]),
    "ak_set_events": (None, [_K, C.c_long]),
    "ak_get_z": (None, [_K, _P]),
    "ak_get_state": (None, [_K, _P, _P]),
    "ak_derivative": (None, [_K, _P]),
    "ak_loads": (None, [_K, _P]),
    "ak_set_inputs": (C.c_int, [_K, _P, _P]),
    "ak_get_inputs": (None, [_K, _P, _P]),
    "ak_advance": (C.c_int, [_K, C.c_double, C.POINTER(_Info)]),
    "ak_simulate": (C.c_int, [_K, C.c_int, C.c_double, _P, _P, _P, _P, C.POINTER(C.c_int), C.POINTER(_Info)]),
    "ak_variational": (C.c_int, [_K, C.c_int]),
    "ak_monodromy": (C.c_int, [_K, _P]),
    "ak_set_event_log": (None, [_K, _P, C.c_int]),
    "ak_event_log_count": (C.c_int, [_K]),
    "ak_line_setup": (C.c_int, [_K, _P, _P, C.c_double]),
    "ak_line_leading_edge": (C.c_int, [_K, C.c_double, C.c_double]),
    "ak_line_speed": (C.c_int, [_K, C.c_double]),
    "ak_line_next_event": (C.c_double, [_K]),
    "ak_line_knot_count": (C.c_int, [_K]),
    "ak_line_get": (None, [_K, _P, _P, _P]),
    "ak_line_set": (C.c_int, [_K, _P, _P, _P, C.c_int]),
    "ak_rate_window_get": (C.c_int, [_K, _P, _P]),
    "ak_rate_window_set": (C.c_int, [_K, C.c_int, C.c_double, _P]),
    "ak_outputs": (C.c_int, [_K, _P, _P, _P]),
}
_LIB = None


def load_library() -> C.CDLL:
    """The compiled kernel beside this package (built by ``pip install -e .``)."""
    global _LIB
    if _LIB is None:
        here = Path(__file__).resolve().parent
        found = [here / f"_kernel{s}" for s in importlib.machinery.EXTENSION_SUFFIXES]
        found = [p for p in found if p.exists()]
        if not found:
            raise ImportError(
                f"the compiled kernel airfoil_rom/_kernel*.so is missing in {here}: build it with "
                "`pip install -e .` (or `make venv`) in the project checkout"
            )
        lib = C.CDLL(str(found[0]))
        lib.ak_source_digest.restype, lib.ak_source_digest.argtypes = C.c_char_p, []
        built, sources = lib.ak_source_digest().decode(), source_digest(here / "kernel")
        if built != sources:
            raise ImportError(
                f"the compiled kernel {found[0].name} was built from other sources than those in "
                f"{here / 'kernel'} (digest {built}, sources {sources}): rebuild it with "
                "`pip install -e .` (or `make venv`) in the project checkout"
            )
        for name, (res, args) in _SIGNATURES.items():
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = res, args
        _LIB = lib
    return _LIB


# Loaded when this module is imported, not at first use: the FMU builder imports the bundled
# package from a temporary folder that is gone when the FMU later runs the cached modules.
load_library()


def entry_points() -> dict[str, int]:
    """The addresses of the C functions a caller outside Python may run on a :class:`Kernel`'s
    handle (the pythonfmu front's doStep fast path, docs/fmi_host.md): ``ak_advance``,
    ``ak_outputs``, ``ak_time``, ``ak_get_inputs``, ``ak_set_inputs``."""
    global _ENTRY_POINTS
    if _ENTRY_POINTS is None:
        lib = load_library()
        names = ("ak_advance", "ak_outputs", "ak_time", "ak_get_inputs", "ak_set_inputs")
        _ENTRY_POINTS = {name: C.cast(getattr(lib, name), C.c_void_p).value for name in names}
    return dict(_ENTRY_POINTS)


_ENTRY_POINTS = None


def _ptr(a: np.ndarray | None):
    return None if a is None else a.ctypes.data


def _f64(a, shape=None) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    if shape is not None and a.shape != shape:
        raise ValueError(f"expected shape {shape}, got {a.shape}")
    return a


def _c128(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=complex)


class Kernel:
    """One ``ak_kernel`` (see the module docstring). ``n_points`` > 0 enables the delay line."""

    def __init__(self, config: dict):
        self.lib = load_library()
        cfg = _Config(**config)
        status = C.c_int(0)
        self._h = self.lib.ak_create(C.byref(cfg), C.byref(status))
        self._check(status.value, "ak_create")
        self.n, self.n_points = cfg.n, cfg.n_points
        self.n_inputs = CHANNELS + cfg.n_points
        self._info = _Info()
        self._y = np.empty(self.n)
        self._z = np.empty(self.n, dtype=complex)
        self._lmh = np.empty(3)
        self._out = np.empty(N_OUTPUTS)
        self._work = np.empty(2 * self.n_inputs)

    def __del__(self):
        h, self._h = getattr(self, "_h", None), None
        if h:
            self.lib.ak_free(h)

    @staticmethod
    def _check(status: int, what: str) -> None:
        if status != OK:
            raise KernelError(f"{what}: {_MESSAGES.get(status, f'status {status}')}")

    # -- construction ---------------------------------------------------------------------
    def set_region(self, key, eigval, eigvec, eigvec_inv, e, B, T, Ly, Lyd, Lu) -> None:
        n, ni = self.n, self.n_inputs
        arrays = [
            _c128(eigval),
            _c128(eigvec),
            _c128(eigvec_inv),
            _f64(e, (n,)),
            _f64(B, (n, ni)),
            _f64(T, (n, ni)),
            _f64(Ly, (n, 3)),
            _f64(Lyd, (n, 3)),
            _f64(Lu, (ni, 3)),
        ]
        if arrays[0].shape != (n,) or arrays[1].shape != (n, n) or arrays[2].shape != (n, n):
            raise ValueError("the eigen-decomposition must be n values and n x n matrices")
        self._check(self.lib.ak_set_region(self._h, key, *map(_ptr, arrays)), "ak_set_region")

    def set_slope_load_rows(self, Ls) -> None:
        rows = _f64(Ls, (self.n_inputs, 3))
        self._check(self.lib.ak_set_slope_load_rows(self._h, _ptr(rows)), "slope rows")

    def half_size(self, key: int) -> int:
        return self.lib.ak_half_size(self._h, key)

    # -- state ----------------------------------------------------------------------------
    def set_physical_state(self, t: float, y) -> None:
        self._check(self.lib.ak_set_physical_state(self._h, t, _ptr(_f64(y, (self.n,)))), "set_state")

    def set_raw_state(self, t: float, region: int, z) -> None:
        z = _c128(z)
        if z.shape != (self.half_size(0 if region == 0 else 1),):
            raise ValueError("z has the wrong size for its region")
        self._check(self.lib.ak_set_raw_state(self._h, t, region, _ptr(z)), "set_raw_state")

    @property
    def t(self) -> float:
        return self.lib.ak_time(self._h)

    @t.setter
    def t(self, value: float) -> None:
        self.lib.ak_set_time(self._h, value)

    @property
    def region(self) -> int:
        return self.lib.ak_region(self._h)

    @property
    def n_events(self) -> int:
        return self.lib.ak_events(self._h)

    @n_events.setter
    def n_events(self, value: int) -> None:
        self.lib.ak_set_events(self._h, int(value))

    def z(self) -> np.ndarray:
        m = self.half_size(0 if self.region == 0 else 1)
        self.lib.ak_get_z(self._h, _ptr(self._z))
        return self._z[:m].copy()

    def y(self, hat: bool = False) -> np.ndarray:
        out = np.empty(self.n)
        if hat:
            self.lib.ak_get_state(self._h, None, _ptr(out))
        else:
            self.lib.ak_get_state(self._h, _ptr(out), None)
        return out

    def derivative(self) -> np.ndarray:
        out = np.empty(self.n)
        self.lib.ak_derivative(self._h, _ptr(out))
        return out

    def loads(self) -> tuple[float, float, float]:
        self.lib.ak_loads(self._h, _ptr(self._lmh))
        return tuple(self._lmh.tolist())

    def outputs(self, output_map: OutputMap) -> list[float]:
        """The FMUs' outputs now (``ak_outputs``, in the order of :data:`N_OUTPUTS`'s comment)."""
        status = self.lib.ak_outputs(self._h, C.addressof(output_map), _ptr(self._work), _ptr(self._out))
        self._check(status, "outputs")
        return self._out.tolist()

    @property
    def handle(self) -> int:
        """The ``ak_kernel`` address (valid while this object lives)."""
        return self._h

    @property
    def info_address(self) -> int:
        """The address of the ``ak_info`` that :meth:`advance` fills and :attr:`info` reads."""
        return C.addressof(self._info)

    @property
    def work_address(self) -> int:
        """The address of 2 ``n_inputs`` doubles of work space (``ak_outputs``' and the
        front's for the inputs and their slopes)."""
        return self._work.ctypes.data

    def set_inputs(self, u0, u1=None) -> None:
        u0 = _f64(u0, (self.n_inputs,))
        u1 = None if u1 is None else _f64(u1, (self.n_inputs,))
        self._check(self.lib.ak_set_inputs(self._h, _ptr(u0), _ptr(u1)), "set_inputs")

    def inputs(self) -> tuple[np.ndarray, np.ndarray]:
        u0, u1 = np.empty(self.n_inputs), np.empty(self.n_inputs)
        self.lib.ak_get_inputs(self._h, _ptr(u0), _ptr(u1))
        return u0, u1

    # -- time -----------------------------------------------------------------------------
    def advance(self, dt: float) -> int:
        """Status of ``ak_advance`` (OK, DIVERGED, TOO_MANY_EVENTS); :attr:`info` holds the details."""
        status = self.lib.ak_advance(self._h, dt, C.byref(self._info))
        if status not in (OK, DIVERGED, TOO_MANY_EVENTS):
            self._check(status, "ak_advance")
        return status

    @property
    def info(self) -> _Info:
        return self._info

    def simulate(self, n_rows: int, dt: float, U=None, want_ydot=True, want_loads=True):
        """(status, rows done, Y, Ydot, L) of ``ak_simulate``."""
        Y = np.empty((n_rows, self.n))
        Yd = np.empty((n_rows, self.n)) if want_ydot else None
        L = np.empty((n_rows, 3)) if want_loads else None
        U = None if U is None else _f64(U, (n_rows, CHANNELS))
        done = C.c_int(0)
        status = self.lib.ak_simulate(
            self._h, n_rows, dt, _ptr(U), _ptr(Y), _ptr(Yd), _ptr(L), C.byref(done), C.byref(self._info)
        )
        if status not in (OK, DIVERGED, TOO_MANY_EVENTS):
            self._check(status, "ak_simulate")
        return status, done.value, Y, Yd, L

    # -- variational mode -------------------------------------------------------------------
    def variational(self, on: bool) -> None:
        self._check(self.lib.ak_variational(self._h, int(on)), "variational")

    def monodromy(self) -> np.ndarray:
        Phi = np.empty((self.n, self.n))
        self._check(self.lib.ak_monodromy(self._h, _ptr(Phi)), "monodromy")
        return Phi

    def set_event_log(self, buf: np.ndarray | None) -> None:
        self._log = buf  # kept alive while the kernel writes to it
        self.lib.ak_set_event_log(self._h, _ptr(buf), 0 if buf is None else buf.size)

    def event_log_count(self) -> int:
        return self.lib.ak_event_log_count(self._h)

    # -- the delay line ----------------------------------------------------------------------
    def line_setup(self, x, width, U: float) -> None:
        M = self.n_points
        w = None if width is None else _f64(width, (M,))
        self._check(self.lib.ak_line_setup(self._h, _ptr(_f64(x, (M,))), _ptr(w), U), "line_setup")

    def line_leading_edge(self, value: float, slope: float = 0.0) -> None:
        self._check(self.lib.ak_line_leading_edge(self._h, value, slope), "line_leading_edge")

    def line_speed(self, U: float) -> None:
        self._check(self.lib.ak_line_speed(self._h, U), "line_speed")

    def line_next_event(self) -> float | None:
        t = self.lib.ak_line_next_event(self._h)
        return None if math.isinf(t) else t

    def line_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        scalars, points = np.empty(5), np.empty(3 * self.n_points)
        knots = np.empty((self.lib.ak_line_knot_count(self._h), KNOT_SIZE))
        self.lib.ak_line_get(self._h, _ptr(scalars), _ptr(points), _ptr(knots))
        return scalars, points, knots

    def set_line_state(self, scalars, points, knots) -> None:
        knots = _f64(knots).reshape(-1, KNOT_SIZE)
        status = self.lib.ak_line_set(
            self._h,
            _ptr(_f64(scalars, (5,))),
            _ptr(_f64(points, (3 * self.n_points,))),
            _ptr(knots),
            len(knots),
        )
        if status != OK:
            raise ValueError("the convected gust's state is invalid (U, knots or per-point records)")

    def rate_window(self) -> np.ndarray | None:
        """[h, g_i(t - h/2) ...] of the central rate's window (the last advance), or None if off."""
        out = np.empty(1 + self.n_points)
        h = C.c_double(0.0)
        on = self.lib.ak_rate_window_get(self._h, C.byref(h), _ptr(out[1:]))
        if not on:
            return None
        out[0] = h.value
        return out

    def set_rate_window(self, window) -> None:
        """Restore :meth:`rate_window` (None: off), after :meth:`set_line_state`."""
        if window is None:
            self._check(self.lib.ak_rate_window_set(self._h, 0, 0.0, None), "rate_window")
            return
        w = _f64(window, (1 + self.n_points,))
        if self.lib.ak_rate_window_set(self._h, 1, float(w[0]), _ptr(w[1:].copy())) != OK:
            raise ValueError("the central rate's window is invalid (a positive step, finite values)")
