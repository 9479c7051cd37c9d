"""Linearised state-space export: x' = A x + B u, y = C x + D u (linear pitch spring, no freeplay).

Inputs u = [force_ext, moment_ext, gust]: the generalised forces of Eq. (6)
(F b/k_alpha positive down, M/k_alpha nose up) and the uniform gust
g = w_g/U_inf (positive up); with a flap (``flap=FlapParams(...)``) a fourth input
flap_cmd [rad], the actuator's command. Outputs y = [h, alpha, lift, moment,
hinge_moment]: h/b, alpha [rad], c_l and c_m about the elastic axis and the hinge
moment coefficient c_h (TE down positive; about the default hinge 0.6 without a
flap); with a flap a sixth output ``flap``, the flap angle beta [rad]. Time is
tau = omega_alpha t.

The state is x = y_hat of :mod:`airfoil_rom.aeroelastic`: the physical state
minus T_g g, the change of variable that removes the gust's derivative. For a
gust step, h and alpha are continuous and the lift responds through D.

Convected gust (``gust_convected=True``): the input ``gust`` is the gust at the leading edge,
reaching collocation point i after the delay d_i = (x_i + 1)/U (:mod:`airfoil_rom.gust`). A
delay has no finite state space, so each point's delay is replaced by its second-order Pade
approximant (all-pass: |P| = 1 on the imaginary axis; its phase -2 atan((w d/2)/(1 - (w d)^2/12))
is 0.034 rad short of -w d at w d = 2, the trailing edge at k = 1)

    e^{-s d} ~ P(s) = (1 - s d/2 + (s d)^2/12) / (1 + s d/2 + (s d)^2/12) = 1 + R(s),
    R(s) = -(12/d) s / (s^2 + (6/d) s + 12/d^2),

realised per point with two states z_i (controllable form): z_i' = [[0, 1], [-12/d^2, -6/d]] z_i
+ [0, 1] g_LE, g_i = g_LE - (12/d) z_i[1]. The per-point gust g_vec then drives the section as
in the time domain: x = [y_hat, z], y = y_hat + T_G g_vec, y_hat' = A y_hat + B_Ghat g_vec
(valid for any signal g_vec, :mod:`airfoil_rom.aeroelastic`), and the loads take
c_G g_vec with c_G = (Ly + Lyd A) T_G + Lyd B_G + Lg_G, the per-point form of the uniform
gust's D column. 2 M states are added (80 on the paper's lattice); the error of the export's
gust-to-lift response against the exact delays is measured in tests/test_convected_gust_time.py.

The gust's rate (docs/gust.md, section 2): the loads carry a term in g' = dg/dtau (the apparent
mass of the gust and the wake's share of it), y_load = C x + D u + E g'. An LTI system with input
g alone cannot hold it (the transfer would grow as i omega: improper), so by default the export
leaves it out, as the FMU before docs/gust.md did. ``gust_rate=True`` adds the input ``gust_rate``
(g', given by the user, e.g. a filtered derivative) as the last column: B column zero (y_hat has
no g'), D column the held rate rows r_g = Lyd^T T_g + Lgd (:attr:`AeroelasticSystem.held_rate_load_rows`);
with the convected gust the rate of the Pade-delayed point signals, g_i' = g' + Cz (Az z_i + Bz g),
adds r_G^T Cz Az to C and r_G^T Cz Bz to the gust's D column, and r_G^T 1 is the rate's D column.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .aeroelastic import aeroelastic_system
from .parameters import FlapParams, LatticeParams, PitchStiffness, RomParams, SectionParams

__all__ = ["StateSpace", "linear_state_space", "pade_delay", "save_state_space", "load_state_space"]

INPUTS = ("force_ext", "moment_ext", "gust")
OUTPUTS = ("h", "alpha", "lift", "moment", "hinge_moment")
FLAP_INPUTS = INPUTS + ("flap_cmd",)
FLAP_OUTPUTS = OUTPUTS + ("flap",)


@dataclass(frozen=True)
class StateSpace:
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple
    input_names: tuple = INPUTS
    output_names: tuple = OUTPUTS
    U: float = 0.0

    def poles(self) -> np.ndarray:
        return np.linalg.eigvals(self.A)

    def step_response(self, t: np.ndarray, input_index: int, amplitude: float = 1.0) -> np.ndarray:
        """Outputs (n_t, n_out) for a step of one input at t = 0 from rest (exact, via the matrix
        exponential)."""
        from scipy.linalg import expm

        b = self.B[:, input_index] * amplitude
        x_inf = -np.linalg.solve(self.A, b)
        out = np.empty((len(t), self.C.shape[0]))
        for i, ti in enumerate(t):
            x = (np.eye(self.A.shape[0]) - expm(self.A * ti)) @ x_inf
            out[i] = self.C @ x + self.D[:, input_index] * amplitude
        return out


def linear_state_space(
    U: float,
    section: SectionParams | None = None,
    lattice: LatticeParams | None = None,
    rom: RomParams | None = None,
    flap: FlapParams | None = None,
    gust_convected: bool = False,
    gust_rate: bool = False,
) -> StateSpace:
    """The linear aeroelastic system at speed U as (A, B, C, D) with named signals.

    ``gust_convected=True``: the gust input is the leading-edge gust, each point's delay by its
    second-order Pade approximant. ``gust_rate=True``: a last input ``gust_rate`` = dg/dtau whose
    D column is the loads of the gust's rate (module docstring)."""
    ss = _convected_state_space(U, section, lattice, rom, flap) if gust_convected else _state_space(
        U, section, lattice, rom, flap)  # fmt: skip
    return _with_gust_rate(ss, U, section, lattice, rom, flap, gust_convected) if gust_rate else ss


def _with_gust_rate(ss: StateSpace, U, section, lattice, rom, flap, convected) -> StateSpace:
    """``ss`` with the input gust_rate (module docstring)."""
    stiffness = PitchStiffness.linear()
    s = aeroelastic_system(U, section, stiffness, lattice, rom, flap=flap, gust_convected=convected)
    n = s.n
    rows = [ss.output_names.index(k) for k in ("lift", "moment", "hinge_moment")]
    scale = np.array([1.0, 0.5, 0.5]) / s.U**2  # l, m, m_h -> c_l, c_m, c_h
    r_g, r_G = s.held_rate_load_rows
    C, D = ss.C.copy(), ss.D.copy()
    if not convected:
        rate = r_g * scale
    else:
        ig = ss.input_names.index("gust")
        for i, d in enumerate(s.gust_delays):
            a, b, c = pade_delay(float(d))
            j = slice(n + 2 * i, n + 2 * i + 2)
            C[rows, j] += np.outer(r_G[i] * scale, c @ a)
            D[rows, ig] += r_G[i] * scale * (c @ b)
        rate = r_G.sum(axis=0) * scale
    D_rate = np.zeros((D.shape[0], 1))
    D_rate[rows, 0] = rate
    B = np.column_stack([ss.B, np.zeros(ss.B.shape[0])])
    return StateSpace(
        A=ss.A,
        B=B,
        C=C,
        D=np.hstack([D, D_rate]),
        state_names=ss.state_names,
        input_names=ss.input_names + ("gust_rate",),
        output_names=ss.output_names,
        U=ss.U,
    )


def _state_space(U, section, lattice, rom, flap) -> StateSpace:
    """The uniform gust's export (module docstring)."""
    s = aeroelastic_system(U, section, PitchStiffness.linear(), lattice, rom, flap=flap)
    n = s.n
    A = s.A_lin
    # columns: force_ext, moment_ext, gust (, flap_cmd)
    B_u = s.B_in if flap is None else s.B_in[:, :2]
    B = np.column_stack([B_u, s.B_ghat] + ([] if flap is None else [s.B_in[:, 2]]))
    # lift/moment: l = U F1 Gamma_a + F2 Gamma_a', Gamma_a = Ga_y y + Ga_yd y' + Ga_g g,
    # Gamma_a' = Gd_y y + Gd_yd y', with y = x + T_g g and y' = A_lin y + B_in F + B_g g
    Uu = s.U
    Ly_l = Uu * s.F1 @ s.Ga_y + s.F2 @ s.Gd_y
    Lyd_l = Uu * s.F1 @ s.Ga_yd + s.F2 @ s.Gd_yd
    Ly_m = Uu * s.G1 @ s.Ga_y + s.G2 @ s.Gd_y
    Lyd_m = Uu * s.G1 @ s.Ga_yd + s.G2 @ s.Gd_yd
    Ly_h = Uu * s.H1 @ s.Ga_y + s.H2 @ s.Gd_y
    Lyd_h = Uu * s.H1 @ s.Ga_yd + s.H2 @ s.Gd_yd
    outputs = OUTPUTS if flap is None else FLAP_OUTPUTS
    C = np.zeros((len(outputs), n))
    D = np.zeros((len(outputs), B.shape[1]))
    C[0, s.i_h] = 1.0
    C[1, s.i_alpha] = 1.0
    half = 1 / (2 * Uu**2)
    for row, (Ly, Lyd, Lg, scale) in enumerate(
        (
            (Ly_l, Lyd_l, Uu * s.F1 @ s.Ga_g, 1 / Uu**2),
            (Ly_m, Lyd_m, Uu * s.G1 @ s.Ga_g, half),
            (Ly_h, Lyd_h, Uu * s.H1 @ s.Ga_g, half),
        ),
        start=2,
    ):
        cx = Ly + Lyd @ A
        C[row] = scale * cx
        D[row, :2] = scale * (Lyd @ B_u)
        D[row, 2] = scale * (cx @ s.T_g + Lyd @ s.B_g + Lg)
        if flap is not None:
            D[row, 3] = scale * (Lyd @ s.B_in[:, 2])
    if flap is None:
        names = tuple(f"q{i}" for i in range(s.n_aero)) + ("h", "alpha", "hdot_hat", "alphadot_hat")
        return StateSpace(A=A, B=B, C=C, D=D, state_names=names, U=Uu)
    C[5, s.i_beta] = 1.0
    names = tuple(f"q{i}" for i in range(s.n_aero))
    names += ("h", "alpha", "beta", "hdot_hat", "alphadot_hat", "betadot")
    return StateSpace(
        A=A, B=B, C=C, D=D, state_names=names, input_names=FLAP_INPUTS, output_names=outputs, U=Uu
    )


def pade_delay(d: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Az, Bz, Cz) of R(s) = P(s) - 1 for the (2, 2) Pade approximant P of e^{-s d}: the delayed
    signal is u + Cz z, z' = Az z + Bz u (module docstring)."""
    if not (d > 0 and np.isfinite(d)):
        raise ValueError(f"delay d must be positive and finite, got {d!r}")
    Az = np.array([[0.0, 1.0], [-12.0 / d**2, -6.0 / d]])
    return Az, np.array([0.0, 1.0]), np.array([0.0, -12.0 / d])


def _convected_state_space(U, section, lattice, rom, flap) -> StateSpace:
    base = _state_space(U, section, lattice, rom, flap)
    s = aeroelastic_system(U, section, PitchStiffness.linear(), lattice, rom, flap=flap, gust_convected=True)
    n, M = s.n, s.x_colloc.size
    ig = base.input_names.index("gust")
    Az = np.zeros((2 * M, 2 * M))
    Bz = np.zeros(2 * M)
    Cz = np.zeros((M, 2 * M))  # g_vec = 1 g_LE + Cz z
    for i, d in enumerate(s.gust_delays):
        a, b, c = pade_delay(float(d))
        j = slice(2 * i, 2 * i + 2)
        Az[j, j], Bz[j], Cz[i, j] = a, b, c
    ones = np.ones(M)
    A = np.zeros((n + 2 * M, n + 2 * M))
    A[:n, :n] = base.A
    A[:n, n:] = s.B_Ghat @ Cz
    A[n:, n:] = Az
    B = np.zeros((n + 2 * M, base.B.shape[1]))
    B[:n] = base.B
    B[:n, ig] = s.B_Ghat @ ones
    B[n:, ig] = Bz
    # the loads' per-point gust row c_G, as the uniform D column: (Ly + Lyd A) T_G + Lyd B_G + Lg_G
    C = np.zeros((base.C.shape[0], n + 2 * M))
    C[:, :n] = base.C
    D = base.D.copy()
    Ly, Lyd, _ = s.load_rows
    cG = (Ly.T + Lyd.T @ s.A_lin) @ s.T_G + Lyd.T @ s.B_G + s.gust_load_rows.T  # (3, M): l, m, m_h
    U2 = s.U**2
    cG = cG * np.array([1 / U2, 1 / (2 * U2), 1 / (2 * U2)])[:, None]
    rows = [base.output_names.index(k) for k in ("lift", "moment", "hinge_moment")]
    C[rows, n:] = cG @ Cz
    D[rows, ig] = cG @ ones
    names = base.state_names + tuple(f"gust_delay{i}_{j}" for i in range(M) for j in (1, 2))
    return StateSpace(
        A=A,
        B=B,
        C=C,
        D=D,
        state_names=names,
        input_names=base.input_names,
        output_names=base.output_names,
        U=s.U,
    )


def save_state_space(ss: StateSpace, path: str | Path) -> Path:
    """Write ``.npz`` or MATLAB ``.mat`` (by suffix) with A, B, C, D and the signal names."""
    path = Path(path)
    data = {
        "A": ss.A,
        "B": ss.B,
        "C": ss.C,
        "D": ss.D,
        "U": np.array(ss.U),
        "state_names": np.array(ss.state_names),
        "input_names": np.array(ss.input_names),
        "output_names": np.array(ss.output_names),
        "time": np.array("tau = omega_alpha t"),
    }
    if path.suffix == ".mat":
        from scipy.io import savemat

        savemat(path, data)
    elif path.suffix == ".npz":
        np.savez(path, **data)
    else:
        raise ValueError(f"out must end in .npz or .mat, got {path.name!r}")
    return path


def load_state_space(path: str | Path) -> StateSpace:
    path = Path(path)
    if path.suffix == ".mat":
        from scipy.io import loadmat

        d = loadmat(path)
        names = lambda k: tuple(str(s).strip() for s in d[k])  # noqa: E731
        U = float(np.ravel(d["U"])[0])
    else:
        d = dict(np.load(path))
        names = lambda k: tuple(str(s) for s in d[k])  # noqa: E731
        U = float(d["U"])
    return StateSpace(
        d["A"], d["B"], d["C"], d["D"], names("state_names"), names("input_names"), names("output_names"), U
    )
