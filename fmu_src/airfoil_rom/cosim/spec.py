"""The FMU's variables and the validation of its parameters.

* :data:`PARAMETERS` - the FMU's parameters: the entries of the library's parameter table
  (:mod:`airfoil_rom.parameter_table`: name, default, range, unit, description, kind) with
  what only the FMU adds - causality, variability, and the order of declaration
  (:func:`declaration_order`: variables added later come last, so that no older value
  reference moves). :data:`INPUTS`, :data:`OUTPUTS` - the FMU's inputs and outputs.
* :func:`parameter_defaults` - the session's parameters with the library's defaults (the
  paper's case; n_modes = 0 and relaxation = 0 are the automatic R and w).
* :func:`validate_parameters` - every parameter checked against the table, a
  :class:`~airfoil_rom.parameters.ParameterRangeError` naming the parameter and its valid
  range otherwise; the result is a :class:`ModelSpec` of library objects.

Time is tau = omega_alpha t throughout.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields, replace

from ..parameter_table import ALPHA_LIMIT, MAX_STEP_LIMIT, PARAMETER_TABLE, Parameter
from ..parameters import (
    FlapParams,
    LatticeParams,
    PitchStiffness,
    RomParams,
    SectionParams,
    check_parameter,
    check_range,
)

#: largest |force_ext|, |moment_ext| accepted (dimensionless generalised forces of Eq. 6)
INPUT_LIMIT = 1e3
#: largest |gust| = |w_g/U_inf| accepted
GUST_LIMIT = 10.0
#: largest |flap_cmd| accepted, rad (60 deg, the bound of alpha: far outside attached flow)
FLAP_CMD_LIMIT = ALPHA_LIMIT

#: The FMU's default speed is this fraction of the linear flutter speed U_L.
DEFAULT_SPEED_FRACTION = 0.3

__all__ = [
    "FmuVariable",
    "PARAMETERS",
    "INPUTS",
    "OUTPUTS",
    "OUTPUT_NAMES",
    "PARAMETER_KINDS",
    "ModelSpec",
    "declaration_order",
    "default_speed",
    "parameter_defaults",
    "validate_parameters",
    "MAX_STEP_LIMIT",
]


@dataclass(frozen=True)
class FmuVariable:
    """One FMU variable: the slave's declaration comes from it.

    ``lo``/``hi`` (open if ``lo_open``/``hi_open``) is the valid range; the model
    description gets FMI ``min``/``max`` for the closed bounds. For a parameter they are the
    table's (:mod:`airfoil_rom.parameter_table`). ``session``: one of the
    :class:`CoSimSession`'s parameters (speed_ratio and U_L are the FMU's own, resolved by
    :func:`resolve_speed`). ``default`` None: computed (U = 0.3 U_L by :func:`default_speed`).
    """

    name: str
    causality: str  # "parameter" | "calculatedParameter" | "input" | "output"
    description: str
    kind: str = "real"  # "real" | "integer" | "boolean"
    default: float | int | bool | None = 0.0
    unit: str | None = "1"
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    variability: str = "fixed"  # of parameters; inputs and outputs are continuous
    session: bool = True
    #: 0 for the FMU's first variables, k for the k-th later addition: declared after all
    #: variables of smaller ``added`` (see :func:`declaration_order`)
    added: int = 0

    @property
    def min(self):
        return None if self.lo is None or self.lo_open else self.lo

    @property
    def max(self):
        return None if self.hi is None or self.hi_open else self.hi

    def check(self, value) -> float:
        return check_range(self.name, value, self.lo, self.hi, lo_open=self.lo_open, hi_open=self.hi_open)


#: Parameters that the FMU lets change during the run.
_TUNABLE = {"U", "speed_ratio"}
#: The FMU's own parameters (not the session's): speed_ratio resolves U (and U_L, below, is computed).
_FMU_OWN = {"speed_ratio"}
#: The FMU's later additions (k-th), declared after its first variables.
_ADDED = {"zeta_h": 1, "zeta_alpha": 1, "flap": 2, "flap_hinge": 2, "flap_omega": 2, "flap_zeta": 2}
_ADDED["gust_convected"] = 3


def _from_table(p: Parameter) -> FmuVariable:
    """The FMU variable of a table entry."""
    return FmuVariable(
        p.name,
        "parameter",
        p.full_description(),
        kind=p.kind,
        default=p.default,
        unit=p.unit,
        lo=p.lo,
        hi=p.hi,
        lo_open=p.lo_open,
        hi_open=p.hi_open,
        variability="tunable" if p.name in _TUNABLE else "fixed",
        session=p.name not in _FMU_OWN,
        added=_ADDED.get(p.name, 0),
    )


#: The FMU's parameters: the table's, in its order, then the FMU's calculated U_L.
PARAMETERS: tuple[FmuVariable, ...] = tuple(_from_table(p) for p in PARAMETER_TABLE) + (
    FmuVariable(
        "U_L",
        "calculatedParameter",
        "linear flutter speed U_inf/(b omega_alpha) of the section, lattice and ROM as set (ROM root "
        "locus, airfoil_rom.flutter_speed); known after initialization, NaN if the root locus has no "
        "crossing in U = [0.05, 20]",
        default=None,
        session=False,
    ),
)

#: How an input acts over the communication steps (every input's description ends with it).
_LINEAR = (
    "held or, with an input derivative (fmi2SetRealInputDerivatives, order 1), linear over the step: "
    "value + derivative (tau - tau_set) until the next set of its value or derivative"
)

#: The inputs: held or, with input derivatives, linear over the step (docs/gust.md, section 4).
INPUTS: tuple[FmuVariable, ...] = (
    FmuVariable(
        "force_ext",
        "input",
        "external plunge force F b/k_alpha (positive down; the plunge row of the "
        f"dimensionless right-hand side of Eq. 6); {_LINEAR}",
    ),
    FmuVariable(
        "moment_ext",
        "input",
        "external pitch moment M/k_alpha about the elastic axis (nose up; the "
        f"pitch row of the right-hand side of Eq. 6); {_LINEAR}",
    ),
    FmuVariable(
        "gust",
        "input",
        "vertical gust velocity w_g/U_inf, positive up, added to the downwash of Eq. 33; uniform "
        "over the chord (long-wavelength form) or, with gust_convected = true, at the leading edge, "
        "convected with the flow (each change crosses each element as a ramp one element long); "
        f"{_LINEAR}; the loads carry the gust's rate (its apparent mass). Set without a derivative, "
        "the uniform gust goes by a causal first-order hold from its previous value to the new one "
        "over the next step, the convected gust is held (a change is a sharp-edged gust)",
    ),
    FmuVariable(
        "flap_cmd",
        "input",
        "flap angle command [rad], trailing edge down, the input of the flap actuator (the flap "
        "angle beta follows it within about 1/flap_omega); needs flap = true (non-zero with flap = "
        f"false is an error); valid range [-60, 60] deg; {_LINEAR}",
        unit="rad",
        added=2,
    ),
)

#: The outputs, in the order of :meth:`CoSimSession.output_values`.
OUTPUTS: tuple[FmuVariable, ...] = tuple(
    FmuVariable(name, "output", description, unit=unit)
    for name, unit, description in (
        ("h", "1", "plunge displacement h/b, positive down"),
        ("alpha", "rad", "pitch angle, nose up"),
        ("hdot", "1", "plunge rate d(h/b)/dtau, tau = omega_alpha t"),
        ("alphadot", "rad", "pitch rate dalpha/dtau (rad per unit tau)"),
        ("lift", "1", "lift coefficient c_l = L/(rho U_inf^2 b), positive up"),
        (
            "moment",
            "1",
            "aerodynamic moment coefficient c_m = M_ea/(2 rho U_inf^2 b^2) about the elastic axis, nose up",
        ),
        ("Qh", "1", "generalised aerodynamic plunge force of Eq. (6), -L b/k_alpha"),
        ("Qa", "1", "generalised aerodynamic pitch moment of Eq. (6), M_ea/k_alpha"),
    )
) + (
    FmuVariable(
        "beta", "output", "flap angle, trailing edge down (0 when flap = false)", unit="rad", added=2
    ),
    FmuVariable(
        "hinge_moment",
        "output",
        "flap hinge moment coefficient c_h = M_h/(2 rho U_inf^2 b^2), trailing edge down positive "
        "(about flap_hinge; with flap = false about the default hinge 0.6, the flap held at 0)",
        added=2,
    ),
)
OUTPUT_NAMES = tuple(v.name for v in OUTPUTS)
#: Parameter name -> "real" | "integer" | "boolean" of the session's parameters, in the FMU's order.
PARAMETER_KINDS: dict[str, str] = {v.name: v.kind for v in PARAMETERS if v.session}
_TABLE = {v.name: v for v in PARAMETERS}
_PARAMETER = {p.name: p for p in PARAMETER_TABLE}
#: Initial pitch of the paper's time histories, 3 deg (the table's default of alpha0).
DEFAULT_ALPHA0 = _PARAMETER["alpha0"].default


def declaration_order() -> list[FmuVariable]:
    """Every variable in the order the slave declares them (its value references 0, 1, ...).

    The FMU's first variables come first - the session's parameters, the inputs, the outputs,
    then the FMU's own (speed_ratio, U_L) - and each later addition after them, its parameters,
    inputs and outputs in turn: adding a variable never moves an older value reference.
    """
    groups = (
        [v for v in PARAMETERS if v.session],
        list(INPUTS),
        list(OUTPUTS),
        [v for v in PARAMETERS if not v.session],
    )
    ranked = [(v.added, g, i, v) for g, vs in enumerate(groups) for i, v in enumerate(vs)]
    return [r[-1] for r in sorted(ranked, key=lambda r: r[:3])]


def default_speed(
    fraction: float = DEFAULT_SPEED_FRACTION,
    section: SectionParams | None = None,
    lattice: LatticeParams | None = None,
    rom: RomParams | None = None,
) -> float:
    """``fraction`` times the linear flutter speed U_L of the model (0.3 U_L ~ 1.886 by default)."""
    from ..flutter import flutter_speed  # scipy.optimize: not needed to run the FMU

    fraction = check_range("fraction", fraction, 0.0, None, lo_open=True)
    return fraction * flutter_speed(section=section, lattice=lattice, rom=rom).speed


def parameter_defaults(U: float | None = None) -> dict:
    """The session's parameters with the library's defaults; U defaults to :func:`default_speed`."""
    out = {v.name: v.default for v in PARAMETERS if v.session}
    out["U"] = default_speed() if U is None else float(U)
    return out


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
    #: the flap and its actuator, None for the paper's model (flap = false)
    flap: FlapParams | None = None
    #: the gust input is the leading-edge gust, convected over the chord
    gust_convected: bool = False

    def resolved(self, basis) -> ModelSpec:
        """This spec with the automatic R (n_modes = 0) made the R of ``basis``, the lattice's
        :class:`~airfoil_rom.lattice_basis.LatticeBasis`; ValueError if an explicit R does not
        fit it (it splits a complex pair, or exceeds n_wake). The lattice's relaxation is
        already resolved by :class:`~airfoil_rom.parameters.LatticeParams`."""
        from ..reduction import resolve_rom

        return replace(self, rom=resolve_rom(self.rom, basis))


def _dataclass(cls, values: Mapping, prefix: str = ""):
    """``cls`` built from the values of its fields (those the table has: the lattice's
    ``shedding`` is the library's only)."""
    return cls(**{f.name: values[prefix + f.name] for f in fields(cls) if prefix + f.name in values})


def validate_parameters(values: Mapping) -> ModelSpec:
    """Check every FMU parameter against the table; raise ValueError (ParameterRangeError for a
    value out of range) naming the first bad one and its valid range.

    The check that n_modes fits the lattice (it must not split a complex pair of wake
    modes) and the automatic R (n_modes = 0) need the lattice basis: :meth:`ModelSpec.resolved`.
    """
    missing = [k for k in PARAMETER_KINDS if k not in values]
    if missing:
        raise ValueError(f"missing parameter(s): {', '.join(missing)}")
    unknown = [k for k in values if k not in PARAMETER_KINDS]
    if unknown:
        raise ValueError(f"unknown parameter(s): {', '.join(map(str, unknown))}")
    v = {name: check_parameter(_PARAMETER[name], values[name]) for name in PARAMETER_KINDS}
    # checked even when flap = false: a bad value is an error whether or not it is used
    flap = _dataclass(FlapParams, v, prefix="flap_")
    # The library's dataclasses from their own fields (the table uses the same names; the flap's
    # carry a flap_ prefix): a new field needs its table entry and nothing here.
    return ModelSpec(
        section=_dataclass(SectionParams, v),
        stiffness=_dataclass(PitchStiffness, v),
        lattice=_dataclass(LatticeParams, v),
        rom=_dataclass(RomParams, v),
        U=v["U"],
        h0=v["h0"],
        alpha0=v["alpha0"],
        hdot0=v["hdot0"],
        alphadot0=v["alphadot0"],
        max_step=v["max_step"],
        flap=flap if v["flap"] else None,
        gust_convected=v["gust_convected"],
    )


def _canonical(values: Mapping) -> dict:
    """Parameter values as plain Python scalars of their kind (for comparison and JSON)."""
    out = {}
    for name, kind in PARAMETER_KINDS.items():
        x = values[name]
        out[name] = float(x) if kind == "real" else int(x) if kind == "integer" else bool(x)
    return out
