"""The piecewise-linear + cubic aeroelastic system, described once for the integrator and the flow.

The system (:mod:`airfoil_rom.aeroelastic`, Eq. 35 with the restoring moment of Eq. 1) is

    y_hat' = A0 y_hat + e f(alpha) + B u(t),   y = y_hat + T u(t),

with f of Eq. (1) piecewise smooth: in the freeplay band |alpha| <= alpha_s (region 0) f = 0, and
above/below it (region +-1) f = d + eta_k d^3, d = alpha -+ alpha_s. In each region the linear part
is constant - A0 in the band, A_lin = A0 + e c_alpha^T outside - so in region r

    y_hat' = A_r y_hat + c_r + e g_c(alpha) + B u(t),   c_r = -r alpha_s e,   g_c = eta_k d^3.

With alpha_s = 0 there is one smooth region (A_lin, g_c = eta_k alpha^3), numbered 1.

The inputs u are the channels of the compiled kernel (:mod:`airfoil_rom.kernel_binding`):
force_ext, moment_ext, the uniform gust g, flap_cmd and, for a convected gust, the gust at each
collocation point. A gust enters through the change of variable y = y_hat + T u of
:mod:`airfoil_rom.aeroelastic` (T = T_g, T_G: the gust has no input derivative in y_hat's
equation), so T is zero but for the gust channels; the loads are [l, m, m_h] = y Ly + y' Lyd +
u Lu + u' Ls (Eq. 30 and the hinge moment, with the gust rates' rows of docs/gust.md).

:func:`piecewise_system` gathers these arrays and the eigen-decomposition of each region's matrix
(numpy/LAPACK, once per :class:`AeroelasticSystem`); the kernel folds it into one coordinate per
real mode or conjugate pair (with the real-mode fix) and decouples the flap actuator exactly
(docs/kernel.md). :meth:`PiecewiseSystem.kernel` builds a kernel with these regions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._blas import single_threaded_blas
from .aeroelastic import AeroelasticSystem
from .kernel_binding import CHANNELS, Kernel
from .parameter_table import ALPHA_LIMIT, H_LIMIT  # the divergence guard

__all__ = ["PiecewiseSystem", "RegionBasis", "piecewise_system", "input_slope_load_rows"]



@dataclass(frozen=True, eq=False)
class RegionBasis:
    """The eigen-decomposition A = V diag(D) V^-1 of one region's matrix (all n modes)."""

    A: np.ndarray
    D: np.ndarray
    V: np.ndarray
    Vinv: np.ndarray


@dataclass(frozen=True, eq=False)
class PiecewiseSystem:
    """The regions, boundaries, cubic term, inputs and load rows of one :class:`AeroelasticSystem`.

    Attributes
    ----------
    system : the assembled system.
    alpha_s, eta_k : Eq. (1).
    regions : {0: the band (A0), 1: outside (A_lin)}; only 1 when alpha_s = 0.
    B, T : (n, n_inputs) input columns of y_hat' and offsets y = y_hat + T u.
    Lu : (n_inputs, 3) the inputs' own load rows (the gust's Lg, per point for a convected gust).
    Ls : (n_inputs, 3) load rows of the input slopes (the gust rates', :func:`input_slope_load_rows`).
    """

    system: AeroelasticSystem
    alpha_s: float
    eta_k: float
    regions: dict
    B: np.ndarray
    T: np.ndarray
    Lu: np.ndarray
    Ls: np.ndarray

    @property
    def single_region(self) -> bool:
        return self.alpha_s == 0.0

    @property
    def n_points(self) -> int:
        return 0 if self.system.T_G is None else self.system.T_G.shape[1]

    def basis(self, r: int) -> RegionBasis:
        return self.regions[0 if (r == 0 and not self.single_region) else 1]

    def half_eigenvalues(self, r: int) -> np.ndarray:
        """The eigenvalues of the kernel's coordinates in region r: the real ones and the +Im
        member of each conjugate pair, in the order of the eigen-decomposition."""
        D = self.basis(r).D
        return D[D.imag >= 0]

    def cubic_term(self, alpha: float, r: int) -> float:
        """The cubic part eta_k d^3 of f(alpha) in region r (Eq. 1; 0 in the freeplay band)."""
        if r == 0:
            return 0.0
        d = alpha if self.single_region else alpha - r * self.alpha_s
        return self.eta_k * d * d * d

    def boundaries(self, r: int) -> tuple:
        """(boundary, sigma) pairs: inside region r means sigma (alpha - boundary) >= 0."""
        if self.single_region:
            return ()
        s = self.alpha_s
        return ((s, -1.0), (-s, 1.0)) if r == 0 else ((r * s, float(r)),)

    def vector_field(self, y: np.ndarray, r: int) -> np.ndarray:
        """y' of region r with no input: A_r y + c_r + e g_c(alpha)."""
        s = self.system
        A = self.basis(r).A
        c = 0.0 if (r == 0 or self.single_region) else -r * self.alpha_s * s.e
        return A @ y + c + s.e * self.cubic_term(float(y[s.i_alpha]), r)

    def region_of(self, y: np.ndarray) -> int:
        """Region of a state with no input; on a boundary the direction of motion decides (the
        rate or, at rest, the pitch acceleration, the same on both sides)."""
        if self.single_region:
            return 1
        s = self.system
        a, ad, b = float(y[s.i_alpha]), float(y[s.i_alphadot]), self.alpha_s
        add = 0.0
        if abs(a) == b and ad == 0.0:
            add = float(self.vector_field(y, 0)[s.i_alphadot])
        if a > b or (a == b and (ad > 0 or (ad == 0 and add > 0))):
            return 1
        if a < -b or (a == -b and (ad < 0 or (ad == 0 and add < 0))):
            return -1
        return 0

    def kernel(self, h_max: float, bounds: bool = True, front_width=None) -> Kernel:
        """A compiled kernel with these regions (divergence bounds ALPHA_LIMIT, H_LIMIT, or none);
        for the convected gust its delay line with ``front_width`` per point (a time; None: one
        element, :attr:`AeroelasticSystem.gust_front_width`)."""
        s = self.system
        flap = s.flap
        k = Kernel(
            dict(
                n=s.n,
                n_points=self.n_points,
                i_h=s.i_h,
                i_alpha=s.i_alpha,
                i_alphadot=s.i_alphadot,
                i_beta=-1 if flap is None else s.i_beta,
                i_betadot=-1 if flap is None else s.i_betadot,
                actuator_modes=0 if flap is None else (1 if flap.zeta < 1.0 else 2),
                alpha_s=self.alpha_s,
                eta_k=self.eta_k,
                h_max=h_max,
                alpha_limit=ALPHA_LIMIT if bounds else math.inf,
                h_limit=H_LIMIT if bounds else math.inf,
            )
        )
        Ly, Lyd, _ = s.load_rows
        for key, basis in self.regions.items():
            k.set_region(key, basis.D, basis.V, basis.Vinv, s.e, self.B, self.T, Ly, Lyd, self.Lu)
        k.set_slope_load_rows(self.Ls)
        if self.n_points:
            width = np.full(self.n_points, s.gust_front_width) if front_width is None else front_width
            k.line_setup(s.x_colloc, width, s.U)
        return k


def input_slope_load_rows(system: AeroelasticSystem, n_inputs: int) -> np.ndarray:
    """Load rows of the input slopes, [l, m, m_h] += u' Ls (docs/gust.md, section 2).

    The kernel's y' is the held derivative (y_hat' without the inputs' rates), so the rows are
    :attr:`AeroelasticSystem.held_rate_load_rows`: the uniform gust's r_g = Lyd^T T_g + Lgd (the
    apparent-mass load of g' and the wake's share through T_g g') and, per collocation point of a
    convected gust, r_G = Lyd^T T_G + Lgd_G. force_ext, moment_ext and flap_cmd have none: their
    offsets T are zero and they enter no load row (the flap's rate acts through beta, a state).
    """
    Ls = np.zeros((n_inputs, 3))
    r_g, r_G = system.held_rate_load_rows
    Ls[2] = r_g
    if r_G is not None:
        Ls[CHANNELS:] = r_G
    return Ls


def piecewise_system(system: AeroelasticSystem) -> PiecewiseSystem:
    """The :class:`PiecewiseSystem` of ``system`` (built once per system and kept with it).

    It is kept in the system's own ``__dict__`` (as ``functools.cached_property`` would), not in a
    module-level table: the PiecewiseSystem refers to its system, so a weak-keyed table would keep
    every system ever built alive. The pair is a plain reference cycle, freed with the system.
    """
    pw = system.__dict__.get("_piecewise")
    if pw is None:
        pw = _build(system)
        system.__dict__["_piecewise"] = pw
    return pw


@single_threaded_blas
def _basis(A: np.ndarray, U: float) -> RegionBasis:
    D, V = np.linalg.eig(A)
    cond = np.linalg.cond(V)
    if cond > 1e12:
        raise RuntimeError(
            "the state matrix is too close to defective for the exponential integrator "
            f"(cond(V) = {cond:.2e}) at U = {U:g}"
        )
    return RegionBasis(A=A, D=D, V=V, Vinv=np.linalg.inv(V))


def _build(system: AeroelasticSystem) -> PiecewiseSystem:
    st = system.stiffness
    alpha_s, eta_k = float(st.alpha_s), float(st.eta_k)
    regions = {1: _basis(system.A_lin, system.U)}
    if alpha_s != 0.0:
        regions[0] = _basis(system.A0, system.U)
    n = system.n
    zero = np.zeros(n)
    flap_col = zero if system.flap is None else system.B_in[:, 2]
    B = [system.B_in[:, 0], system.B_in[:, 1], system.B_ghat, flap_col]
    T = [zero, zero, system.T_g, zero]
    _, _, Lg = system.load_rows
    Lu = [np.zeros(3), np.zeros(3), Lg, np.zeros(3)]
    if system.T_G is not None:
        B += list(system.B_Ghat.T)
        T += list(system.T_G.T)
        Lu += list(system.gust_load_rows)
    n_inputs = CHANNELS + (0 if system.T_G is None else system.T_G.shape[1])
    return PiecewiseSystem(
        system=system,
        alpha_s=alpha_s,
        eta_k=eta_k,
        regions=regions,
        B=np.column_stack(B),
        T=np.column_stack(T),
        Lu=np.array(Lu),
        Ls=input_slope_load_rows(system, n_inputs),
    )
