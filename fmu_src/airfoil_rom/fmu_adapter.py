"""Co-simulation session of the aeroelastic model: the library side of the FMU.

The FMU's slave (``fmu_src/aeroelastic_airfoil_fmu.py``) declares the FMI
variables and translates FMI calls; what it runs lives here, where it can be
used and tested without an FMU:

* :func:`parameter_defaults` - the FMU's parameters, named as in the model
  description, with the library's defaults (the paper's case).
* :func:`validate_parameters` - every parameter checked, a :class:`ValueError`
  naming the parameter and its valid range otherwise.
* :class:`CoSimSession` - one run: the assembled system and the integrator;
  inputs held between calls, a change of the speed U that continues from the
  current state, outputs, and snapshot/restore that continue bit for bit.
* :class:`FmuState` - a snapshot with the FMU's own bookkeeping, and its
  self-checking binary form (``to_bytes``/``from_bytes``) for
  fmi2SerializeFMUstate.

Time is tau = omega_alpha t throughout.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import struct
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from .aeroelastic import U_MAX, AeroelasticSystem, aeroelastic_system
from .integrator import (
    ALPHA_LIMIT,
    DEFAULT_STEP,
    H_LIMIT,
    DivergenceError,
    IntegratorState,
    PiecewiseIntegrator,
)
from .parameters import (
    LatticeParams,
    PitchStiffness,
    RomParams,
    SectionParams,
    check_finite,
    check_range,
)
from .vortex_lattice import lattice_basis

#: largest |force_ext|, |moment_ext| accepted (dimensionless generalised forces of Eq. 6)
INPUT_LIMIT = 1e3
#: largest |gust| = |w_g/U_inf| accepted
GUST_LIMIT = 10.0

__all__ = [
    "DEFAULT_ALPHA0",
    "DEFAULT_SPEED_FRACTION",
    "OUTPUT_NAMES",
    "PARAMETER_KINDS",
    "CoSimSession",
    "DivergenceError",
    "FmuState",
    "ModelSpec",
    "SessionState",
    "default_speed",
    "parameter_defaults",
    "validate_parameters",
]

#: Initial pitch of the paper's time histories, 3 deg.
DEFAULT_ALPHA0 = math.radians(3.0)
#: The FMU's default speed is this fraction of the linear flutter speed U_L.
DEFAULT_SPEED_FRACTION = 0.3
#: Largest internal step the FMU accepts (the integrator's own bound).
MAX_STEP_LIMIT = 10.0

#: Parameter name -> "real" | "integer" | "boolean", in the FMU's order.
PARAMETER_KINDS: dict[str, str] = {
    "mu": "real",
    "a": "real",
    "x_alpha": "real",
    "r_alpha": "real",
    "omega_ratio": "real",
    "alpha_s": "real",
    "eta_k": "real",
    "U": "real",
    "n_modes": "integer",
    "static_correction": "boolean",
    "n_chord": "integer",
    "n_wake": "integer",
    "relaxation": "real",
    "h0": "real",
    "alpha0": "real",
    "hdot0": "real",
    "alphadot0": "real",
    "max_step": "real",
}

#: Outputs of :meth:`CoSimSession.outputs`.
OUTPUT_NAMES = ("h", "alpha", "hdot", "alphadot", "lift", "moment", "Qh", "Qa")


def default_speed(
    fraction: float = DEFAULT_SPEED_FRACTION,
    section: SectionParams | None = None,
    lattice: LatticeParams | None = None,
    rom: RomParams | None = None,
) -> float:
    """``fraction`` times the linear flutter speed U_L of the model (0.3 U_L ~ 1.886 by default)."""
    from .flutter import flutter_speed  # scipy.optimize: not needed to run the FMU

    fraction = check_range("fraction", fraction, 0.0, None, lo_open=True)
    return fraction * flutter_speed(section=section, lattice=lattice, rom=rom).speed


def parameter_defaults(U: float | None = None) -> dict:
    """The FMU's parameters with the library's defaults; U defaults to :func:`default_speed`."""
    sec, st, lat, rom = SectionParams(), PitchStiffness(), LatticeParams(), RomParams()
    return {
        "mu": sec.mu,
        "a": sec.a,
        "x_alpha": sec.x_alpha,
        "r_alpha": sec.r_alpha,
        "omega_ratio": sec.omega_ratio,
        "alpha_s": st.alpha_s,
        "eta_k": st.eta_k,
        "U": default_speed() if U is None else float(U),
        "n_modes": rom.n_modes,
        "static_correction": rom.static_correction,
        "n_chord": lat.n_chord,
        "n_wake": lat.n_wake,
        "relaxation": lat.relaxation,
        "h0": 0.0,
        "alpha0": DEFAULT_ALPHA0,
        "hdot0": 0.0,
        "alphadot0": 0.0,
        "max_step": DEFAULT_STEP,
    }


@dataclass(frozen=True)
class ModelSpec:
    """Validated parameters as library objects."""

    section: SectionParams
    stiffness: PitchStiffness
    lattice: LatticeParams
    rom: RomParams
    U: float
    h0: float
    alpha0: float
    hdot0: float
    alphadot0: float
    max_step: float


def _integer(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        if isinstance(value, float) and value.is_integer():
            return int(value)
        raise ValueError(f"{name} must be an integer, got {value!r}")
    return int(value)


def _boolean(name: str, value) -> bool:
    if isinstance(value, (bool, np.bool_)) or (isinstance(value, (int, np.integer)) and value in (0, 1)):
        return bool(value)
    raise ValueError(f"{name} must be a Boolean, got {value!r}")


def validate_parameters(values: Mapping) -> ModelSpec:
    """Check every FMU parameter; raise ValueError naming the first bad one and its valid range.

    The check that n_modes fits the lattice (it must not split a complex pair of
    wake modes) needs the lattice basis and is made by :class:`CoSimSession`.
    """
    missing = [k for k in PARAMETER_KINDS if k not in values]
    if missing:
        raise ValueError(f"missing parameter(s): {', '.join(missing)}")
    unknown = [k for k in values if k not in PARAMETER_KINDS]
    if unknown:
        raise ValueError(f"unknown parameter(s): {', '.join(map(str, unknown))}")
    v = {}
    for name, kind in PARAMETER_KINDS.items():
        if kind == "real":
            v[name] = check_finite(name, values[name])
        elif kind == "integer":
            v[name] = _integer(name, values[name])
        else:
            v[name] = _boolean(name, values[name])
    section = SectionParams(
        mu=v["mu"], a=v["a"], x_alpha=v["x_alpha"], r_alpha=v["r_alpha"], omega_ratio=v["omega_ratio"]
    )
    stiffness = PitchStiffness(alpha_s=v["alpha_s"], eta_k=v["eta_k"])
    lattice = LatticeParams(n_chord=v["n_chord"], n_wake=v["n_wake"], relaxation=v["relaxation"])
    rom = RomParams(n_modes=v["n_modes"], static_correction=v["static_correction"])
    U = check_range("U", v["U"], 0.0, U_MAX, lo_open=True)
    h0 = check_range("h0", v["h0"], -H_LIMIT, H_LIMIT)
    alpha0 = check_range("alpha0", v["alpha0"], -ALPHA_LIMIT, ALPHA_LIMIT)
    max_step = check_range("max_step", v["max_step"], 0.0, MAX_STEP_LIMIT, lo_open=True)
    return ModelSpec(
        section=section,
        stiffness=stiffness,
        lattice=lattice,
        rom=rom,
        U=U,
        h0=h0,
        alpha0=alpha0,
        hdot0=v["hdot0"],
        alphadot0=v["alphadot0"],
        max_step=max_step,
    )


def _canonical(values: Mapping) -> dict:
    """Parameter values as plain Python scalars of their kind (for comparison and JSON)."""
    out = {}
    for name, kind in PARAMETER_KINDS.items():
        x = values[name]
        out[name] = float(x) if kind == "real" else int(x) if kind == "integer" else bool(x)
    return out


@dataclass(frozen=True)
class SessionState:
    """Everything a :class:`CoSimSession` needs to continue bit for bit.

    ``parameters`` holds every parameter (with the current U); ``integrator``
    the integrator's state (time, region, modal coordinates z, held inputs,
    event count).
    """

    parameters: dict
    integrator: IntegratorState


class CoSimSession:
    """One co-simulation run of the aeroelastic model.

    Parameters
    ----------
    values : every entry of :data:`PARAMETER_KINDS` (see :func:`parameter_defaults`).
    search_dirs : read-only folders searched for a shipped lattice basis
        before the user cache (see :func:`airfoil_rom.lattice_basis`).
    t0 : initial time tau.

    Raises ValueError, naming the parameter, for any invalid value.
    """

    def __init__(self, values: Mapping, search_dirs: Iterable = (), t0: float = 0.0):
        self.spec = validate_parameters(values)
        self.search_dirs = tuple(str(d) for d in search_dirs)
        self._values = _canonical(values)
        spec = self.spec
        self.basis = lattice_basis(spec.lattice, search_dirs=self.search_dirs)
        self.basis.check_mode_count(spec.rom.n_modes)
        self.system = self._assemble(spec.U)
        y = np.zeros(self.system.n)
        s = self.system
        y[s.i_h], y[s.i_alpha], y[s.i_hdot], y[s.i_alphadot] = (
            spec.h0,
            spec.alpha0,
            spec.hdot0,
            spec.alphadot0,
        )
        t0 = check_finite("start time", t0)
        self.integrator = PiecewiseIntegrator(self.system, y, h_max=spec.max_step, t0=t0)
        self._outputs: dict | None = None

    def _assemble(self, U: float) -> AeroelasticSystem:
        spec = self.spec
        return aeroelastic_system(
            U, section=spec.section, stiffness=spec.stiffness, lattice=spec.lattice, rom=spec.rom
        )

    # -- state ----------------------------------------------------------------
    @property
    def t(self) -> float:
        return self.integrator.t

    @property
    def U(self) -> float:
        return self.system.U

    @property
    def basis_origin(self) -> str:
        """Where the lattice basis came from: "shipped", "disk", "built" or "memory"."""
        return self.basis.origin

    def parameters(self) -> dict:
        """The parameter values, with the current U."""
        return dict(self._values, U=self.system.U)

    # -- inputs ---------------------------------------------------------------
    def set_inputs(self, force_ext: float, moment_ext: float, gust: float = 0.0) -> None:
        """External generalised forces (Eq. 6) and the gust w_g/U_inf, held until changed."""
        # generous bounds: a generalised force of 1 already deflects the spring by 1 rad, a gust of
        # 1 is a 45 deg gust angle; beyond them the inputs would only overflow the state
        force_ext = check_range("force_ext", force_ext, -INPUT_LIMIT, INPUT_LIMIT)
        moment_ext = check_range("moment_ext", moment_ext, -INPUT_LIMIT, INPUT_LIMIT)
        gust = check_range("gust", gust, -GUST_LIMIT, GUST_LIMIT)
        self.integrator.set_inputs(force_ext, moment_ext, gust)
        self._outputs = None

    def set_speed(self, U: float) -> None:
        """Re-assemble the system at reduced velocity U and continue from the current state."""
        U = check_range("U", U, 0.0, U_MAX, lo_open=True)
        if U == self.system.U:
            return
        system = self._assemble(U)
        self.integrator.set_system(system)
        self.system = system
        self._outputs = None

    # -- time -----------------------------------------------------------------
    def advance(self, dt: float) -> None:
        """Advance by exactly dt with the inputs held (DivergenceError at the documented bound)."""
        dt = check_finite("communication step size", dt)
        if dt <= 0.0:
            raise ValueError(f"communication step size must be positive, got {dt:g}")
        self._outputs = None
        self.integrator.advance(dt)

    def output_values(self) -> list[float]:
        """The outputs in the order of :data:`OUTPUT_NAMES`, now (computed once per state)."""
        out = self._outputs
        if out is None:
            integ, s = self.integrator, self.system
            i = s.i_h  # h, alpha, their rates are the last four states
            out = integ.y[i : i + 4].tolist()
            out += s.load_coefficients(*integ.loads())
            self._outputs = out
        return out

    def outputs(self) -> dict[str, float]:
        """h/b, alpha, their tau-rates, c_l, c_m (elastic axis) and Qh, Qa of Eq. (6), now.

        The loads are those of :meth:`AeroelasticSystem.loads` (Eq. 30), evaluated in the
        integrator's eigen-coordinates (:meth:`PiecewiseIntegrator.loads`).
        """
        return dict(zip(OUTPUT_NAMES, self.output_values(), strict=True))

    # -- snapshots ------------------------------------------------------------
    def snapshot(self) -> SessionState:
        return SessionState(parameters=self.parameters(), integrator=self.integrator.snapshot())

    def compatible(self, state: SessionState) -> bool:
        """True if ``state`` differs from this session at most in U (so restore() applies)."""
        mine, theirs = self.parameters(), dict(state.parameters)
        mine.pop("U")
        theirs.pop("U", None)
        return mine == theirs

    def restore(self, state: SessionState) -> None:
        """Continue from ``state`` (same parameters but for U; else use :meth:`from_state`)."""
        if not self.compatible(state):
            raise ValueError("the state belongs to a model with other fixed parameters")
        self.set_speed(state.parameters["U"])
        self.integrator.restore(state.integrator)
        self._outputs = None

    @classmethod
    def from_state(cls, state: SessionState, search_dirs: Iterable = ()) -> CoSimSession:
        """A new session continuing from ``state``."""
        session = cls(state.parameters, search_dirs=search_dirs, t0=state.integrator.t)
        session.integrator.restore(state.integrator)
        return session


# -- serialisation ---------------------------------------------------------------

_MAGIC = b"AIRFOIL-ROM-FMU-STATE\n"
_FORMAT = 1
_DIGEST = 32  # SHA-256 trailer


def _integrator_to_json(s: IntegratorState) -> tuple[dict, dict, list[bytes]]:
    scalars, arrays, blobs = {}, {}, []
    offset = 0
    for f in dataclasses.fields(s):
        v = getattr(s, f.name)
        if isinstance(v, np.ndarray):
            a = np.ascontiguousarray(v)
            dtype = a.dtype.newbyteorder("<")
            raw = a.astype(dtype, copy=False).tobytes()
            arrays[f.name] = {
                "dtype": dtype.str,
                "shape": list(a.shape),
                "offset": offset,
                "nbytes": len(raw),
            }
            blobs.append(raw)
            offset += len(raw)
        elif isinstance(v, (bool, np.bool_)):
            scalars[f.name] = bool(v)
        elif isinstance(v, (int, np.integer)):
            scalars[f.name] = int(v)
        elif isinstance(v, (float, np.floating)):
            scalars[f.name] = float(v)
        else:
            raise TypeError(f"cannot serialise integrator field {f.name} of type {type(v).__name__}")
    return scalars, arrays, blobs


@dataclass(frozen=True)
class FmuState:
    """An FMU state: the slave's own bookkeeping ``meta`` (JSON-able) and the session's state.

    ``to_bytes`` gives a self-checking binary form (magic, JSON header, raw
    arrays, SHA-256 trailer) that restores bit for bit: floats go through
    JSON's shortest round-trip representation, arrays as raw little-endian bytes.
    """

    meta: dict
    session: SessionState | None

    def to_bytes(self) -> bytes:
        header = {"format": _FORMAT, "meta": self.meta, "session": None}
        blobs: list[bytes] = []
        if self.session is not None:
            scalars, arrays, blobs = _integrator_to_json(self.session.integrator)
            header["session"] = {
                "parameters": _canonical(self.session.parameters),
                "integrator": scalars,
                "arrays": arrays,
            }
        head = json.dumps(header, sort_keys=True, separators=(",", ":")).encode()
        body = _MAGIC + struct.pack("<I", len(head)) + head + b"".join(blobs)
        return body + hashlib.sha256(body).digest()

    @classmethod
    def from_bytes(cls, data: bytes) -> FmuState:
        """Decode :meth:`to_bytes`; ValueError for anything else (truncated, corrupt, foreign)."""
        data = bytes(data)
        n0 = len(_MAGIC) + 4
        if len(data) < n0 + _DIGEST or not data.startswith(_MAGIC):
            raise ValueError("not a serialised AeroelasticAirfoil FMU state")
        body, digest = data[:-_DIGEST], data[-_DIGEST:]
        if hashlib.sha256(body).digest() != digest:
            raise ValueError("the serialised FMU state is corrupt (checksum mismatch)")
        (n_head,) = struct.unpack("<I", body[len(_MAGIC) : n0])
        try:
            header = json.loads(body[n0 : n0 + n_head].decode())
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"the serialised FMU state has a bad header: {exc}") from None
        if header.get("format") != _FORMAT:
            raise ValueError(f"unsupported FMU state format {header.get('format')!r}")
        payload = body[n0 + n_head :]
        sess = header.get("session")
        session = None
        if sess is not None:
            fields = dict(sess["integrator"])
            for name, spec in sess["arrays"].items():
                raw = payload[spec["offset"] : spec["offset"] + spec["nbytes"]]
                if len(raw) != spec["nbytes"]:
                    raise ValueError("the serialised FMU state is truncated")
                a = np.frombuffer(raw, dtype=np.dtype(spec["dtype"])).reshape(spec["shape"])
                fields[name] = a.astype(a.dtype.newbyteorder("="))
            known = {f.name for f in dataclasses.fields(IntegratorState)}
            if set(fields) - known:
                raise ValueError(
                    "the FMU state was written by another version of airfoil_rom "
                    f"(unknown integrator fields {sorted(set(fields) - known)})"
                )
            try:
                integ = IntegratorState(**fields)
            except TypeError as exc:
                raise ValueError(f"the FMU state does not fit this version of airfoil_rom: {exc}") from None
            session = SessionState(parameters=_canonical(sess["parameters"]), integrator=integ)
        return cls(meta=header["meta"], session=session)
