"""A trailing-edge flap on the vortex lattice: geometry, downwash and hinge-moment load vectors.

The flap is the part of the chord aft of the hinge x_h (semichords from mid-chord), rotating
rigidly about it by beta, positive trailing edge down (the same sense as alpha nose up). Its
rotation displaces a flap point downwards by (x - x_h) beta, so at the collocation points aft
of the hinge the downwash (positive down, Eq. 33's convention) gains

    W_i += U beta + (x_i - x_h) beta'          (x_i > x_h),

written as W = ... + U E2f beta + E1f beta' with the (M,) vectors of :func:`flap_downwash`.

Hinge moment. With the panel pressure jump of the lattice, Delta p_j dx = rho (U Gamma_j + dx
d/dt sum_{k<=j} Gamma_k) (the same load model as Eq. 30's F1, F2, G1, G2), the moment about the
hinge of the flap panels, positive trailing edge down, is

    M_h = -sum_{j in flap} (xi_j - x_h) Delta p_j dx = rho omega_a^2 b^4 (U H1 Gamma_a + H2 Gamma_a'),
    H1_j = -(xi_j - x_h) [j in flap],   H2_k = -dx sum_{j >= k, j in flap} (xi_j - x_h),

and its coefficient, normalised like c_m, is c_h = M_h / (1/2 rho U_inf^2 c^2) = m_h / (2 U^2).

Hinge position on the lattice. The hinge must lie on a panel edge x = -1 + j dx (the flap is
a whole number of elements). A hinge between edges is moved to the nearest edge: the flap
then differs by at most dx/2 from the requested one, and :func:`flap_geometry` returns the
hinge actually used. The default 0.6 (a 20 % chord flap) is an edge for every M that is a
multiple of 5 (the paper's M = 40 included).

References
----------
Theodorsen, T., 1935. General theory of aerodynamic instability and the mechanism of flutter.
NACA Report 496 (the flap's downwash and hinge moment in the same conventions).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .parameters import LatticeParams, check_parameter
from .vortex_lattice import lattice_geometry

__all__ = ["FlapGeometry", "flap_geometry", "flap_downwash", "hinge_load_vectors", "DEFAULT_HINGE"]

#: Hinge 0.6 semichords aft of mid-chord: the flap is the last 20 % of the chord.
DEFAULT_HINGE = 0.6


@dataclass(frozen=True)
class FlapGeometry:
    """The flap on one lattice.

    Attributes
    ----------
    hinge : hinge position used, semichords from mid-chord (a panel edge).
    requested : hinge position asked for.
    first_panel : index of the first chord element of the flap.
    n_panels : number of chord elements on the flap.
    """

    hinge: float
    requested: float
    first_panel: int
    n_panels: int

    @property
    def moved(self) -> bool:
        """True if the requested hinge was not on a panel edge and was moved to the nearest one."""
        return abs(self.hinge - self.requested) > 1e-12


def flap_geometry(lat: LatticeParams, hinge: float = DEFAULT_HINGE) -> FlapGeometry:
    """The flap of hinge ``hinge`` on lattice ``lat`` (moved to the nearest panel edge).

    ``hinge`` must lie strictly inside the chord, (-1, 1), and leave at least one element on
    the flap and on the rest of the chord.
    """
    hinge = check_parameter("flap_hinge", hinge)
    M, dx = lat.n_chord, lat.dx
    j = int(round((hinge + 1.0) / dx))
    if not 1 <= j <= M - 1:
        raise ValueError(
            f"flap_hinge = {hinge:g} leaves no whole chord element on the flap or ahead of it for "
            f"n_chord = {M} (panel edges every {dx:g}); valid range [{-1 + dx:g}, {1 - dx:g}]"
        )
    return FlapGeometry(hinge=-1.0 + j * dx, requested=hinge, first_panel=j, n_panels=M - j)


def flap_downwash(lat: LatticeParams, hinge: float = DEFAULT_HINGE) -> tuple[np.ndarray, np.ndarray]:
    """(E1f, E2f), (M,) each: W = ... + E1f beta' + U E2f beta at the collocation points."""
    g = flap_geometry(lat, hinge)
    _, xc = lattice_geometry(lat)
    on = np.arange(lat.n_chord) >= g.first_panel
    E1f = np.where(on, xc - g.hinge, 0.0)
    E2f = on.astype(float)
    return E1f, E2f


def hinge_load_vectors(lat: LatticeParams, hinge: float = DEFAULT_HINGE) -> tuple[np.ndarray, np.ndarray]:
    """(H1, H2), (M,) each: m_h = U H1 Gamma_a + H2 Gamma_a', the hinge moment (TE down positive)."""
    g = flap_geometry(lat, hinge)
    xi, _ = lattice_geometry(lat)
    M = lat.n_chord
    arm = np.where(np.arange(M) >= g.first_panel, xi[:M] - g.hinge, 0.0)
    H1 = -arm
    H2 = -lat.dx * np.cumsum(arm[::-1])[::-1]
    return H1, H2
