"""Coupled aeroelastic state space (Eqs. 30-36) and the aerodynamic loads.

State y = [q (n aero states), h_bar, alpha, h_bar', alpha'] (' = d/dtau), n + 4 in all.
The model is written as (Eq. 35)

    A_bar(U) y' = B_bar(U) y - H(y) + [0; 0; F_ext]

with the non-linear part H = [0; 0; 0; f(alpha)] the restoring pitch moment of
Eq. (1) (H_b + H_c of Eq. 36 plus the linear part f_a alpha, which the paper
keeps in K_bar), and F_ext = [force_ext, moment_ext] the external generalised
forces in the form of the right-hand side of Eq. (6).

Derivation (checked against Appendix A). With P = K_a^-1, the bound circulation
is Gamma_a = P (W - K_w Gamma_w) (Eq. 13a), the downwash W = E1 u' + U E2 u
(Eq. 33) and Gamma_w = Psi q + (dx/U) KsCc W' (Eqs. 25, 29). The structural
equation (31) - with the time derivative on its second circulation term, lost
in the printed form, and prefactor 1/(pi mu r_alpha^2), :func:`inv_inertia` -

    M u'' + K u + f = U Q1 Gamma_a + Q2 Gamma_a'

then gives the rows below. As in Appendix A, the third derivative of u that
the static correction brings into Gamma_a' is dropped (Gamma_w' ~= Psi q' +
dx KsCc E2 u''), so the state stays of dimension n + 4.

    aero:   q' - Bq E1 u''                               = (U/dx) Lam q + U Bq E2 u'
    struct: Q2 P Kw Psi q' + A33 u''  = -U Q1 P Kw Psi q + (-K + U^2 Q1 P E2) u + B33 u' - f + F
    A33 = M - Q2 P E1 + dx (Q1 P Kw KsCc E1 + Q2 P Kw KsCc E2)
    B33 = U (Q1 P E1 + Q2 P E2 - dx Q1 P Kw KsCc E2)

These are the blocks of Eq. (36) / Appendix A (A_c31 = Q2 P Kw, A_c33, B_c31 =
-Q1 P Kw, B_c32 = Q1 P E2, B_c33, A_c12 = -C_c E2, A_c13 = -C_c E1), except
that the U A_c32 u' term of the paper's A_bar is moved to the u' column of
B_bar (the same equation, since the middle block of y' is u'); the
first block of B_bar is (U/dx) Lam_R (the printed bar is OCR damage).

Gust input (long-wavelength form): a vertical gust g = w_g / U_inf, positive up, uniform over
the chord, adds U g to every collocation downwash (an upward gust acts like the section moving
down): W = E1 u' + U E2 u + U g 1_M (Eq. 33 with the gust), so W' gains U g' 1_M, g' = dg/dtau.
Each place W enters then carries the gust and its rate:

    aero rows (38b):   q' = ... + Bq W'                   gains  U Bq 1 g'
    Gamma_w (25, 29):  Psi q + (dx/U) KsCc W'             gains  dx KsCc 1 g'
    Gamma_a (13a):     P (W - Kw Gamma_w)                 gains  U P 1 g - dx P Kw KsCc 1 g'
    Gamma_a' (13a):    P (W' - Kw Gamma_w')               gains  U P 1 g'
    struct rows (31):  U Q1 Gamma_a + Q2 Gamma_a'         gain   b_g g + d_g g'

with b_g = U^2 Q1 P 1 and d_g = U Q2 P 1 - U dx Q1 P Kw KsCc 1 (and U Bq 1 in the aero rows).
In Gamma_a' the static correction's dx KsCc 1 g'' is dropped, as the third derivative of u is
for the motion (Appendix A). So A_bar y' = B_bar y + b_g g + d_g g' - H: a derivative of the
input, removed by the change of state variable y = y_hat + T_g g with T_g = A_bar^-1 d_g, which
gives y_hat' = A0 y_hat + e f(alpha) + B_in F + B_ghat g (B_ghat = A0 T_g + B_g) with no input
derivative; the physical state's derivative is y' = y_hat' + T_g g' (:meth:`derivative` with
``gust_rate``). T_g has no h or alpha component (the kinematic rows of A_bar carry no input), so
a gust step leaves h and alpha continuous and makes q and the rates jump by T_g dg.

The loads (Eq. 30, below) of the physical state and its derivative then have two gust terms,

    [l, m, m_h] = y Ly + y' Lyd + g Lg + g' Lgd,
    Lg = U Ga_g FG1,   Lgd = U Ga_gd FG1 + Ga_g FG2,   Ga_g = U P 1,   Ga_gd = -dx P Kw KsCc 1,

FG1 = [F1, G1, H1], FG2 = [F2, G2, H2] (:attr:`AeroelasticSystem.load_rows`,
:attr:`AeroelasticSystem.gust_rate_row`). Ga_g FG2 g' is the bound vortices' share of the
non-circulatory (apparent-mass) load of the gust's rate; the wake's share comes in through
y' = y_hat' + T_g g' (the q that a gust rate sheds); the static correction adds U Ga_gd FG1 g'
(zero without it). On a held section the sum is Theodorsen's pi g' plus the circulatory lift
(Wagner), to the ROM's accuracy (tests/test_gust_loads.py). A jump of g is an impulse of this
load (no sample value) and a jump T_g dg of the state; a gust with a finite rate has it in every
sample. In the frequency domain, g = e^{i omega tau}: y = (i omega - A_lin)^-1 (B_g + i omega
T_g), [l, m, m_h] = y (Ly + i omega Lyd) + Lg + i omega Lgd.

Convected gust (``gust_convected=True``, Kussner/Sears): the gust is given at the leading edge,
g_LE(tau), and is frozen in the flow, so collocation point i (at x_i semichords) sees it after the
convection delay (x_i + 1)/U: g_i(tau) = g_LE(tau - (x_i + 1)/U). The downwash is then
W_i += U g_i, one input per point, g_vec = (g_1..g_M). Every step of the uniform derivation is
linear in the gust's downwash U g 1_M, so it holds column by column with 1_M replaced by the unit
vector e_i:

    Gamma_a += U P g_vec - dx P Kw KsCc g_vec',   Gamma_a' += U P g_vec'   (Eqs. 13a, 25, 29)
    aero rows:   d_G = U Bq                  (n x M, multiplies g_vec')
    struct rows: b_G = U^2 Q1 P,  d_G = U Q2 P - U dx Q1 P Kw KsCc   (multiply g_vec, g_vec')
    loads:       Lg_G = U Ga_G^T FG1,  Lgd_G = U Ga_Gd^T FG1 + Ga_G^T FG2   (M x 3)

with Ga_G = U P, Ga_Gd = -dx P Kw KsCc, and the change of variable y = y_hat + T_g g + T_G g_vec
with T_G = A_bar^-1 d_G, B_G = A_bar^-1 b_G, B_Ghat = A0 T_G + B_G removes g_vec' as T_g removes
g' (y' = y_hat' + T_g g' + T_G g_vec'). The per-point matrices sum (over their columns) to the
uniform ones: d_G 1_M = d_g, b_G 1_M = b_g, Ga_G 1_M = Ga_g, Ga_Gd 1_M = Ga_gd, and the load
rows Lg_G, Lgd_G (:attr:`AeroelasticSystem.gust_load_rows`, :attr:`AeroelasticSystem.gust_rate_rows`)
sum to Lg, Lgd. The uniform input g stays available beside g_vec (the two add). The kernel's
delay line (docs/kernel.md) makes g_vec from the leading-edge gust; :attr:`held_rate_load_rows`
are its slopes' load rows, and docs/gust.md gives the input treatment (slopes, a front width, the
rate in a sample) that makes the samples the physical loads.

Loads (Eq. 30): lift L = rho omega_a^2 b^3 l and moment about the elastic axis
(nose up) M_ea = rho omega_a^2 b^4 m with l = U F1 Gamma_a + F2 Gamma_a',
m = U G1 Gamma_a + G2 Gamma_a' (Eq. 32 without the prefactor), so
c_l = L / (1/2 rho U_inf^2 c) = l / U^2 and c_m = M_ea / (1/2 rho U_inf^2 c^2) = m / (2 U^2).
The generalised forces of Eq. (6) are [-L b/k_alpha, M_ea/k_alpha] = [-l, m] / (pi mu r_alpha^2).
The hinge moment of a trailing-edge flap (TE down positive, :mod:`airfoil_rom.flap`) is
M_h = rho omega_a^2 b^4 m_h with m_h = U H1 Gamma_a + H2 Gamma_a' and c_h = m_h / (2 U^2); it is
evaluated for every motion, about the system's flap hinge or, without a flap, about the default
hinge 0.6 (a 20 % chord flap held at beta = 0; 1 - dx on a lattice too coarse for 0.6).

Trailing-edge flap and its actuator (``flap=FlapParams(...)``). The flap angle beta (TE down
positive) becomes a third generalised coordinate, u = [h, alpha, beta], and the state
y = [q, h, alpha, beta, h', alpha', beta'] (n + 6). The downwash of the flap (flap.py) is
W += U E2f beta + E1f beta', so with E1x = [E1, E1f], E2x = [E2, E2f] (M x 3)

    W = E1x u' + U E2x u,

the same form as Eq. (33). The flap is massless and ideally driven by a second-order actuator,

    beta'' + 2 zeta omega beta' + omega^2 beta = omega^2 flap_cmd      (omega in units of omega_alpha),

with no aerodynamic load in its row: the hinge moment does not back-drive it (an ideal servo;
the hinge moment is an output, for actuator sizing). The flap's inertia and its reaction on the
section are neglected, so the (h, alpha) rows keep M_bar, K_bar, C_bar. In the matrices of the
derivation above this is

    Mx = blockdiag(M_bar, 1), Kx = blockdiag(K_bar, omega^2), Cx = blockdiag(C_bar, 2 zeta omega),
    Q1x = [Q1; 0], Q2x = [Q2; 0]   (3 x M: no aerodynamic row for beta),

and every step of the derivation holds unchanged with u of dimension 3: Gamma_a = P (W - Kw
Gamma_w), Gamma_w = Psi q + (dx/U) KsCc W', the aerodynamic rows q' - Bq E1x u'' = (U/dx) Lam q
+ U Bq E2x u' and the structural rows with A33, B33 built from the x-matrices. beta'' enters the
aerodynamic and structural rows through -Bq E1x u'' and A33 exactly like h'' and alpha'' (the
apparent-mass load of the flap acceleration); it is the actuator's own state derivative, so no
derivative of the input flap_cmd reaches the aerodynamics (beta and beta' are smooth states, and
flap_cmd enters only the beta'' row, as the third column of B_in, omega^2 A_bar^-1 e_beta'').
As for h and alpha, the third derivative of beta from the static correction is dropped. The
rows of A_bar for beta and beta' are unit rows, so those rows of A_bar^-1 are set to unit rows
exactly: the actuator's dynamics are then exact and decoupled in the arithmetic too (a flap held
at zero stays exactly zero whatever the section does).

Without a flap (``flap=None``) the assembly is the 2-DOF code path above, array for array.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ._blas import single_threaded_blas
from .coupling import (
    aerodynamic_rows,
    circulation_rows,
    integrator_split,
    inv_inertia,
    kinematic_rows,
    load_vectors,
    section_coupling,
    structural_rows,
)
from .flap import DEFAULT_HINGE, flap_geometry, hinge_load_vectors
from .gust_columns import convected_gust_columns, uniform_gust_columns
from .parameter_table import ALPHA_LIMIT, H_LIMIT, U_MAX
from .parameters import (
    FlapParams,
    LatticeParams,
    PitchStiffness,
    RomParams,
    SectionParams,
    check_finite,
    check_range,
)
from .reduction import AeroModel, full_aero_model, reduced_aero_model
from .structure import pitch_moment

__all__ = ["AeroelasticSystem", "aeroelastic_system"]


@dataclass(frozen=True, eq=False)
class AeroelasticSystem:
    """The coupled system at one speed U, split for the integrators as

        y' = A0 y + e f(alpha) + B_in F_ext,   alpha = y[i_alpha],

    where A0 = A_bar^-1 B_bar0 with no pitch spring and e = -A_bar^-1 (pitch row).
    The linear system (alpha_s = eta_k = 0) is A_lin = A0 + e c_alpha^T. With a flap,
    F_ext = [force_ext, moment_ext, flap_cmd] and the state has beta, beta' (n_dof = 3).

    Attributes
    ----------
    U : reduced velocity U_inf / (b omega_alpha).
    section, stiffness, aero : the model parts.
    A_bar, B_bar : Eq. (35) with the linear pitch spring in B_bar (f_a = 1).
    A0 : (n, n) state matrix without the pitch spring, A_bar^-1 B_bar0 (Eq. 35).
    e : (n,) the column the restoring pitch moment f(alpha) of Eq. (1) enters by,
        -A_bar^-1 times the unit vector of the pitch-acceleration row (the name is the
        attribute's only meaning in this module).
    B_in : (n, 2) or, with a flap, (n, 3) input columns of F_ext (Eq. 6; flap_cmd scaled by
        omega^2).
    B_g : (n,) forcing of the physical state by the gust, y' = ... + B_g g (for g' = 0).
    T_g : (n,) state offset of the gust, y = y_hat + T_g g.
    B_ghat : (n,) gust forcing of y_hat, A0 T_g + B_g.
    Ga_g : (M,) bound circulation per unit gust, Gamma_a = ... + Ga_g g (and Gamma_a' = ...
        + Ga_g g': the same U P 1).
    Ga_gd : (M,) bound circulation per unit gust rate, Gamma_a = ... + Ga_gd g' (the static
        correction's -dx P Kw KsCc 1; zero without it).
    """

    U: float
    section: SectionParams
    stiffness: PitchStiffness
    aero: AeroModel
    A_bar: np.ndarray
    B_bar: np.ndarray
    A0: np.ndarray
    e: np.ndarray
    B_in: np.ndarray
    B_g: np.ndarray
    T_g: np.ndarray
    B_ghat: np.ndarray
    Ga_g: np.ndarray
    Ga_gd: np.ndarray
    # loads: Gamma_a = Ga_y @ y + Ga_yd @ y',  Gamma_a' = Gd_y @ y + Gd_yd @ y'
    Ga_y: np.ndarray
    Ga_yd: np.ndarray
    Gd_y: np.ndarray
    Gd_yd: np.ndarray
    F1: np.ndarray
    F2: np.ndarray
    G1: np.ndarray
    G2: np.ndarray
    #: the flap and its actuator, or None (the paper's 2-DOF model)
    flap: FlapParams | None = None
    #: hinge-moment load vectors, m_h = U H1 Gamma_a + H2 Gamma_a' (see :mod:`airfoil_rom.flap`)
    H1: np.ndarray | None = None
    H2: np.ndarray | None = None
    #: the hinge the hinge moment is taken about (a panel edge)
    hinge: float = DEFAULT_HINGE
    #: per-point gust matrices (``gust_convected=True``, else None): one column per collocation
    #: point, W_i += U g_i; their column sums are B_g, T_g, B_ghat, Ga_g (see the module docstring)
    B_G: np.ndarray | None = None
    T_G: np.ndarray | None = None
    B_Ghat: np.ndarray | None = None
    Ga_G: np.ndarray | None = None
    #: (M, M) per-point Ga_gd: Gamma_a += Ga_Gd g_vec' (``gust_convected=True``, else None)
    Ga_Gd: np.ndarray | None = None
    #: collocation points x_i (semichords from mid-chord) of the per-point gust, else None
    x_colloc: np.ndarray | None = None

    @property
    def gust_convected(self) -> bool:
        """True if the per-point (convected) gust matrices were built."""
        return self.T_G is not None

    @property
    def gust_delays(self) -> np.ndarray:
        """Convection delays (x_i + 1)/U in tau from the leading edge to each collocation point."""
        if self.x_colloc is None:
            raise ValueError("gust_delays needs a system built with gust_convected=True")
        return (self.x_colloc + 1.0) / self.U

    @property
    def gust_front_width(self) -> float:
        """dx/U: the time the convected gust's front takes to cross one element, the width of the
        ramp a jump of the leading-edge gust becomes at each collocation point (docs/gust.md 4.4)."""
        if self.x_colloc is None:
            raise ValueError("gust_front_width needs a system built with gust_convected=True")
        return 2.0 / self.x_colloc.size / self.U

    @cached_property
    def gust_load_rows(self) -> np.ndarray:
        """(M, 3): [l, m, m_h] += g_vec @ Lg_G, the per-point form of load_rows' Lg."""
        if self.Ga_G is None:
            raise ValueError("gust_load_rows needs a system built with gust_convected=True")
        return self.U * self.Ga_G.T @ self._load_vectors[0]

    @cached_property
    def gust_rate_rows(self) -> np.ndarray:
        """(M, 3): [l, m, m_h] += g_vec' @ Lgd_G, the per-point form of :attr:`gust_rate_row`
        (Lgd_G = U Ga_Gd^T FG1 + Ga_G^T FG2, with y' the physical derivative)."""
        if self.Ga_G is None:
            raise ValueError("gust_rate_rows needs a system built with gust_convected=True")
        FG1, FG2 = self._load_vectors
        return self.U * self.Ga_Gd.T @ FG1 + self.Ga_G.T @ FG2

    @cached_property
    def gust_rate_row(self) -> np.ndarray:
        """(3,): [l, m, m_h] += g' Lgd, the loads of the gust's rate g' = dg/dtau for y' the
        physical derivative (Lgd = U Ga_gd FG1 + Ga_g FG2, module docstring)."""
        FG1, FG2 = self._load_vectors
        return self.U * self.Ga_gd @ FG1 + self.Ga_g @ FG2

    @cached_property
    def held_rate_load_rows(self) -> tuple[np.ndarray, np.ndarray | None]:
        """The gust rates' loads for an integrator of y_hat, whose y' is the held derivative
        (:meth:`derivative` without the rates): r_g = Lyd^T T_g + Lgd (3,) and, for the convected
        gust, r_G = Lyd^T T_G + Lgd_G (M, 3) (else None), so that [l, m, m_h] = loads(y, y'_held,
        g, gust_points=g_vec) + g' r_g + g_vec' r_G (the kernel's slope load rows)."""
        Lyd = self.load_rows[1]
        r_g = Lyd.T @ self.T_g + self.gust_rate_row
        return r_g, None if self.T_G is None else self.T_G.T @ Lyd + self.gust_rate_rows

    @cached_property
    def _load_vectors(self) -> tuple[np.ndarray, np.ndarray]:
        """FG1 = [F1, G1, H1], FG2 = [F2, G2, H2] (M, 3): Eq. (30)'s vectors and the hinge's."""
        return np.column_stack([self.F1, self.G1, self.H1]), np.column_stack([self.F2, self.G2, self.H2])

    @property
    def n_aero(self) -> int:
        return self.aero.n_states

    @property
    def n_dof(self) -> int:
        """Generalised coordinates: 2 (h, alpha) or, with a flap, 3 (h, alpha, beta)."""
        return 2 if self.flap is None else 3

    @property
    def n(self) -> int:
        return self.aero.n_states + 2 * self.n_dof

    @property
    def i_h(self) -> int:
        return self.n_aero

    @property
    def i_alpha(self) -> int:
        return self.n_aero + 1

    @property
    def i_beta(self) -> int | None:
        """Index of the flap angle beta, None without a flap."""
        return None if self.flap is None else self.n_aero + 2

    @property
    def i_hdot(self) -> int:
        return self.n_aero + self.n_dof

    @property
    def i_alphadot(self) -> int:
        return self.n_aero + self.n_dof + 1

    @property
    def i_betadot(self) -> int | None:
        """Index of beta', None without a flap."""
        return None if self.flap is None else self.n_aero + 5

    def initial_state(self, h0=0.0, alpha0=0.0, hdot0=0.0, alphadot0=0.0) -> np.ndarray:
        """State vector with zero aerodynamic (and flap) states and the given structural initial
        conditions; h0 and alpha0 (rad) inside the divergence bounds H_LIMIT and ALPHA_LIMIT (the
        FMU's ranges), the rates finite (ValueError naming the bad one)."""
        y = np.zeros(self.n)
        y[self.i_h] = check_range("h0", h0, -H_LIMIT, H_LIMIT)
        y[self.i_alpha] = check_range("alpha0", alpha0, -ALPHA_LIMIT, ALPHA_LIMIT)
        y[self.i_hdot] = check_finite("hdot0", hdot0)
        y[self.i_alphadot] = check_finite("alphadot0", alphadot0)
        return y

    def input_vector(self, force_ext=0.0, moment_ext=0.0, flap_cmd=0.0) -> np.ndarray:
        """The vector B_in multiplies: [force_ext, moment_ext] (+ flap_cmd with a flap).

        ValueError naming ``flap_cmd`` if it is non-zero and the system has no flap."""
        if self.flap is None:
            if flap_cmd != 0.0:
                raise ValueError(
                    f"flap_cmd = {flap_cmd:g} needs a flap: the system has none (flap = None; "
                    "valid range without a flap: 0)"
                )
            return np.array([force_ext, moment_ext])
        return np.array([force_ext, moment_ext, flap_cmd])

    @cached_property
    def A_lin(self) -> np.ndarray:
        """State matrix of the linear system (pitch spring everywhere, alpha_s = eta_k = 0)."""
        A = self.A0.copy()
        A[:, self.i_alpha] += self.e
        return A

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of the linear system (d/dtau)."""
        return np.linalg.eigvals(self.A_lin)

    def derivative(
        self,
        y: np.ndarray,
        force_ext: float = 0.0,
        moment_ext: float = 0.0,
        gust: float = 0.0,
        flap_cmd: float = 0.0,
        gust_rate: float = 0.0,
    ) -> np.ndarray:
        """y' of the non-linear system (physical state y): A0 y + e f(alpha) + B_in F + B_g g
        + T_g g', with ``gust_rate`` g' = dg/dtau (0: the gust held constant)."""
        f = float(pitch_moment(y[self.i_alpha], self.stiffness))
        u = self.input_vector(force_ext, moment_ext, flap_cmd)
        yd = self.A0 @ y + self.e * f + self.B_in @ u + self.B_g * gust
        return yd + self.T_g * gust_rate if gust_rate else yd

    def derivative_points(self, y: np.ndarray, g_vec, g_vec_rate=None, **inputs) -> np.ndarray:
        """y' with the per-point gust g_vec (M,) and its rate g_vec' (None: held) as well
        (``gust_convected`` systems): :meth:`derivative` + B_G g_vec + T_G g_vec'."""
        if self.B_G is None:
            raise ValueError("gust_points needs a system built with gust_convected=True")
        yd = self.derivative(y, **inputs) + self.B_G @ np.asarray(g_vec, dtype=float)
        return yd if g_vec_rate is None else yd + self.T_G @ np.asarray(g_vec_rate, dtype=float)

    def circulation(self, y: np.ndarray, ydot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bound circulation Gamma_a and its tau-derivative from the state and its derivative."""
        return self.Ga_y @ y + self.Ga_yd @ ydot, self.Gd_y @ y + self.Gd_yd @ ydot

    def loads(
        self,
        y: np.ndarray,
        ydot: np.ndarray,
        gust=0.0,
        gust_rate=0.0,
        gust_points=None,
        gust_points_rate=None,
    ) -> dict[str, np.ndarray]:
        """Lift and moment (Eq. 30) for states y (..., n) and their derivatives.

        Returns ``l``, ``m`` (Eq. 30 divided by rho omega_a^2 b^3, b^4), ``cl``
        = l/U^2, ``cm`` = m/(2U^2) about the elastic axis (nose up), the
        generalised forces ``Qh`` = -l/(pi mu r^2), ``Qa`` = m/(pi mu r^2) of Eq. (6),
        and the hinge moment ``mh`` (TE down positive, about :attr:`hinge`) with its
        coefficient ``ch`` = mh/(2U^2).

        ``ydot`` is the physical state's derivative, :meth:`derivative` (with the same
        ``gust_rate``; :meth:`derivative_points` with the same rates for the per-point gust).
        ``gust`` and ``gust_rate`` (scalars or per sample) are the uniform gust g = w_g/U_inf and
        its rate g' = dg/dtau; ``gust_points``, ``gust_points_rate`` (M,) or (..., M) the
        per-point gust g_vec of a convected-gust system and its rate (None: none, held).
        """
        Ly, Lyd, Lg = self.load_rows
        lm = np.asarray(y, dtype=float) @ Ly + np.asarray(ydot, dtype=float) @ Lyd
        lm = lm + np.multiply.outer(np.asarray(gust, dtype=float), Lg)
        lm = lm + np.multiply.outer(np.asarray(gust_rate, dtype=float), self.gust_rate_row)
        if gust_points is not None:
            lm = lm + np.asarray(gust_points, dtype=float) @ self.gust_load_rows
        if gust_points_rate is not None:
            lm = lm + np.asarray(gust_points_rate, dtype=float) @ self.gust_rate_rows
        return self.load_dict(lm[..., 0], lm[..., 1], lm[..., 2])

    def load_dict(self, l, m, mh) -> dict[str, np.ndarray]:
        """The loads of :meth:`loads` from l, m and the hinge moment m_h of Eq. (30) (scalars or arrays)."""
        cl, cm, Qh, Qa = self.load_coefficients(l, m)
        ch = mh / (2.0 * self.U**2)
        return {"l": l, "m": m, "cl": cl, "cm": cm, "Qh": Qh, "Qa": Qa, "mh": mh, "ch": ch}

    def load_coefficients(self, l, m):
        """(c_l, c_m, Qh, Qa) from l, m of Eq. (30), scalars or arrays (see :meth:`loads`)."""
        U2 = self.U * self.U
        s = inv_inertia(self.section)
        return l / U2, m / (2.0 * U2), -s * l, s * m

    @cached_property
    def load_rows(self):
        """(n, 3), (n, 3), (3,): [l, m, m_h] = y @ Ly + y' @ Lyd + g Lg, the loads of Eq. (30) and
        the hinge moment as rows."""
        U = self.U
        FG1, FG2 = self._load_vectors
        Ly = U * self.Ga_y.T @ FG1 + self.Gd_y.T @ FG2
        Lyd = U * self.Ga_yd.T @ FG1 + self.Gd_yd.T @ FG2
        Lg = U * self.Ga_g @ FG1
        return Ly, Lyd, Lg


@single_threaded_blas
def aeroelastic_system(
    U: float,
    section: SectionParams | None = None,
    stiffness: PitchStiffness | None = None,
    lattice: LatticeParams | None = None,
    rom: RomParams | None = None,
    full: bool = False,
    flap: FlapParams | None = None,
    gust_convected: bool = False,
) -> AeroelasticSystem:
    """Assemble Eq. (35) at reduced velocity U.

    ``full=True`` couples the unreduced continuous wake (every wake element a
    state, no static correction needed) instead of the R-mode ROM: the
    reference the ROM converges to as R grows. ``flap`` adds a trailing-edge flap
    with its actuator (see the module docstring); None is the paper's 2-DOF model.
    ``gust_convected=True`` also builds the per-point gust matrices B_G, T_G, B_Ghat, Ga_G of the
    convected gust (module docstring); False builds exactly the arrays it always did.

    The steps, each a helper: the section's matrices (Eqs. 31-34) and the flap's extension of
    them, the rows of A_bar and B_bar (aerodynamic Eq. 38b, kinematic, structural Eqs. 31/36),
    the split y' = A0 y + e f(alpha) + B_in F_ext for the integrators, the gust columns
    (uniform, then per point for the convected gust) and the circulation rows of the loads
    (Eqs. 13a, 25, 29, 30).
    """
    if not isinstance(gust_convected, (bool, np.bool_)):
        raise ValueError(f"gust_convected must be a Boolean, got {gust_convected!r}")
    U = check_range("U", U, 0.0, U_MAX, lo_open=True)
    section = SectionParams() if section is None else section
    stiffness = PitchStiffness() if stiffness is None else stiffness
    lattice = LatticeParams() if lattice is None else lattice
    aero = full_aero_model(lattice) if full else reduced_aero_model(lattice, rom)
    F1, F2, G1, G2 = load_vectors(lattice, section.a)
    mats, hinge = section_coupling(U, section, lattice, aero, flap, (F1, F2, G1, G2))
    H1, H2 = hinge_load_vectors(lattice, hinge)
    hinge = flap_geometry(lattice, hinge).hinge

    A_bar, B_bar = np.zeros((mats.ns, mats.ns)), np.zeros((mats.ns, mats.ns))
    aerodynamic_rows(mats, A_bar, B_bar)
    kinematic_rows(mats, A_bar, B_bar)
    structural_rows(mats, A_bar, B_bar)
    A_inv, A0, pitch_column, B_in = integrator_split(mats, A_bar, B_bar, flap)
    B_g, T_g, B_ghat, Ga_g, Ga_gd = uniform_gust_columns(mats, A_inv, A0)
    conv = convected_gust_columns(mats, A_inv, A0, lattice) if gust_convected else {}
    Ga_y, Ga_yd, Gd_y, Gd_yd = circulation_rows(mats)

    return AeroelasticSystem(
        U=U,
        section=section,
        stiffness=stiffness,
        aero=aero,
        A_bar=A_bar,
        B_bar=B_bar,
        A0=A0,
        e=pitch_column,
        B_in=B_in,
        B_g=B_g,
        T_g=T_g,
        B_ghat=B_ghat,
        Ga_g=Ga_g,
        Ga_gd=Ga_gd,
        Ga_y=Ga_y,
        Ga_yd=Ga_yd,
        Gd_y=Gd_y,
        Gd_yd=Gd_yd,
        F1=F1,
        F2=F2,
        G1=G1,
        G2=G2,
        flap=flap,
        H1=H1,
        H2=H2,
        hinge=hinge,
        **conv,
    )
