"""The gust's columns of the coupled system (Eqs. 13a, 25, 29, 33; the derivation is in
:mod:`airfoil_rom.aeroelastic`'s docstring): the uniform gust's and, for the convected gust, one
per collocation point, from the section's :class:`~airfoil_rom.coupling.Coupling`.
"""

from __future__ import annotations

import numpy as np

from .coupling import Coupling
from .parameters import LatticeParams
from .vortex_lattice import lattice_geometry

__all__ = ["convected_gust_columns", "uniform_gust_columns"]


def uniform_gust_columns(mats: Coupling, A_inv: np.ndarray, A0: np.ndarray):
    """B_g, T_g, B_ghat, Ga_g, Ga_gd of the uniform gust, W += U g 1_M (Eq. 33): b_g multiplies g,
    d_g multiplies g', removed by y = y_hat + T_g g; Gamma_a gains Ga_g g + Ga_gd g' (Eqs. 13a, 25,
    29; module docstring)."""
    q, v, U, dx = mats.q, mats.v, mats.U, mats.dx
    ones = np.ones(mats.M)
    b_g = np.zeros(mats.ns)
    d_g = np.zeros(mats.ns)
    d_g[q] = U * mats.aero.Bq @ ones
    b_g[v] = U**2 * mats.Q1 @ mats.P @ ones
    d_g[v] = U * (mats.Q2 @ mats.P @ ones) - U * dx * mats.Q1 @ mats.PKwKs @ ones
    T_g = A_inv @ d_g
    B_g = A_inv @ b_g
    B_ghat = A0 @ T_g + B_g
    Ga_g = U * mats.P @ ones
    Ga_gd = -dx * mats.PKwKs @ ones
    return B_g, T_g, B_ghat, Ga_g, Ga_gd


def convected_gust_columns(mats: Coupling, A_inv: np.ndarray, A0: np.ndarray, lattice: LatticeParams):
    """B_G, T_G, B_Ghat, Ga_G, Ga_Gd, x_colloc of the convected gust: the uniform gust's columns per
    collocation point, 1_M -> e_i (Eqs. 13a, 25, 29; module docstring)."""
    q, v, U, dx = mats.q, mats.v, mats.U, mats.dx
    b_G = np.zeros((mats.ns, mats.M))
    d_G = np.zeros((mats.ns, mats.M))
    d_G[q] = U * mats.aero.Bq
    b_G[v] = U**2 * mats.Q1 @ mats.P
    d_G[v] = U * (mats.Q2 @ mats.P) - U * dx * mats.Q1 @ mats.PKwKs
    T_G = A_inv @ d_G
    B_G = A_inv @ b_G
    return dict(
        B_G=B_G,
        T_G=T_G,
        B_Ghat=A0 @ T_G + B_G,
        Ga_G=U * mats.P,
        Ga_Gd=-dx * mats.PKwKs,
        x_colloc=lattice_geometry(lattice)[1].copy(),
    )
