"""Pseudo-arclength continuation of periodic orbits, and where their branches end.

The unknowns are X = (y0, T, p): a point y0 of the orbit on the section alpha' = 0, the period
T and one parameter p - the speed ratio U/U_L, the freeplay half-width alpha_s (deg) or the
stiffness ratio eta_k of Eq. (1). The equations are those of the shooting method of
:mod:`airfoil_rom.periodic_orbits`, closed by the pseudo-arclength condition (Keller 1977;
:mod:`airfoil_rom.arclength`), so that stable and unstable orbits are followed alike and the
branch passes folds. The bifurcations between consecutive points (folds, period doublings,
pitchforks, Neimark-Sacker points) are detected and located by
:mod:`airfoil_rom.bifurcation_events`. At a period doubling or a pitchfork the branch can be
switched (:func:`airfoil_rom.branch_switching.switch_branch`).

Where a branch ends:

* ``reached``: at p_end, the last point corrected at p = p_end exactly (natural-parameter
  Newton from the interpolated point), never beyond it;
* ``hopf``: with alpha_s = 0 the system is smooth at the equilibrium, whose linearisation is
  the linear system; as p approaches the Hopf point the amplitude goes to zero and a pair of
  multipliers to 1, and the corrector falls onto the equilibrium (y0 = 0 solves the shooting
  equations for any T). A point whose pitch amplitude has collapsed below
  :data:`HOPF_COLLAPSE` times the largest on the branch ends it: the Hopf point is the root of
  the equilibrium's growth rate (the largest real part of an oscillatory eigenvalue) between
  the last orbit and the collapsed point, by Brent's method to 1e-12; for the speed ratio it
  is U = U_L, p = 1;
* ``equilibrium``: inside the freeplay band the system is linear with the matrix A0 of the
  section without pitch stiffness. Where a pair of eigenvalues of A0 crosses the imaginary
  axis (at U_0, :func:`band_onset_ratio`) the band alone carries neutral oscillations of
  every amplitude up to alpha_s; the LCO branch starts there with its pitch amplitude at
  alpha_s (it grazes the band edges). The continuation ends when max |alpha| comes within
  1e-3 alpha_s of the band; a corrected point inside the band (one of the neutral
  oscillations, of an amplitude that depends on the step) is not kept, and the end is
  recorded at U_0 located to 1e-12 with the grazing orbit's amplitude alpha_s;
* ``returned`` (with ``stay_within``): the branch turned at a fold and came back to the
  start value; it ends there, so that every point lies between the start and p_end;
* ``isola`` (back at the start), ``pitchfork`` (an asymmetric branch joining the symmetric
  one), ``stopped`` (a type in ``stop_at``), ``range`` (|alpha| above the divergence guard),
  ``period`` (T above T_max), ``corrector`` (the step fell below ds_min), ``max_steps``.

:func:`speed_ratio_branch` is the typed entry point of the ``continuation`` command: an orbit
found at one speed ratio, continued to another.

References
----------
Keller, H.B., 1977. Numerical solution of bifurcation and nonlinear eigenvalue problems. In:
Rabinowitz, P. (Ed.), Applications of Bifurcation Theory. Academic Press, 359-384.
Seydel, R., 2010. Practical Bifurcation and Stability Analysis, 3rd ed. Springer.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from .aeroelastic import aeroelastic_system
from .arclength import ArclengthProblem, BranchPoint, branch_point
from .bifurcation_events import Bifurcation, critical_mode, events_between
from .bifurcation_events import locate as locate_bifurcation
from .branch_ends import band_end, band_growth, band_onset_near, hopf_end
from .flutter import flutter_speed, sign_changes
from .limit_cycles import ORBIT_SPEED_RATIO_MAX, LimitCycle, limit_cycle
from .parameter_table import ALPHA_LIMIT
from .parameters import LatticeParams, PitchStiffness, RomParams, SectionParams, check_range
from .periodic_orbits import PeriodicOrbit, PiecewiseFlow, ShootingError

__all__ = [
    "PARAMETERS",
    "HOPF_COLLAPSE",
    "SystemFamily",
    "Branch",
    "continue_branch",
    "band_onset_ratio",
    "speed_ratio_branch",
]

#: continuation parameters and their scale in the arclength norm (and valid range)
PARAMETERS = {
    "speed_ratio": (0.1, (1e-3, ORBIT_SPEED_RATIO_MAX)),
    "alpha_s_deg": (0.1, (1e-4, 28.0)),
    "eta_k": (5.0, (0.0, 1e6)),
}
#: A corrected point whose pitch amplitude is below this fraction of the branch's largest has
#: collapsed onto the equilibrium (measured: from 2.6 deg to below 1e-5 deg in one step at the
#: Hopf point of the pure cubic spring, a ratio below 1e-5; genuine orbits shrink as
#: sqrt(p - p_H), by a factor of about 2-4 per step of ds = 0.05 there).
HOPF_COLLAPSE = 1e-3
#: A point whose pitch amplitude is below alpha_s (1 - BAND_INSIDE) lies inside the band.
BAND_INSIDE = 1e-9


@dataclass
class SystemFamily:
    """The paper's section with one parameter free: builds the system at any value of it."""

    param: str = "speed_ratio"
    speed_ratio: float = 0.3
    alpha_s_deg: float = 0.5
    eta_k: float = 3.0
    section: SectionParams = field(default_factory=SectionParams)
    lattice: LatticeParams = field(default_factory=LatticeParams)
    rom: RomParams = field(default_factory=RomParams)
    U_L: float | None = None

    def __post_init__(self):
        if self.param not in PARAMETERS:
            raise ValueError(f"param must be one of {tuple(PARAMETERS)}, got {self.param!r}")
        if self.U_L is None:
            self.U_L = flutter_speed(self.section, self.lattice, self.rom).speed
        self._cache: dict = {}

    def values(self, p: float) -> dict:
        v = {"speed_ratio": self.speed_ratio, "alpha_s_deg": self.alpha_s_deg, "eta_k": self.eta_k}
        lo, hi = PARAMETERS[self.param][1]
        v[self.param] = check_range(self.param, p, lo, hi)
        return v

    def system(self, p: float):
        v = self.values(p)
        stiff = PitchStiffness(alpha_s=math.radians(v["alpha_s_deg"]), eta_k=v["eta_k"])
        return aeroelastic_system(v["speed_ratio"] * self.U_L, self.section, stiff, self.lattice, self.rom)

    def flow(self, p: float) -> PiecewiseFlow:
        f = self._cache.get(p)
        if f is None:
            if len(self._cache) > 8:
                self._cache.clear()
            f = PiecewiseFlow(self.system(p))
            self._cache[p] = f
        return f


@dataclass
class Branch:
    """A continued branch: its points, bifurcations, how it ended (``end``, one of the kinds of
    the module docstring, and ``stop_reason`` in words) and the time it took."""

    family: SystemFamily
    points: list[BranchPoint]
    bifurcations: list[Bifurcation]
    stop_reason: str
    elapsed: float
    label: str = ""
    end: str = "max_steps"

    @property
    def param(self) -> str:
        return self.family.param

    @property
    def reached(self) -> bool:
        """True if the branch ended at p_end."""
        return self.end == "reached"

    def to_dict(self) -> dict:
        return {
            "parameter": self.param,
            "points": [p.to_dict(self.param) for p in self.points],
            "bifurcations": [b.to_dict(self.param) for b in self.bifurcations],
            "end": self.end,
            "stop_reason": self.stop_reason,
            "elapsed_s": self.elapsed,
            "label": self.label,
        }


def band_onset_ratio(family: SystemFamily | None = None, lo: float = 0.02, hi: float = 0.4) -> float:
    """U/U_L at which a pair of eigenvalues of A0 (the band's linear system, no pitch spring)
    crosses into the right half-plane: the start of the LCO branch at the freeplay band."""
    fam = family or SystemFamily()
    grid = np.linspace(lo, hi, 26)
    g = [band_growth(fam, r) for r in grid]
    i = next(sign_changes(g), None)
    if i is None:
        raise ValueError(f"no eigenvalue of A0 crosses the imaginary axis for U/U_L in [{lo:g}, {hi:g}]")
    return float(brentq(lambda r: band_growth(fam, r), grid[i], grid[i + 1], xtol=1e-12))


def _corrected_at(prob: ArclengthProblem, cur: BranchPoint, nxt: BranchPoint, p: float):
    """The branch point at parameter p between cur and nxt: natural-parameter Newton from the
    interpolated point, else the arclength corrector over the interpolated step; None if both fail."""
    u = (p - cur.p) / (nxt.p - cur.p)
    Xa = np.concatenate([cur.y0, [cur.T, cur.p]])
    Xb = np.concatenate([nxt.y0, [nxt.T, nxt.p]])
    try:
        X, J, M, res = prob.correct_at(Xa + u * (Xb - Xa), p)
    except (ShootingError, np.linalg.LinAlgError):
        return None
    t = prob.tangent(J, cur.tangent)
    return branch_point(prob, X, J, M, res, t, cur.s + u * (nxt.s - cur.s))


def _start(prob: ArclengthProblem, y0, T, p0, p_end, tangent):
    """The first branch point: the start polished on the plane p = p0, its tangent towards p_end."""
    n, ip = prob.n, prob.n + 1
    X = np.concatenate([y0, [T, p0]])
    G, J, M = prob.residual(X)
    A = np.vstack([J, np.eye(n + 2)[ip]])
    for _ in range(8):
        if np.max(np.abs(G)) / np.max(np.abs(X[:n])) < 1e-10:
            break
        X = X + np.linalg.solve(A, -np.concatenate([G, [0.0]]))
        G, J, M = prob.residual(X)
        A = np.vstack([J, np.eye(n + 2)[ip]])
    t = prob.tangent(J, tangent)
    if tangent is None and t[ip] * math.copysign(1.0, p_end - p0) < 0:
        t = -t
    return branch_point(prob, X, J, M, float(np.max(np.abs(G)) / np.max(np.abs(X[:n]))), t, 0.0)


def _next_point(prob: ArclengthProblem, cur: BranchPoint, ds: float, ds_min: float, amp_max: float):
    """The next branch point (pt, X, Newton iterations, the step taken), the step halved where the
    corrector fails or falls onto the equilibrium of a system with freeplay (y0 = 0 solves the
    shooting equations for any T; a genuine end at the band lies at its onset U_0); None once
    the step falls below ds_min."""
    fam = prob.fam
    while True:
        step = _step(prob, cur, ds, ds_min)
        if step is None:
            return None
        X, J, M, res, iters, ds = step
        try:
            pt = branch_point(prob, X, J, M, res, prob.tangent(J, cur.tangent), cur.s + ds)
        except np.linalg.LinAlgError:  # no tangent: the corrector fell onto the equilibrium
            ds *= 0.5
            continue
        alpha_s = math.radians(fam.values(pt.p)["alpha_s_deg"])
        amp = _amplitude(pt)
        collapsed = alpha_s > 0 and amp < alpha_s * (1.0 + 1e-3) and amp < HOPF_COLLAPSE * amp_max
        in_band = alpha_s > 0 and amp < alpha_s * (1.0 - BAND_INSIDE)
        if not (collapsed or (in_band and fam.param == "speed_ratio" and band_onset_near(fam, pt.p) is None)):
            return pt, X, iters, ds
        ds *= 0.5


def _step(prob: ArclengthProblem, cur: BranchPoint, ds: float, ds_min: float):
    """Predictor-corrector from cur; the step halved on failure. (X, J, M, res, iters, ds), or
    None once the step falls below ds_min."""
    Xc = np.concatenate([cur.y0, [cur.T, cur.p]])
    while ds >= ds_min:
        try:
            return (*prob.correct(Xc + ds * cur.tangent * prob.sc, cur.tangent), ds)
        except (ShootingError, np.linalg.LinAlgError, ValueError):
            ds *= 0.5
    return None


def continue_branch(
    family: SystemFamily,
    start,
    p_end: float,
    ds: float = 0.05,
    ds_min: float = 1e-4,
    ds_max: float = 1.0,
    max_steps: int = 400,
    locate: bool = True,
    tangent=None,
    label: str = "",
    T_max: float = 2000.0,
    symmetric: bool | None = None,
    stop_at: tuple = (),
    stay_within: bool = False,
) -> Branch:
    """Follow the orbit ``start`` (a PeriodicOrbit at the family's parameter value, or
    (y0, T, p)) in the family's parameter towards ``p_end``.

    The branch ends as the module docstring lists (``Branch.end``): at p_end exactly, at a Hopf
    point, at the band, back at the start value after a fold (``stay_within``: every point
    then lies between the start and p_end), or at one of the other stops. ``ds`` is the
    arclength step in scaled variables (state / max|y0|, T / T0, p / its scale in
    PARAMETERS), adapted to the number of Newton iterations. A symmetric start (y(T/2) =
    -y(0)) is continued in the half-period form (``symmetric`` overrides the test), which
    keeps the branch symmetric through its pitchforks. ``stop_at``: bifurcation types after
    whose first detection the continuation stops.
    """
    t0 = time.perf_counter()
    prob, y0, T, p0 = _problem(family, start, symmetric)
    pts = [_start(prob, y0, T, p0, p_end, tangent)]
    bifs: list[Bifurcation] = []
    end, stop = "max_steps", f"{max_steps} steps without reaching {family.param} = {p_end:g}"
    direction = math.copysign(1.0, p_end - p0)
    amp_max = _amplitude(pts[0])
    for _ in range(max_steps):
        cur = pts[-1]
        step = _next_point(prob, cur, ds, ds_min, amp_max)
        if step is None:
            end, stop = "corrector", "the corrector failed (step below ds_min)"
            break
        pt, X, iters, ds = step
        if pt.T > T_max:
            end, stop = "period", f"period above {T_max:g}"
            break
        amp = _amplitude(pt)
        alpha_s = math.radians(family.values(pt.p)["alpha_s_deg"])  # the parameter itself, perhaps
        if alpha_s == 0.0 and amp < HOPF_COLLAPSE * amp_max:
            hopf = hopf_end(family, cur, pt)
            if hopf is not None:
                hopf.index = len(pts) - 1
                bifs.append(hopf)
                end, stop = (
                    "hopf",
                    f"Hopf bifurcation at {family.param} = {hopf.p:.6g}: the orbit shrinks to the "
                    "equilibrium",
                )
                break
        amp_max = max(amp_max, amp)
        at_band = alpha_s > 0 and amp < alpha_s * (1.0 + 1e-3)
        if amp > ALPHA_LIMIT:
            pts.append(pt)
            lim = math.degrees(ALPHA_LIMIT)
            end, stop = (
                "range",
                f"left the model's range (|alpha| = {math.degrees(amp):.3g} deg > {lim:g} deg)",
            )
            break
        edge = p_end if (pt.p - p_end) * direction >= 0 else None
        if edge is None and stay_within and (pt.p - p0) * direction < 0:
            edge = p0
        if edge is not None and not at_band:  # leaving [start, p_end]: the point at the edge itself
            at_edge = _corrected_at(prob, cur, pt, edge)
            pt = pt if at_edge is None else at_edge
        # at the band the orbit becomes a neutral oscillation of A0 (a multiplier -> 1): the test
        # functions change there without a bifurcation of the branch itself
        if locate and not at_band:
            bifs += _located_events(prob, cur, pt, len(pts) - 1)
        if not (at_band and amp < alpha_s * (1.0 - BAND_INSIDE)):
            pts.append(pt)  # (a point inside the band is a neutral oscillation, not the branch)
        if any(b.type in stop_at for b in bifs):
            end, stop = (
                "stopped",
                f"stopped at the first {', '.join(sorted({b.type for b in bifs} & set(stop_at)))}",
            )
            break
        if at_band:
            bifs.append(band_end(family, pt, alpha_s))
            bifs[-1].index = len(pts) - 1
            end, stop = "equilibrium", "branch reached the freeplay band (its start at the equilibrium)"
            break
        if edge is not None:
            if edge == p_end:
                end, stop = "reached", f"reached {family.param} = {p_end:g}"
            else:
                end, stop = "returned", f"turned at a fold and came back to {family.param} = {p0:g}"
            break
        closed = _closed(prob, pts, X, ds)
        if closed:
            end, stop = closed
            if end == "pitchfork":
                crit, vec = critical_mode("pitchfork", pt, family.flow(pt.p))
                bifs.append(Bifurcation("pitchfork", pt.p, len(pts) - 1, pt, crit, vec))
            break
        # the band edge: shorten the step as the amplitude approaches alpha_s
        if alpha_s > 0 and amp < 1.02 * alpha_s:
            ds = min(ds, 0.01)
        ds = min(ds_max, ds * (1.5 if iters <= 3 else (1.0 if iters <= 4 else 0.5)))
    return Branch(family, pts, bifs, stop, time.perf_counter() - t0, label, end)


def _problem(family: SystemFamily, start, symmetric: bool | None):
    """The arclength problem of a start (a PeriodicOrbit at the family's value, or (y0, T, p)):
    (problem, y0, T, p0), in the half-period form if the start is symmetric (``symmetric``
    overrides the test y(T/2) = -y(0) to 1e-6)."""
    if isinstance(start, PeriodicOrbit):
        y0, T, p0 = start.y0, start.T, float(getattr(family, family.param))
    else:
        y0, T, p0 = start
    y0 = np.asarray(y0, dtype=float)
    if symmetric is None:
        yh = family.flow(float(p0)).propagate(y0, 0.5 * T, jac=False)[0]
        symmetric = float(np.max(np.abs(yh + y0)) / np.max(np.abs(y0))) < 1e-6
    scale = PARAMETERS[family.param][0]
    prob = ArclengthProblem(family, scale, float(np.max(np.abs(y0))), float(T), half=bool(symmetric))
    return prob, y0, T, p0


def _located_events(prob: ArclengthProblem, cur: BranchPoint, pt: BranchPoint, index: int) -> list:
    """The bifurcations between cur and pt (the point at ``index`` of the branch and the next),
    each located and with its critical multiplier and eigenvector."""
    ip, found = prob.n + 1, []
    for kind in events_between(cur, pt, ip):
        ref = locate_bifurcation(prob, cur, pt, kind, ip) or pt
        crit, vec = critical_mode(kind, ref, prob.fam.flow(ref.p))
        found.append(Bifurcation(kind, ref.p, index, ref, crit, vec))
    return found


def _amplitude(pt: BranchPoint) -> float:
    return max(abs(pt.alpha_max), abs(pt.alpha_min))


def _closed(prob: ArclengthProblem, pts: list[BranchPoint], X, ds: float):
    """(end, reason) if the branch closed on itself or joined the symmetric branch, else None."""
    pt = pts[-1]
    X0 = np.concatenate([pts[0].y0, [pts[0].T, pts[0].p]])
    # back at the start, moving the same way as at the start (near a fold the other side
    # passes close by): a closed branch (isola)
    if (
        len(pts) > 6
        and np.linalg.norm((X - X0) / prob.sc) < min(1.5 * ds, 0.05)
        and pt.tangent @ pts[0].tangent > 0.5
    ):
        return "isola", "closed branch (isola): back at the start"
    # an asymmetric branch that becomes symmetric has reached its pitchfork on the symmetric
    # branch: record it and stop (beyond it the full form would follow either branch)
    if not prob.half and pt.symmetry_residual < 1e-3 and pts[0].symmetry_residual > 1e-2:
        return "pitchfork", "joined the symmetric branch (pitchfork)"
    return None


def speed_ratio_branch(
    start_ratio: float,
    to_ratio: float,
    section: SectionParams | None = None,
    stiffness: PitchStiffness | None = None,
    lattice: LatticeParams | None = None,
    rom: RomParams | None = None,
    alpha0: float = math.radians(3.0),
    ds: float = 0.05,
    max_steps: int = 400,
    U_L: float | None = None,
) -> tuple[LimitCycle, Branch]:
    """The LCO reached at U/U_L = ``start_ratio`` from alpha(0) = ``alpha0`` (rad), continued in
    U/U_L to ``to_ratio``; every point lies between the two (``stay_within``).

    Returns the starting orbit (:func:`airfoil_rom.limit_cycles.limit_cycle`: ShootingError if
    the motion settles to rest or is not periodic, DivergenceError if it diverges) and the
    branch; ``Branch.reached`` tells whether it got to ``to_ratio`` and ``Branch.end`` why not.
    ``U_L`` defaults to the ROM root locus's flutter speed of the section and lattice.
    """
    lo, hi = PARAMETERS["speed_ratio"][1]
    r0 = check_range("speed_ratio", start_ratio, lo, hi)
    r1 = check_range("to", to_ratio, lo, hi)
    ds = check_range("ds", ds, 0.0, 1.0, lo_open=True)
    max_steps = int(check_range("max_steps", max_steps, 1, 100000))
    st = PitchStiffness() if stiffness is None else stiffness
    fam = SystemFamily(
        param="speed_ratio",
        speed_ratio=r0,
        alpha_s_deg=math.degrees(st.alpha_s),
        eta_k=st.eta_k,
        section=section or SectionParams(),
        lattice=lattice or LatticeParams(),
        rom=rom or RomParams(),
        U_L=U_L,
    )
    lco = limit_cycle(fam.system(r0), alpha0=alpha0, U_L=fam.U_L)
    return lco, continue_branch(fam, lco.orbit, r1, ds=ds, max_steps=max_steps, stay_within=True)
