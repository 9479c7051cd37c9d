"""What one point of a sweep computes: ``flutter``, ``lco`` or ``orbit``.

* ``flutter`` - the linear flutter speed and frequency by the ROM root locus (Section 6.1,
  :func:`airfoil_rom.flutter_speed`) and by V-g and p-k with Theodorsen's exact C(k) and V-g
  with R. T. Jones' approximation (:mod:`airfoil_rom.vg_method`, :mod:`airfoil_rom.pk_method`):
  the four methods of ``airfoil-rom flutter``, per point of any section, damping, lattice or ROM
  parameter.
* ``lco`` - a time simulation from the initial state (``airfoil-rom simulate``): the pitch and
  plunge extremes after the transient, the dominant pitch frequency, the local maxima (the
  points of a bifurcation diagram), and the motion's class (:func:`airfoil_rom.classify_motion`
  with the largest Lyapunov exponent when the section is not periodic; a motion at rest inside
  the freeplay band is an equilibrium, :func:`airfoil_rom.bifurcation.rests_in_band`). Through
  the library or, with ``fmu``, through that FMU.
* ``orbit`` - shooting and Floquet stability (:func:`airfoil_rom.find_periodic_orbit`) of the
  orbit reached from the initial pitch (``airfoil-rom lco``).

A point is a :class:`PointJob` (picklable: it goes to worker processes); its row
(:func:`.point.compute`) is, one value per column of the quantity, in the columns' order. A point that
has no result (a divergent motion, no flutter crossing, no orbit) is a row too, with its
message. Each point runs with single-threaded BLAS (:mod:`airfoil_rom._blas`), so a row does
not depend on the process that computed it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from ..cosim.spec import PARAMETERS, parameter_defaults, validate_parameters
from ..parameters import LatticeParams, PitchStiffness, RomParams, SectionParams

__all__ = [
    "Column",
    "Quantity",
    "QUANTITIES",
    "PointJob",
    "flutter_row",
    "lco_row",
    "orbit_row",
    "missing_row",
]

#: Local maxima of alpha and h kept per lco point (the last ones of the window): the points
#: of a bifurcation diagram (a period-k orbit shows k of them, chaos a cloud).
N_PEAKS = 32


@dataclass(frozen=True)
class Column:
    """An output column: its name, unit and kind ("real", "integer", "bool", "text")."""

    name: str
    unit: str
    kind: str = "real"


@dataclass(frozen=True)
class LcoSettings:
    """Run lengths of an lco point (tau = omega_alpha t): as ``airfoil-rom simulate``.

    transient None: tau_end / 2. lyapunov_tau: length of the Lyapunov estimate for a motion
    whose section is not periodic (0: none; the class then falls back on the spectrum).
    """

    tau_end: float = 2000.0
    transient: float | None = None
    dt_out: float = 0.1
    lyapunov_tau: float = 1500.0

    def window_start(self) -> float:
        return 0.5 * self.tau_end if self.transient is None else float(self.transient)


@dataclass(frozen=True)
class OrbitSettings:
    """t_settle: tau of the time simulation that gives the shooting its first guess."""

    t_settle: float = 1500.0


@dataclass(frozen=True)
class FlutterSettings:
    """The flutter sweep has no run settings."""


_SPEED = Column("U", "U_inf/(b omega_alpha)")
_UL = Column("U_L", "U_inf/(b omega_alpha), ROM root locus of the point's section, lattice and ROM")
_EXTREMES = (
    Column("alpha_min_deg", "deg, nose up"),
    Column("alpha_max_deg", "deg, nose up"),
    Column("h_min", "h/b, positive down"),
    Column("h_max", "h/b, positive down"),
)
_MESSAGE = Column("message", "why a result is missing (empty: every result computed)", "text")
# the grid's parameters by group: the library dataclasses' fields (the table's names)
_SECTION = tuple(f.name for f in fields(SectionParams))
_LATTICE = tuple(f.name for f in fields(LatticeParams) if f.name != "shedding")
_LATTICE += tuple(f.name for f in fields(RomParams))
_STIFFNESS = tuple(f.name for f in fields(PitchStiffness))
_MOTION = _STIFFNESS + ("alpha0", "h0")


@dataclass(frozen=True)
class Quantity:
    """A sweep quantity: the parameters its grid may set, its output columns, its settings."""

    name: str
    description: str
    parameters: tuple[str, ...]
    columns: tuple[Column, ...]
    settings: type
    fmu: bool = False  # can run through an FMU


FLUTTER_METHODS = ("rom", "vg", "pk", "vg_jones")

QUANTITIES = {
    "flutter": Quantity(
        "flutter",
        "linear flutter speed and frequency: ROM root locus, V-g and p-k (exact C(k)), V-g (Jones)",
        _SECTION + _LATTICE,
        tuple(
            c
            for m in FLUTTER_METHODS
            for c in (
                Column(f"{m}_speed", "U_inf/(b omega_alpha)"),
                Column(f"{m}_frequency", "omega/omega_alpha"),
            )
        )
        + (_MESSAGE,),
        FlutterSettings,
    ),
    "lco": Quantity(
        "lco",
        "time simulation: extremes, dominant frequency, local maxima and class of the late motion",
        _SECTION + _LATTICE + _MOTION + ("alphadot0", "hdot0", "max_step", "speed_ratio", "U"),
        (_SPEED, _UL)
        + _EXTREMES
        + (
            Column("dominant_frequency", "omega/omega_alpha of pitch"),
            Column("n_alpha_maxima", "local pitch maxima after the transient", "integer"),
            Column("kind", "equilibrium | periodic | quasi-periodic | chaotic | divergent", "text"),
            Column("period", "Poincare-section points per period (periodic), else 0", "integer"),
            Column("lyapunov", "largest Lyapunov exponent per unit tau (nan: not computed)"),
            Column("rest_in_band", "the window stays inside |alpha| <= alpha_s", "bool"),
            Column("diverged", "the motion reached the model's bound (60 deg, 100 h/b)", "bool"),
            Column("alpha_peaks_deg", f"deg, the last {N_PEAKS} local pitch maxima, space separated", "text"),
            Column("h_peaks", f"h/b, the last {N_PEAKS} local plunge maxima, space separated", "text"),
            _MESSAGE,
        ),
        LcoSettings,
        fmu=True,
    ),
    "orbit": Quantity(
        "orbit",
        "periodic orbit by shooting from the settled motion: period, extremes, Floquet stability",
        _SECTION + _LATTICE + _STIFFNESS + ("alpha0", "speed_ratio", "U"),
        (_SPEED, _UL, Column("period", "tau = omega_alpha t"))
        + _EXTREMES
        + (
            Column("stable", "every non-trivial Floquet multiplier inside the unit circle", "bool"),
            Column("max_multiplier", "largest modulus of the non-trivial Floquet multipliers"),
            Column("trivial_multiplier_error", "|mu_trivial - 1|, the shooting's check"),
            Column("symmetric", "the orbit is its own mirror image (y -> -y after T/2)", "bool"),
            Column("residual", "shooting residual"),
            Column("converged", "the shooting converged", "bool"),
            _MESSAGE,
        ),
        OrbitSettings,
    ),
}

#: name -> the parameter table's entry (name, kind, unit, range, description)
TABLE = {v.name: v for v in PARAMETERS}


def settings_of(quantity: str, values: dict):
    """The quantity's settings dataclass from keyword values (ValueError naming an unknown one)."""
    cls = QUANTITIES[quantity].settings
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(values) - names)
    if unknown:
        known = ", ".join(sorted(names)) or "none"
        raise ValueError(f"{quantity} sweep: unknown setting(s) {', '.join(unknown)}; its settings: {known}")
    return cls(**values)


@dataclass(frozen=True)
class PointJob:
    """One point: the quantity, the model parameters (table names and units), the settings and
    the FMU (None: the library). ``speed_ratio`` None: the speed is ``params["U"]``."""

    quantity: str
    params: tuple  # ((name, value), ...) of every table parameter the point sets
    speed_ratio: float | None
    settings: object = field(default_factory=FlutterSettings)
    fmu: str | None = None


def model_values(job: PointJob) -> dict:
    """Every session parameter of the table: its default, or the point's value (U = 1 until known)."""
    values = parameter_defaults(U=1.0)
    values.update(dict(job.params))
    return values


_FLUTTER_CACHE: dict[tuple, tuple[float, str]] = {}


def linear_flutter_speed(section, lattice, rom) -> tuple[float, str]:
    """(U_L, "") by the ROM root locus, or (nan, why); once per configuration and process."""
    from ..flutter import flutter_speed

    key = (section, lattice, rom)
    if key not in _FLUTTER_CACHE:
        try:
            _FLUTTER_CACHE[key] = (flutter_speed(section, lattice, rom).speed, "")
        except RuntimeError as exc:
            _FLUTTER_CACHE[key] = (math.nan, str(exc))
    return _FLUTTER_CACHE[key]


def _resolved(job: PointJob):
    """The point's validated parameters with the R of its lattice (the automatic R made definite;
    ValueError, the library's message, for an R that splits a complex pair of wake modes)."""
    from ..lattice_basis import lattice_basis

    spec = validate_parameters(model_values(job))
    return spec.resolved(lattice_basis(spec.lattice))


def _speed(job: PointJob, spec) -> tuple[float, float, str]:
    """(U, U_L, message): U from the point's U or its speed_ratio times U_L (ValueError if U is out
    of range or U_L does not exist)."""
    UL, why = linear_flutter_speed(spec.section, spec.lattice, spec.rom)
    if job.speed_ratio is None:
        U = dict(job.params)["U"]
    elif math.isnan(UL):
        raise ValueError(f"speed_ratio needs U_L, which the ROM root locus does not find: {why}")
    else:
        U = job.speed_ratio * UL
    TABLE["U"].check(U)
    return U, UL, why


def missing_row(quantity: str, message: str, **known) -> tuple:
    """A row with no result: NaN / 0 / False / "" except the values given."""
    out = []
    for c in QUANTITIES[quantity].columns:
        if c.name in known:
            out.append(known[c.name])
        elif c.name == "message":
            out.append(" ".join(message.split()))
        else:
            out.append({"real": math.nan, "integer": 0, "bool": False, "text": ""}[c.kind])
    return tuple(out)


def flutter_row(job: PointJob) -> tuple:
    from ..flutter import flutter_speed
    from ..pk_method import pk_flutter
    from ..vg_method import vg_flutter

    try:
        spec = _resolved(job)
    except ValueError as exc:
        return missing_row("flutter", f"rom: {exc}")
    sec, lat, rom = spec.section, spec.lattice, spec.rom
    methods = {
        "rom": lambda: flutter_speed(sec, lat, rom),
        "vg": lambda: vg_flutter(sec, "exact"),
        "pk": lambda: pk_flutter(sec, "exact"),
        "vg_jones": lambda: vg_flutter(sec, "jones"),
    }
    row, reasons = [], []
    for key in FLUTTER_METHODS:
        try:
            res = methods[key]()
            pt = res if isinstance(res, dict) else res.to_dict()
            row += [float(pt["speed"]), float(pt["frequency"])]
        except (RuntimeError, ValueError) as exc:
            row += [math.nan, math.nan]
            reasons.append(f"{key}: {' '.join(str(exc).split())}")
    return (*row, "; ".join(reasons))


def _peaks_text(values, scale: float = 1.0) -> str:
    return " ".join(repr(float(v) * scale) for v in np.asarray(values)[-N_PEAKS:])


def analyse_window(t, h, alpha, hdot, alphadot, transient, alpha_s, lyapunov) -> dict:
    """The lco columns of a recorded window (from the first sample at or after the transient)."""
    from ..bifurcation import rests_in_band
    from ..dynamics import classify_motion
    from ..response import local_extrema, response_summary

    s = response_summary(t, h, alpha, hdot, alphadot, transient)
    in_band = rests_in_band(s["alpha_min_deg"], s["alpha_max_deg"], math.degrees(alpha_s))
    motion = classify_motion(t, h, alpha, hdot, alphadot, lyapunov=lyapunov)
    _, amax, _, _ = local_extrema(t, alpha, alphadot)
    _, hmax, _, _ = local_extrema(t, h, hdot)
    return {
        **{k: s[k] for k in ("alpha_min_deg", "alpha_max_deg", "h_min", "h_max", "dominant_frequency")},
        "n_alpha_maxima": s["n_alpha_maxima"],
        "kind": "equilibrium" if in_band else motion.kind,
        "period": motion.period,
        "lyapunov": math.nan if motion.lyapunov is None else float(motion.lyapunov),
        "rest_in_band": in_band,
        "diverged": False,
        "alpha_peaks_deg": _peaks_text(amax, 180.0 / math.pi),
        "h_peaks": _peaks_text(hmax),
        "message": "",
    }


def window_indices(settings: LcoSettings) -> tuple[int, int]:
    """(number of output steps, index of the first sample of the window), as ``simulate``."""
    dt = settings.dt_out
    n_out = int(round(settings.tau_end / dt))
    return n_out, math.ceil(settings.window_start() / dt - 1e-9)


def lco_row(job: PointJob) -> tuple:
    from ..aeroelastic import aeroelastic_system
    from ..integrator import DivergenceError
    from ..simulation import simulate

    st: LcoSettings = job.settings
    try:
        spec = _resolved(job)
        U, UL, _ = _speed(job, spec)
    except ValueError as exc:
        return missing_row("lco", str(exc), kind="")
    system = aeroelastic_system(U, spec.section, spec.stiffness, spec.lattice, spec.rom)
    y0 = system.initial_state(h0=spec.h0, alpha0=spec.alpha0, hdot0=spec.hdot0, alphadot0=spec.alphadot0)
    try:
        res = simulate(system, y0, st.tau_end, dt_out=st.dt_out, h_max=spec.max_step)
    except DivergenceError as exc:
        return missing_row("lco", str(exc), U=U, U_L=UL, kind="divergent", diverged=True)
    _, i0 = window_indices(st)
    w = slice(i0, None)

    def lyapunov():
        return _library_lyapunov(system, res.y[-1], st.lyapunov_tau, spec.max_step)

    cols = analyse_window(
        res.t[w],
        res.h[w],
        res.alpha[w],
        res.hdot[w],
        res.alphadot[w],
        st.window_start(),
        spec.stiffness.alpha_s,
        lyapunov if st.lyapunov_tau > 0 else None,
    )
    cols.update(U=U, U_L=UL)
    return tuple(cols[c.name] for c in QUANTITIES["lco"].columns)


#: interval between renormalisations of the Lyapunov estimate, tau (dynamics.largest_lyapunov)
LYAPUNOV_INTERVAL = 5.0


def _library_lyapunov(system, y_end, t_total: float, max_step: float) -> float | None:
    """Largest Lyapunov exponent from the end of the run (Benettin, two library trajectories;
    distances in the structural states h, alpha, h', alpha'); None if the pair diverged.

    Each trajectory keeps one integrator, moved to the renormalised state with ``set_state``
    (building one per interval would cost more than the stepping)."""
    from ..dynamics import largest_lyapunov
    from ..integrator import DivergenceError, PiecewiseIntegrator

    w = np.zeros(system.n)
    w[[system.i_h, system.i_alpha, system.i_hdot, system.i_alphadot]] = 1.0
    integrators: list = []  # the reference's, then the perturbed trajectory's
    calls = [0]

    def advance(y, dt):  # largest_lyapunov advances the reference and the perturbed state in turn
        k = calls[0] % 2
        calls[0] += 1
        if len(integrators) <= k:
            integrators.append(PiecewiseIntegrator(system, y, h_max=max_step))
        else:
            integrators[k].set_state(y)
        integrators[k].advance(dt)
        return np.array(integrators[k].y)

    try:
        lam, _ = largest_lyapunov(advance, y_end, t_total, interval=LYAPUNOV_INTERVAL, weights=w)
    except (DivergenceError, RuntimeError):
        return None
    return lam


def orbit_row(job: PointJob) -> tuple:
    from ..aeroelastic import aeroelastic_system
    from ..periodic_orbits import ShootingError, find_periodic_orbit

    try:
        spec = _resolved(job)
        U, UL, _ = _speed(job, spec)
    except ValueError as exc:
        return missing_row("orbit", str(exc))
    system = aeroelastic_system(U, spec.section, spec.stiffness, spec.lattice, spec.rom)
    try:
        orb = find_periodic_orbit(system, alpha0=spec.alpha0, t_settle=job.settings.t_settle)
    except (ShootingError, RuntimeError) as exc:
        return missing_row("orbit", f"no periodic orbit: {exc}", U=U, U_L=UL)
    d = orb.to_dict()
    d.update(
        U=U,
        U_L=UL,
        max_multiplier=orb.max_multiplier,
        trivial_multiplier_error=float(abs(orb.trivial - 1.0)),
        converged=True,
        message="",
    )
    return tuple(d[c.name] for c in QUANTITIES["orbit"].columns)
