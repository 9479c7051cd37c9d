"""Structural feedback control of the section: PD pitch moment, closed-loop root locus and flutter speed.

The controller of the coupling studies reads the structural outputs and
writes the external pitch moment of Eq. (6) (M/k_alpha, nose up):

    moment_ext = -(k_h h + k_alpha alpha + k_hdot h' + k_alphadot alpha'),

clipped to +-limit. With the linear spring (alpha_s = eta_k = 0) and no
clipping, the closed loop is x' = (A - b_M K) x with b_M the moment column of
B_in. In a co-simulation with communication step dt the controller output is
held over each step; with a Gauss-Seidel ordering (the plant's outputs at t_k
go to the controller before its command is read) the loop is the sampled-data system
x_{k+1} = (Phi - Gamma K) x_k with Phi = exp(A dt), Gamma = int_0^dt exp(A s) ds b_M,
whose flutter speed tends to the continuous one as dt -> 0. (A Jacobi master,
libcosim's, delays the command by one more step.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .aeroelastic import AeroelasticSystem, aeroelastic_system
from .flutter import first_crossing
from .parameters import LatticeParams, PitchStiffness, RomParams, SectionParams, check_range

__all__ = [
    "PDGains",
    "feedback_vector",
    "closed_loop_matrix",
    "closed_loop_flutter_speed",
    "sampled_closed_loop_flutter_speed",
]


@dataclass(frozen=True)
class PDGains:
    """Gains of the structural feedback (dimensionless, on h/b, alpha [rad] and their tau-rates)."""

    k_h: float = 0.0
    k_alpha: float = 0.5
    k_hdot: float = 0.0
    k_alphadot: float = 0.2
    limit: float = 1e3

    def __post_init__(self):
        for name in ("k_h", "k_alpha", "k_hdot", "k_alphadot"):
            check_range(name, getattr(self, name), -1e6, 1e6)
        check_range("limit", self.limit, 0.0, None, lo_open=True)

    def moment(self, h, alpha, hdot, alphadot) -> float:
        m = -(self.k_h * h + self.k_alpha * alpha + self.k_hdot * hdot + self.k_alphadot * alphadot)
        return float(np.clip(m, -self.limit, self.limit))


def feedback_vector(system: AeroelasticSystem, gains: PDGains) -> np.ndarray:
    K = np.zeros(system.n)
    K[system.i_h], K[system.i_alpha] = gains.k_h, gains.k_alpha
    K[system.i_hdot], K[system.i_alphadot] = gains.k_hdot, gains.k_alphadot
    return K


def closed_loop_matrix(system: AeroelasticSystem, gains: PDGains) -> np.ndarray:
    """A_lin - b_M K: the linear closed loop without clipping."""
    return system.A_lin - np.outer(system.B_in[:, 1], feedback_vector(system, gains))


def _system(U, section, lattice, rom):
    return aeroelastic_system(U, section, PitchStiffness.linear(), lattice, rom)


def closed_loop_flutter_speed(
    gains: PDGains,
    section: SectionParams | None = None,
    lattice: LatticeParams | None = None,
    rom: RomParams | None = None,
    U_min: float = 0.5,
    U_max: float = 30.0,
    n_grid: int = 120,
) -> float:
    """First U where the continuous closed loop has an eigenvalue with positive real part."""

    def growth(U):
        return float(
            np.linalg.eigvals(closed_loop_matrix(_system(U, section, lattice, rom), gains)).real.max()
        )

    return first_crossing(growth, U_min, U_max, n_grid, what="the closed loop")[0]


def sampled_closed_loop_flutter_speed(
    gains: PDGains,
    dt: float,
    section: SectionParams | None = None,
    lattice: LatticeParams | None = None,
    rom: RomParams | None = None,
    U_min: float = 0.5,
    U_max: float = 30.0,
    n_grid: int = 120,
) -> float:
    """First U where the sampled-data loop of a co-simulation with step dt has |z| > 1."""
    check_range("dt", dt, 0.0, None, lo_open=True)

    def growth(U):
        s = _system(U, section, lattice, rom)
        n = s.n
        # exp of the augmented matrix gives Phi and Gamma together (Van Loan)
        M = np.zeros((n + 1, n + 1))
        M[:n, :n] = s.A_lin * dt
        M[:n, n] = s.B_in[:, 1] * dt
        E = sla.expm(M)
        Phi, Gam = E[:n, :n], E[:n, n]
        z = np.linalg.eigvals(Phi - np.outer(Gam, feedback_vector(s, gains)))
        return float(np.log(np.abs(z).max()) / dt)

    return first_crossing(growth, U_min, U_max, n_grid, what="the closed loop")[0]
