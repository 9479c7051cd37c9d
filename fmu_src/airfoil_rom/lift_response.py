"""Lift response to harmonic plunge and pitch (Section 5, Eqs. 37-38; Fig. 5).

Time here is tau' = U_inf t / b, so the aerodynamic model runs with U = 1:
the downwash is W = E1 u' + E2 u and one wake element is convected per
dtau' = dx. For h_bar = e^{i k tau'} (or alpha = e^{i k tau'} about the elastic
axis a) the lift coefficient C_L = L / (rho U_inf^2 b) = L / (1/2 rho U_inf^2 c)
is C_L(k) e^{i k tau'}; the functions below return the complex C_L(k) per unit
amplitude, comparable with Theodorsen's C_h and C_alpha of Appendix B.

* ``rom``: Eqs. (37)-(38), the R-mode continuous ROM; Section 5 neglects the
  static correction (the default here); ``static_correction=True`` adds it.
  Eq. (37) as printed lost the dot on its second term: C_L = F1 Gamma_Q + F2 Gamma_Q'.
* ``full``: the unreduced continuous model (every wake element a state).
* ``discrete``: the discrete-time lattice of Eq. (14) itself, z = e^{i k dx}.
  The unsteady lift term needs dGamma_a/dtau' of the sampled circulation; by
  default it is the central difference (z^1/2 - z^-1/2)/dx, second-order
  accurate; ``derivative="backward"``, (1 - 1/z)/dx, is first-order and adds a
  phase lag of about k dx / 2 (1.4 deg at k = 1, M = 40).

Inputs (``motion``), each per unit amplitude ~ e^{i k tau'}:

* ``"plunge"``, ``"pitch"``: W = E1 u' + E2 u (Eq. 33, U = 1);
* ``"gust"``: a uniform vertical gust g = w_g/U_inf, positive up: W_i = g;
* ``"flap"``: the trailing-edge flap angle beta (TE down, hinge ``hinge``):
  W = E1f beta' + E2f beta (:func:`airfoil_rom.flap.flap_downwash`);
* ``"sears"``: the convected (frozen) gust, given at the leading edge: it reaches the
  collocation point x_i after the delay x_i + 1 (in tau'), so g = e^{i k tau'} at the leading
  edge gives W_i = e^{-i k (x_i + 1)}. Its reference is Sears' function referred to the
  leading edge, 2 pi S(k) e^{-ik}.

:func:`load_transfer` returns the lift c_l, the moment about the elastic axis c_m
(Eq. 30: m = G1 Gamma_a + G2 Gamma_a', c_m = m/2) and the flap hinge moment c_h
(m_h = H1 Gamma_a + H2 Gamma_a', c_h = m_h/2, :func:`airfoil_rom.flap.hinge_load_vectors`)
together, for every input.
"""

from __future__ import annotations

from functools import lru_cache
from types import SimpleNamespace

import numpy as np

from .coupling import downwash_matrices, load_vectors
from .flap import DEFAULT_HINGE, flap_downwash, hinge_load_vectors
from .lattice_basis import lattice_basis
from .parameters import LatticeParams, RomParams, check_range
from .reduction import AeroModel, full_aero_model, reduced_aero_model
from .vortex_lattice import discrete_matrices, kernel_matrices, lattice_geometry

__all__ = [
    "lift_transfer",
    "load_transfer",
    "flap_transfer",
    "motion_vector",
    "lift_errors",
    "gust_step_response",
    "MOTIONS",
]

#: inputs of :func:`load_transfer`
MOTIONS = ("plunge", "pitch", "gust", "flap", "sears")


def motion_vector(motion: str) -> np.ndarray:
    """Unit amplitude of [h_bar, alpha] for ``"plunge"`` or ``"pitch"`` (zeros for ``"gust"``)."""
    if motion == "plunge":
        return np.array([1.0, 0.0])
    if motion == "pitch":
        return np.array([0.0, 1.0])
    if motion in ("gust", "flap", "sears"):
        return np.array([0.0, 0.0])
    raise ValueError(f"motion must be one of {', '.join(map(repr, MOTIONS))}, got {motion!r}")


class _Inputs:
    """Downwash and load vectors of one lattice, elastic axis and hinge (U = 1)."""

    def __init__(self, lat: LatticeParams, a: float, motion: str, hinge: float):
        self.motion = motion
        self.u_hat = motion_vector(motion)
        self.E1, self.E2 = downwash_matrices(lat, a)
        self.F1, self.F2, self.G1, self.G2 = load_vectors(lat, a)
        self.H1, self.H2 = hinge_load_vectors(lat, hinge)
        self.E1f, self.E2f = flap_downwash(lat, hinge)
        _, xc = lattice_geometry(lat)
        self.delay = xc + 1.0  # convection time from the leading edge to each collocation point

    def downwash(self, s: complex) -> np.ndarray:
        """Complex downwash amplitude W per unit input at d/dtau' = s."""
        m = self.motion
        if m == "gust":  # uniform gust g = w_g/U_inf: W = g at every collocation point
            return np.ones(self.E1.shape[0], dtype=complex)
        if m == "flap":
            return self.E1f * s + self.E2f
        if m == "sears":  # convected gust given at the leading edge
            return np.exp(-s * self.delay)
        return (self.E1 * s + self.E2) @ self.u_hat

    def loads(self, Ga: np.ndarray, d: complex) -> tuple[complex, complex, complex]:
        """(c_l, c_m, c_h) from Gamma_a and the factor d of its time derivative."""
        cl = (self.F1 + d * self.F2) @ Ga
        cm = 0.5 * (self.G1 + d * self.G2) @ Ga
        ch = 0.5 * (self.H1 + d * self.H2) @ Ga
        return cl, cm, ch


def _continuous(aero: AeroModel, inp: _Inputs, k, static):
    basis = aero.basis
    dx = basis.dx
    s = 1j * k
    W = inp.downwash(s)
    Wd = s * W
    n = aero.n_states
    q = np.linalg.solve(s * np.eye(n) - aero.Lam / dx, aero.Bq @ Wd)
    Gw = aero.Psi @ q
    if static:
        Gw = Gw + dx * aero.KsCc @ Wd
    Ga = basis.P @ (W - basis.Kw @ Gw)
    return inp.loads(Ga, s)


@lru_cache(maxsize=8)
def _discrete_parts(lat: LatticeParams) -> SimpleNamespace:
    """A_d, B_d, G of Eq. (14) and P = K_a^-1, K_w of Eq. (13a): all the discrete lattice needs
    (cheap: no eigen-decomposition or matrix logarithm, unlike :func:`lattice_basis`)."""
    d = discrete_matrices(lat)
    Ka, Kw = kernel_matrices(lat)
    parts = {"Ad": d["Ad"], "Bd": d["Bd"], "G": d["G"], "P": np.linalg.inv(Ka), "Kw": Kw}
    parts["Ad_inv"] = np.linalg.inv(parts["Ad"])
    for v in parts.values():
        v.setflags(write=False)
    return SimpleNamespace(**parts)


def _discrete(lat: LatticeParams, inp: _Inputs, k, derivative="central"):
    basis = _discrete_parts(lat)
    dx = lat.dx
    s = 1j * k
    z = np.exp(s * dx)
    W = inp.downwash(s)  # sampled harmonic downwash
    Gw = np.linalg.solve(z * basis.Ad - basis.Bd, basis.G @ W) * (z - 1.0)
    Ga = basis.P @ (W - basis.Kw @ Gw)
    if derivative == "central":
        d = (np.sqrt(z) - 1.0 / np.sqrt(z)) / dx
    elif derivative == "backward":
        d = (1.0 - 1.0 / z) / dx
    else:
        raise ValueError(f"derivative must be 'central' or 'backward', got {derivative!r}")
    return inp.loads(Ga, d)


def load_transfer(
    k,
    motion: str = "plunge",
    a: float = -0.5,
    model: str = "rom",
    lattice: LatticeParams | None = None,
    rom: RomParams | None = None,
    static_correction: bool = False,
    derivative: str = "central",
    hinge: float = DEFAULT_HINGE,
) -> dict[str, np.ndarray]:
    """Complex c_l, c_m (about the elastic axis, nose up) and c_h (hinge, TE down) per unit input.

    Returns {"cl", "cm", "ch"}, each complex (scalar k) or an array over k. k >= 0: at k = 0 the
    steady response (the wake carries no circulation in steady flow, Eqs. 14 and 38 with a
    constant downwash). Parameters as :func:`lift_transfer`.
    """
    lattice = LatticeParams() if lattice is None else lattice
    rom = RomParams(n_modes=20, static_correction=static_correction) if rom is None else rom
    check_range("a", a, -1.0, 1.0, lo_open=True, hi_open=True)
    inp = _Inputs(lattice, a, motion, hinge)
    ks = np.atleast_1d(np.asarray(k, dtype=float))
    for kk in ks:
        check_range("k", kk, 0.0, None)
    if model == "rom":
        aero = reduced_aero_model(lattice, rom)
        out = [_continuous(aero, inp, kk, rom.static_correction) for kk in ks]
    elif model == "full":
        aero = full_aero_model(lattice)
        out = [_continuous(aero, inp, kk, False) for kk in ks]
    elif model == "discrete":
        out = [_discrete(lattice, inp, kk, derivative) for kk in ks]
    else:
        raise ValueError(f"model must be 'rom', 'full' or 'discrete', got {model!r}")
    arr = np.array(out).T  # (3, n_k)
    res = {key: arr[i] for i, key in enumerate(("cl", "cm", "ch"))}
    if np.ndim(k) == 0:
        return {key: complex(v[0]) for key, v in res.items()}
    return res


def lift_transfer(
    k,
    motion: str = "plunge",
    a: float = -0.5,
    model: str = "rom",
    lattice: LatticeParams | None = None,
    rom: RomParams | None = None,
    static_correction: bool = False,
    derivative: str = "central",
    hinge: float = DEFAULT_HINGE,
) -> np.ndarray:
    """Complex C_L per unit amplitude at reduced frequencies k (array or scalar).

    Parameters
    ----------
    k : reduced frequency omega b / U_inf, > 0.
    motion : ``"plunge"`` (h_bar, positive down), ``"pitch"`` (alpha about a),
        ``"gust"`` (uniform vertical gust g = w_g/U_inf, positive up), ``"flap"``
        (trailing-edge flap angle beta, TE down) or ``"sears"`` (convected gust g given
        at the leading edge, positive up).
    a : elastic-axis position (pitch axis) from mid-chord in semichords.
    model : ``"rom"``, ``"full"`` or ``"discrete"``.
    static_correction : include Gamma_s in the ROM (Section 5 neglects it).
    derivative : time derivative of the discrete model's circulation
        (``"central"`` or ``"backward"``).
    hinge : flap hinge from mid-chord in semichords (``"flap"`` only; moved to the
        nearest panel edge, :func:`airfoil_rom.flap.flap_geometry`).
    """
    for kk in np.atleast_1d(np.asarray(k, dtype=float)):
        check_range("k", kk, 0.0, None, lo_open=True)
    return load_transfer(k, motion, a, model, lattice, rom, static_correction, derivative, hinge)["cl"]


def flap_transfer(
    k,
    model: str = "rom",
    a: float = -0.5,
    hinge: float = DEFAULT_HINGE,
    lattice: LatticeParams | None = None,
    rom: RomParams | None = None,
    static_correction: bool = False,
    derivative: str = "central",
) -> dict[str, np.ndarray]:
    """c_l, c_m and c_h per unit flap angle beta (TE down): :func:`load_transfer` for ``"flap"``."""
    return load_transfer(k, "flap", a, model, lattice, rom, static_correction, derivative, hinge)


def lift_errors(C: complex, C_ref: complex) -> dict[str, float]:
    """Relative amplitude error and phase error (deg) of C against C_ref."""
    return {
        "amplitude_error": float(abs(C) / abs(C_ref) - 1.0),
        "phase_error_deg": float(np.degrees(np.angle(C / C_ref))),
    }


def gust_step_response(
    tau,
    model: str = "rom",
    lattice: LatticeParams | None = None,
    rom: RomParams | None = None,
    convected: bool = False,
) -> np.ndarray:
    """Lift coefficient after a unit step of the gust g at tau' = 0 (tau' > 0).

    ``convected=False``: a uniform gust, the same on the whole chord at once (a step of the
    angle of attack without pitch rate). For tau' > 0 this is the circulatory lift,
    2 pi phi(tau') with phi Wagner's function (the non-circulatory part is an impulse at
    tau' = 0).

    * ``rom`` / ``full``: the step of W puts q(0+) = Bq 1 (Eq. 38b integrated
      over the step), after which q = exp(Lam tau'/dx) q(0+), Gamma_a =
      P (1 - K_w Psi q) and C_L = F1 Gamma_a + F2 Gamma_a' (the static
      correction only adds to the impulse at tau' = 0).
    * ``discrete``: Eq. (14) marched from rest with W = 1 from step 1 on,
      the lift's derivative term by central differences; returned at the
      requested times by linear interpolation of the samples tau' = n dx.

    ``convected=True``: the sharp-edged gust, whose front passes the leading edge at tau' = 0
    and is convected with the flow: it reaches collocation point x_i at t_i = x_i + 1. Its
    lift is 2 pi psi(tau') with psi Kussner's function. On the lattice the front is spread over
    one element (W_i rises linearly from 0 to 1 over t_i -/+ dx/2): with a sharp front each
    point's step would put an impulse dx F2 P e_i / dx into the continuous model's Gamma_a'.
    The spreading is an O(dx) change of the input, like the lattice's own discretisation error.

    * ``rom`` / ``full``: q' = (Lam/dx) q + Bq W' integrated exactly for the piecewise-constant
      W' of the ramps (modal form), Gamma_a = P (W - K_w Psi q), Gamma_a' = P (W' - K_w Psi q').
    * ``discrete``: Eq. (14) marched from rest with the ramps sampled at tau' = n dx.
    """
    lattice = LatticeParams() if lattice is None else lattice
    tau = np.atleast_1d(np.asarray(tau, dtype=float))
    if np.any(~np.isfinite(tau)) or np.any(tau <= 0):
        raise ValueError("tau must be finite and > 0 (the step acts at tau' = 0)")
    if convected:
        return _convected_step_response(tau, model, lattice, rom)
    F1, F2, _, _ = load_vectors(lattice, 0.0)
    ones = np.ones(lattice.n_chord)
    dx = lattice.dx
    if model in ("rom", "full"):
        basis = lattice_basis(lattice)
        aero = (
            reduced_aero_model(lattice, rom or RomParams(20, False))
            if model == "rom"
            else full_aero_model(lattice)
        )
        lam, V = np.linalg.eig(aero.Lam / dx)
        c0 = np.linalg.solve(V, aero.Bq @ ones)
        E = np.exp(np.outer(tau, lam))  # (n_t, n)
        q = (E * c0) @ V.T
        qd = (E * (lam * c0)) @ V.T
        KP = basis.P @ basis.Kw @ aero.Psi
        Ga = (basis.P @ ones)[None, :] - (q @ KP.T).real
        Gd = -(qd @ KP.T).real
        return Ga @ F1 + Gd @ F2
    if model == "discrete":
        basis = _discrete_parts(lattice)
        n_end = int(np.ceil(tau.max() / dx)) + 2
        Ad_inv = basis.Ad_inv
        Gw = np.zeros(lattice.n_wake)
        Ga_hist = [basis.P @ np.zeros(lattice.n_chord)]
        W_prev = np.zeros(lattice.n_chord)
        for _ in range(n_end):
            W = ones
            Gw = Ad_inv @ (basis.Bd @ Gw + basis.G @ (W - W_prev))
            Ga_hist.append(basis.P @ (W - basis.Kw @ Gw))
            W_prev = W
        Ga = np.array(Ga_hist)
        t = dx * np.arange(Ga.shape[0])
        cl = np.full(Ga.shape[0], np.nan)
        cl[1:-1] = Ga[1:-1] @ F1 + ((Ga[2:] - Ga[:-2]) / (2 * dx)) @ F2
        return np.interp(tau, t[2:-1], cl[2:-1])
    raise ValueError(f"model must be 'rom', 'full' or 'discrete', got {model!r}")


def _convected_step_response(tau, model, lattice, rom):
    F1, F2, _, _ = load_vectors(lattice, 0.0)
    dx = lattice.dx
    _, xc = lattice_geometry(lattice)
    t_on = xc + 1.0 - 0.5 * dx  # each point's ramp: [t_on, t_on + dx]

    def ramp(t):  # (n_t, M): W_i(t)
        return np.clip((np.asarray(t)[:, None] - t_on[None, :]) / dx, 0.0, 1.0)

    if model in ("rom", "full"):
        basis = lattice_basis(lattice)
        aero = (
            reduced_aero_model(lattice, rom or RomParams(20, False))
            if model == "rom"
            else full_aero_model(lattice)
        )
        lam, V = np.linalg.eig(aero.Lam / dx)
        C = np.linalg.solve(V, aero.Bq)  # (n, M): modal input of each point's W'
        # r_j(t) = sum_i C_ji (1/dx) int_{t_on_i}^{min(t, t_on_i + dx)} e^{lam_j (t - sigma)} d sigma
        t0 = t_on[None, None, :]
        te = np.clip(tau[:, None, None], t0, t0 + dx)  # (n_t, 1, M)
        L = lam[None, :, None]
        started = tau[:, None, None] > t0
        # (e^{L (t - t0)} - e^{L (t - te)}) / L, written with expm1 for small L dt
        integ = np.where(
            started,
            np.exp(L * (tau[:, None, None] - te)) * np.expm1(L * (te - t0)) / L,
            0.0,
        )
        r = np.einsum("tjm,jm->tj", integ, C) / dx  # modal q, (n_t, n)
        Wd = ((tau[:, None] > t_on[None, :]) & (tau[:, None] < t_on[None, :] + dx)) / dx  # (n_t, M)
        rd = lam[None, :] * r + Wd @ C.T
        q = r @ V.T
        qd = rd @ V.T
        KP = basis.P @ basis.Kw @ aero.Psi
        Ga = ramp(tau) @ basis.P.T - (q @ KP.T).real
        Gd = Wd @ basis.P.T - (qd @ KP.T).real
        return Ga @ F1 + Gd @ F2
    if model == "discrete":
        basis = _discrete_parts(lattice)
        n_end = int(np.ceil(tau.max() / dx)) + 2
        t = dx * np.arange(n_end + 1)
        Wn = ramp(t)  # (n_end + 1, M), Wn[0] = 0
        Ad_inv = basis.Ad_inv
        Gw = np.zeros(lattice.n_wake)
        Ga = np.zeros((n_end + 1, lattice.n_chord))
        for n in range(1, n_end + 1):
            Gw = Ad_inv @ (basis.Bd @ Gw + basis.G @ (Wn[n] - Wn[n - 1]))
            Ga[n] = basis.P @ (Wn[n] - basis.Kw @ Gw)
        cl = np.full(n_end + 1, np.nan)
        cl[1:-1] = Ga[1:-1] @ F1 + ((Ga[2:] - Ga[:-2]) / (2 * dx)) @ F2
        cl[0] = 0.0
        return np.interp(tau, t[:-1], cl[:-1])
    raise ValueError(f"model must be 'rom', 'full' or 'discrete', got {model!r}")
