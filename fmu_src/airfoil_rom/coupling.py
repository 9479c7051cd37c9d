"""The coupled system's matrices at one U, the steps of :func:`airfoil_rom.aeroelastic_system`
that build Eq. (35) from them, in the order it calls them: the lattice's downwash and load vectors
(Eqs. 32, 34), the section's matrices and the flap's extension of them (:class:`Coupling`, Eqs.
31-34), the rows of A_bar and B_bar (aerodynamic Eq. 38b, kinematic, structural Eqs. 31/36), the
split y' = A0 y + e f(alpha) + B_in F_ext for the integrators, and the circulation rows of the
loads (Eqs. 13a, 25, 29, 30). The derivation is in :mod:`airfoil_rom.aeroelastic`'s docstring; the
gust's columns are in :mod:`airfoil_rom.gust_columns`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .flap import DEFAULT_HINGE, flap_downwash
from .parameters import FlapParams, LatticeParams, SectionParams
from .reduction import AeroModel
from .structure import damping_matrix, linear_stiffness_matrix, mass_matrix
from .vortex_lattice import lattice_geometry

__all__ = [
    "Coupling",
    "aerodynamic_rows",
    "circulation_rows",
    "downwash_matrices",
    "integrator_split",
    "inv_inertia",
    "kinematic_rows",
    "load_vectors",
    "section_coupling",
    "structural_rows",
]


def downwash_matrices(lat: LatticeParams, a: float) -> tuple[np.ndarray, np.ndarray]:
    """E1, E2 of Eq. (34): W = E1 u' + U E2 u, W_i = h' + (x_i - a) alpha' + U alpha."""
    _, xc = lattice_geometry(lat)
    M = lat.n_chord
    E1 = np.column_stack([np.ones(M), xc - a])
    E2 = np.column_stack([np.zeros(M), np.ones(M)])
    return E1, E2


def load_vectors(lat: LatticeParams, a: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """F1, F2, G1, G2 of Eq. (32): l = U F1 Gamma_a + F2 Gamma_a', m = U G1 Gamma_a + G2 Gamma_a'."""
    xi, _ = lattice_geometry(lat)
    M, dx = lat.n_chord, lat.dx
    xi = xi[:M]
    F1 = np.ones(M)
    F2 = dx * np.arange(M, 0, -1, dtype=float)
    G1 = -(xi - a)
    # h_k = sum_{j>=k} xi_j - (M - k + 1) a
    hk = np.cumsum((xi - a)[::-1])[::-1]
    G2 = -dx * hk
    return F1, F2, G1, G2


@dataclass(frozen=True, eq=False)
class Coupling:
    """The matrices of the derivation (module docstring) at one U, shared by the assembly's steps.

    u = [h, alpha] or, with a flap, [h, alpha, beta] (``nd`` coordinates); the state is
    y = [q (n), u (nd), u' (nd)], ``ns`` = n + 2 nd, with the blocks ``q``, ``u``, ``v`` (= u').
    """

    U: float
    n: int
    M: int
    dx: float
    nd: int
    aero: AeroModel
    P: np.ndarray  # K_a^-1 of Eq. (13a)
    E1: np.ndarray  # Eq. (34), with the flap's column E1f
    E2: np.ndarray
    Q1: np.ndarray  # Eq. (31) with 1/(pi mu r_alpha^2), with a zero row for beta
    Q2: np.ndarray
    Mbar: np.ndarray  # M_bar, K_bar (pitch spring f_a = 1), C_bar; with the actuator's entries
    Klin: np.ndarray
    Cbar: np.ndarray
    PKwPsi: np.ndarray  # P Kw Psi (M, n)
    PKwKs: np.ndarray  # P Kw KsCc (M, M)

    @property
    def ns(self) -> int:
        return self.n + 2 * self.nd

    @property
    def q(self) -> slice:
        return slice(0, self.n)

    @property
    def u(self) -> slice:
        return slice(self.n, self.n + self.nd)

    @property
    def v(self) -> slice:
        return slice(self.n + self.nd, self.ns)


def inv_inertia(section: SectionParams) -> float:
    """1/(pi mu r_alpha^2): the prefactor of the aerodynamic loads in the structural equation
    (31) and the factor from l, m of Eq. (30) to the generalised forces of Eq. (6)."""
    return 1.0 / (np.pi * section.mu * section.r_alpha**2)


def section_coupling(U, section, lattice, aero, flap, loads) -> tuple[Coupling, float]:
    """The section's matrices (Eqs. 31-34) and the flap's extension of them; and the hinge the
    hinge moment is taken about (the flap's, or the default hinge 0.6 without a flap)."""
    F1, F2, G1, G2 = loads
    M, dx = lattice.n_chord, lattice.dx
    P, Kw = aero.basis.P, aero.basis.Kw
    E1, E2 = downwash_matrices(lattice, section.a)
    s = inv_inertia(section)
    Q1 = s * np.vstack([-F1, G1])
    Q2 = s * np.vstack([-F2, G2])
    Mbar = mass_matrix(section)
    Klin = linear_stiffness_matrix(section, pitch=1.0)
    Cbar = damping_matrix(section)
    if flap is None:
        nd = 2
        hinge = min(DEFAULT_HINGE, 1.0 - dx)  # c_h about the default hinge, on any lattice
    else:
        if not isinstance(flap, FlapParams):
            raise ValueError(f"flap must be a FlapParams or None, got {type(flap).__name__}")
        nd = 3
        hinge = flap.hinge
        E1, E2, Q1, Q2, Mbar, Klin, Cbar = _flap_extension(lattice, flap, E1, E2, Q1, Q2, Mbar, Klin, Cbar)
    PKw = P @ Kw
    mats = Coupling(
        U=U,
        n=aero.n_states,
        M=M,
        dx=dx,
        nd=nd,
        aero=aero,
        P=P,
        E1=E1,
        E2=E2,
        Q1=Q1,
        Q2=Q2,
        Mbar=Mbar,
        Klin=Klin,
        Cbar=Cbar,
        PKwPsi=PKw @ aero.Psi,
        PKwKs=PKw @ aero.KsCc,
    )
    return mats, hinge


def _flap_extension(lattice, flap, E1, E2, Q1, Q2, Mbar, Klin, Cbar):
    """u -> [h, alpha, beta]: E1x = [E1, E1f], E2x = [E2, E2f] (the flap's downwash, flap.py),
    Q1x = [Q1; 0], Q2x = [Q2; 0] (no aerodynamic row for beta), and the actuator
    beta'' + 2 zeta omega beta' + omega^2 beta = omega^2 flap_cmd as the third diagonal entry
    of M_bar, K_bar, C_bar (module docstring)."""
    M = lattice.n_chord
    E1f, E2f = flap_downwash(lattice, flap.hinge)
    E1 = np.column_stack([E1, E1f])
    E2 = np.column_stack([E2, E2f])
    Q1 = np.vstack([Q1, np.zeros(M)])
    Q2 = np.vstack([Q2, np.zeros(M)])
    w = flap.omega
    Mbar = _blockdiag(Mbar, 1.0)
    Klin = _blockdiag(Klin, w * w)
    Cbar = _blockdiag(Cbar, 2.0 * flap.zeta * w)
    return E1, E2, Q1, Q2, Mbar, Klin, Cbar


def aerodynamic_rows(mats: Coupling, A_bar: np.ndarray, B_bar: np.ndarray) -> None:
    """The aerodynamic rows (Eq. 38b): q' - Bq E1 u'' = (U/dx) Lam q + U Bq E2 u'."""
    q, v = mats.q, mats.v
    A_bar[q, q] = np.eye(mats.n)
    A_bar[q, v] = -mats.aero.Bq @ mats.E1
    B_bar[q, q] = (mats.U / mats.dx) * mats.aero.Lam
    B_bar[q, v] = mats.U * mats.aero.Bq @ mats.E2


def kinematic_rows(mats: Coupling, A_bar: np.ndarray, B_bar: np.ndarray) -> None:
    """The kinematic rows: (u)' = u'."""
    A_bar[mats.u, mats.u] = np.eye(mats.nd)
    B_bar[mats.u, mats.v] = np.eye(mats.nd)


def structural_rows(mats: Coupling, A_bar: np.ndarray, B_bar: np.ndarray) -> None:
    """The structural rows: Eq. (31) with the loads eliminated (A_c31, A_c33, B_c31-B_c33 of
    Eq. 36 / Appendix A, with U A_c32 moved to the u' column of B_bar; module docstring)."""
    q, u, v, U, dx = mats.q, mats.u, mats.v, mats.U, mats.dx
    Q1, Q2, P, E1, E2, PKwKs = mats.Q1, mats.Q2, mats.P, mats.E1, mats.E2, mats.PKwKs
    A_bar[v, q] = Q2 @ mats.PKwPsi
    A_bar[v, v] = mats.Mbar - Q2 @ P @ E1 + dx * (Q1 @ PKwKs @ E1 + Q2 @ PKwKs @ E2)
    B_bar[v, q] = -U * Q1 @ mats.PKwPsi
    B_bar[v, u] = -mats.Klin + U**2 * Q1 @ P @ E2
    B_bar[v, v] = U * (Q1 @ P @ E1 + Q2 @ P @ E2 - dx * Q1 @ PKwKs @ E2) - mats.Cbar


def integrator_split(mats: Coupling, A_bar: np.ndarray, B_bar: np.ndarray, flap: FlapParams | None):
    """A_bar^-1, A0, e, B_in of y' = A0 y + e f(alpha) + B_in F_ext (Eq. 35 solved for y').

    A0 = A_bar^-1 B_bar0, B_bar0 being B_bar without the linear pitch spring (f(alpha) carries
    it), and e = -A_bar^-1 (pitch row). With a flap the unit rows of beta and beta'' make the
    same rows of A_bar^-1 unit rows, set so exactly."""
    n, ns = mats.n, mats.ns
    i_a, i_ad = n + 1, n + mats.nd + 1
    A_inv = np.linalg.inv(A_bar)
    if flap is not None:
        # the rows of beta and beta'' in A_bar are unit rows: so are those of its inverse
        for i in (n + 2, ns - 1):
            A_inv[i] = 0.0
            A_inv[i, i] = 1.0
    B0 = B_bar.copy()
    B0[i_ad, i_a] += 1.0  # remove the linear pitch spring: f(alpha) carries it
    A0 = A_inv @ B0
    pitch_column = -A_inv[:, i_ad]
    if flap is None:
        B_in = A_inv[:, n + 2 : n + 4]
    else:  # force_ext, moment_ext on the (h, alpha) rows; omega^2 flap_cmd on the beta'' row
        B_in = np.column_stack([A_inv[:, n + 3], A_inv[:, n + 4], flap.omega**2 * A_inv[:, n + 5]])
    return A_inv, A0, pitch_column, B_in


def circulation_rows(mats: Coupling):
    """Ga_y, Ga_yd, Gd_y, Gd_yd: the bound circulation (Eq. 13a with Eqs. 25, 29, 33) and its
    tau-derivative as rows, Gamma_a = Ga_y y + Ga_yd y', Gamma_a' = Gd_y y + Gd_yd y', for the
    loads of Eq. (30)."""
    q, u, v, U, dx = mats.q, mats.u, mats.v, mats.U, mats.dx
    P, E1, E2, PKwPsi, PKwKs = mats.P, mats.E1, mats.E2, mats.PKwPsi, mats.PKwKs
    M, ns = mats.M, mats.ns
    # Gamma_a = P (E1 u' + U E2 u) - P Kw (Psi q + (dx/U) KsCc (E1 u'' + U E2 u'))
    Ga_y = np.zeros((M, ns))
    Ga_yd = np.zeros((M, ns))
    Ga_y[:, q] = -PKwPsi
    Ga_y[:, u] = U * P @ E2
    Ga_y[:, v] = P @ E1 - dx * PKwKs @ E2
    Ga_yd[:, v] = -(dx / U) * PKwKs @ E1
    # Gamma_a' = P (E1 u'' + U E2 u') - P Kw (Psi q' + dx KsCc E2 u'')
    Gd_y = np.zeros((M, ns))
    Gd_yd = np.zeros((M, ns))
    Gd_y[:, v] = U * P @ E2
    Gd_yd[:, q] = -PKwPsi
    Gd_yd[:, v] = P @ E1 - dx * PKwKs @ E2
    return Ga_y, Ga_yd, Gd_y, Gd_yd


def _blockdiag(A: np.ndarray, x: float) -> np.ndarray:
    """blockdiag(A, x) for a square A and a scalar x."""
    size = A.shape[0]
    out = np.zeros((size + 1, size + 1))
    out[:size, :size] = A
    out[size, size] = x
    return out
