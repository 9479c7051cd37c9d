"""Linear flutter by root locus of the coupled state space (Section 6.1, Fig. 6).

The eigenvalues of the linear system (alpha_s = eta_k = 0) are followed over a
range of U with mode tracking (an optimal assignment between consecutive
speeds), the first crossing of the imaginary axis is bracketed on the grid and
then located by Brent's method on the largest real part, so the flutter speed
is not read off the grid.
"""

from __future__ import annotations

import csv
import itertools
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import brentq, linear_sum_assignment

from .aeroelastic import aeroelastic_system
from .parameters import LatticeParams, PitchStiffness, RomParams, SectionParams, check_range
from .structure import linear_stiffness_matrix, mass_matrix

__all__ = ["RootLocus", "root_locus", "flutter_speed", "FlutterPoint", "first_crossing", "sign_changes"]


def _linear_eigs(U, section, lattice, rom, full):
    sysm = aeroelastic_system(U, section, PitchStiffness.linear(), lattice, rom, full=full)
    return np.linalg.eigvals(sysm.A_lin)


def _structural_columns(lam: np.ndarray, section: SectionParams | None) -> np.ndarray:
    """Indices of the 4 eigenvalues closest to the in-vacuo structural ones (+-i omega_1,2)."""
    sec = SectionParams() if section is None else section
    w2 = np.linalg.eigvals(np.linalg.solve(mass_matrix(sec), linear_stiffness_matrix(sec))).real
    targets = np.concatenate([1j * np.sqrt(w2), -1j * np.sqrt(w2)])
    r, c = linear_sum_assignment(np.abs(targets[:, None] - lam[None, :]))
    return c


@dataclass
class RootLocus:
    """Tracked eigenvalues of the linear system against U.

    Attributes
    ----------
    U : (n_U,) speeds.
    eigenvalues : (n_U, n) complex, column j follows one mode over U.
    structural : (n,) bool, the four modes (two pairs) closest at the first speed
        to the in-vacuo plunge and pitch eigenvalues: the branches of Fig. 6
        (start the locus at a low speed so the identification is unambiguous).
    """

    U: np.ndarray
    eigenvalues: np.ndarray
    structural: np.ndarray

    def branches(self) -> np.ndarray:
        """Structural branches with Im >= 0: (n_U, k) complex."""
        cols = [j for j in np.flatnonzero(self.structural) if self.eigenvalues[0, j].imag >= 0]
        return self.eigenvalues[:, cols]

    def save(self, path: str | Path) -> Path:
        """Write the structural branches as CSV (U, then Re/Im/frequency/damping ratio per branch)."""
        path = Path(path)
        br = self.branches()
        with path.open("w", newline="") as f:
            wr = csv.writer(f)
            head = ["U"]
            for j in range(br.shape[1]):
                head += [f"re_{j}", f"im_{j}", f"frequency_{j}", f"damping_ratio_{j}"]
            wr.writerow(head)
            for i, U in enumerate(self.U):
                row = [repr(float(U))]
                for lam in br[i]:
                    row += [lam.real, lam.imag, abs(lam.imag), -lam.real / max(abs(lam), 1e-300)]
                wr.writerow(row)
        return path


def root_locus(
    U,
    section: SectionParams | None = None,
    lattice: LatticeParams | None = None,
    rom: RomParams | None = None,
    full: bool = False,
) -> RootLocus:
    """Eigenvalues of the linear aeroelastic system at each U, tracked by continuity."""
    U = np.asarray(U, dtype=float)
    if U.ndim != 1 or U.size < 1:
        raise ValueError("U must be a non-empty 1-D array of speeds")
    for u in U:
        check_range("U", u, 0.0, None, lo_open=True)
    lam0 = _linear_eigs(U[0], section, lattice, rom, full)
    out = np.empty((U.size, lam0.size), dtype=complex)
    out[0] = lam0
    for i in range(1, U.size):
        lam = _linear_eigs(U[i], section, lattice, rom, full)
        cost = np.abs(out[i - 1][:, None] - lam[None, :])
        r, c = linear_sum_assignment(cost)
        out[i, r] = lam[c]
    structural = np.zeros(lam0.size, dtype=bool)
    structural[_structural_columns(lam0, section)] = True
    return RootLocus(U=U, eigenvalues=out, structural=structural)


@dataclass
class FlutterPoint:
    """The first crossing of the imaginary axis: U_L and the frequency omega/omega_alpha."""

    speed: float
    frequency: float
    bracket: tuple[float, float]

    def to_dict(self) -> dict:
        return {"speed": self.speed, "frequency": self.frequency}

    def to_json(self) -> str:
        return json.dumps(self.to_dict())


def flutter_speed(
    section: SectionParams | None = None,
    lattice: LatticeParams | None = None,
    rom: RomParams | None = None,
    full: bool = False,
    U_min: float = 0.05,
    U_max: float = 20.0,
    n_grid: int = 80,
    xtol: float = 1e-10,
) -> FlutterPoint:
    """Linear flutter speed: first U where the largest real part of an eigenvalue becomes positive.

    The interval [U_min, U_max] is scanned on ``n_grid`` points to bracket the
    first sign change of max Re(lambda), which is then refined by Brent's method
    to ``xtol`` (absolute, in U). Raises RuntimeError if the system is already
    unstable at U_min or no crossing is found. The system is stable on
    [U_min, U_L) up to the grid spacing: an instability window narrower than
    the spacing could be missed.
    """
    check_range("U_min", U_min, 0.0, None, lo_open=True)
    check_range("U_max", U_max, U_min, None, lo_open=True)

    def growth(U):
        return float(_linear_eigs(U, section, lattice, rom, full).real.max())

    UL, bracket = first_crossing(growth, U_min, U_max, n_grid, xtol)
    lam = _linear_eigs(UL, section, lattice, rom, full)
    j = int(np.argmax(lam.real))
    return FlutterPoint(speed=UL, frequency=float(abs(lam[j].imag)), bracket=bracket)


def first_crossing(
    growth, U_min: float, U_max: float, n_grid: int, xtol: float = 1e-10, what: str = "the system"
):
    """First U in [U_min, U_max] where ``growth(U)`` (a largest growth rate) becomes positive.

    The interval is scanned on ``n_grid`` points to bracket the first sign change,
    refined by Brent's method to ``xtol``. Returns (U, (lo, hi)); RuntimeError if
    ``growth(U_min) > 0`` or no sign change is found.
    """
    grid = np.linspace(U_min, U_max, n_grid)
    values = map(growth, grid)  # lazy: the scan stops at the first positive value
    first = next(values)
    if first > 0:
        raise RuntimeError(f"{what} is already unstable at U_min = {U_min:g}")
    i = next(sign_changes(itertools.chain([first], values)), None)
    if i is None:
        raise RuntimeError(f"no crossing of the imaginary axis for {what} in U = [{U_min:g}, {U_max:g}]")
    lo, hi = grid[i], grid[i + 1]
    U = brentq(growth, lo, hi, xtol=xtol, rtol=4 * np.finfo(float).eps)
    return float(U), (float(lo), float(hi))


def sign_changes(values):
    """Indices i, in order, at which ``values[i] <= 0 < values[i + 1]`` (a change from - to +).

    The one sign-change scan of the package: :func:`first_crossing` (the root
    locus and the closed-loop speeds) and the V-g and p-k solvers
    (:mod:`airfoil_rom.vg_method`, :mod:`airfoil_rom.pk_method`) bracket their crossings with it.
    ``values`` may be any iterable, also a lazy one: the scan consumes it only
    as far as the caller draws indices. A pair with a NaN is never a change.
    Pass ``-values`` for changes from + to -.
    """
    prev = None
    for i, v in enumerate(values):
        if prev is not None and prev <= 0.0 < v:
            yield i - 1
        prev = v
