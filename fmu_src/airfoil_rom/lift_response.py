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
"""

from __future__ import annotations

import numpy as np

from .aeroelastic import downwash_matrices, load_vectors
from .parameters import LatticeParams, RomParams, check_range
from .reduction import AeroModel, full_aero_model, reduced_aero_model
from .vortex_lattice import lattice_basis

__all__ = ["lift_transfer", "motion_vector", "lift_errors", "gust_step_response"]


def motion_vector(motion: str) -> np.ndarray:
    """Unit amplitude of [h_bar, alpha] for ``"plunge"`` or ``"pitch"`` (zeros for ``"gust"``)."""
    if motion == "plunge":
        return np.array([1.0, 0.0])
    if motion == "pitch":
        return np.array([0.0, 1.0])
    if motion == "gust":
        return np.array([0.0, 0.0])
    raise ValueError(f"motion must be 'plunge', 'pitch' or 'gust', got {motion!r}")


def _downwash(E1, E2, s, u_hat, motion):
    """Complex downwash amplitude per unit motion (U = 1, tau' time)."""
    if motion == "gust":  # uniform gust g = w_g/U_inf: W = g at every collocation point
        return np.ones(E1.shape[0], dtype=complex)
    return (E1 * s + E2) @ u_hat


def _continuous(aero: AeroModel, E1, E2, F1, F2, k, u_hat, static, motion=""):
    basis = aero.basis
    dx = basis.dx
    s = 1j * k
    W = _downwash(E1, E2, s, u_hat, motion)
    Wd = s * W
    n = aero.n_states
    q = np.linalg.solve(s * np.eye(n) - aero.Lam / dx, aero.Bq @ Wd)
    Gw = aero.Psi @ q
    if static:
        Gw = Gw + dx * aero.KsCc @ Wd
    Ga = basis.P @ (W - basis.Kw @ Gw)
    return (F1 + s * F2) @ Ga


def _discrete(lat: LatticeParams, E1, E2, F1, F2, k, u_hat, derivative="central", motion=""):
    basis = lattice_basis(lat)
    dx = lat.dx
    s = 1j * k
    z = np.exp(s * dx)
    W = _downwash(E1, E2, s, u_hat, motion)  # sampled harmonic downwash
    Gw = np.linalg.solve(z * basis.Ad - basis.Bd, basis.G @ W) * (z - 1.0)
    Ga = basis.P @ (W - basis.Kw @ Gw)
    if derivative == "central":
        d = (np.sqrt(z) - 1.0 / np.sqrt(z)) / dx
    elif derivative == "backward":
        d = (1.0 - 1.0 / z) / dx
    else:
        raise ValueError(f"derivative must be 'central' or 'backward', got {derivative!r}")
    return (F1 + d * F2) @ Ga


def lift_transfer(
    k,
    motion: str = "plunge",
    a: float = -0.5,
    model: str = "rom",
    lattice: LatticeParams | None = None,
    rom: RomParams | None = None,
    static_correction: bool = False,
    derivative: str = "central",
) -> np.ndarray:
    """Complex C_L per unit amplitude at reduced frequencies k (array or scalar).

    Parameters
    ----------
    k : reduced frequency omega b / U_inf, > 0.
    motion : ``"plunge"`` (h_bar, positive down), ``"pitch"`` (alpha about a) or
        ``"gust"`` (uniform vertical gust g = w_g/U_inf, positive up).
    a : elastic-axis position (pitch axis) from mid-chord in semichords.
    model : ``"rom"``, ``"full"`` or ``"discrete"``.
    static_correction : include Gamma_s in the ROM (Section 5 neglects it).
    derivative : time derivative of the discrete model's circulation
        (``"central"`` or ``"backward"``).
    """
    lattice = LatticeParams() if lattice is None else lattice
    rom = RomParams(n_modes=20, static_correction=static_correction) if rom is None else rom
    check_range("a", a, -1.0, 1.0, lo_open=True, hi_open=True)
    u_hat = motion_vector(motion)
    E1, E2 = downwash_matrices(lattice, a)
    F1, F2, _, _ = load_vectors(lattice, a)
    ks = np.atleast_1d(np.asarray(k, dtype=float))
    for kk in ks:
        check_range("k", kk, 0.0, None, lo_open=True)
    if model == "rom":
        aero = reduced_aero_model(lattice, rom)
        out = [_continuous(aero, E1, E2, F1, F2, kk, u_hat, rom.static_correction, motion) for kk in ks]
    elif model == "full":
        aero = full_aero_model(lattice)
        out = [_continuous(aero, E1, E2, F1, F2, kk, u_hat, False, motion) for kk in ks]
    elif model == "discrete":
        out = [_discrete(lattice, E1, E2, F1, F2, kk, u_hat, derivative, motion) for kk in ks]
    else:
        raise ValueError(f"model must be 'rom', 'full' or 'discrete', got {model!r}")
    out = np.array(out)
    return out[0] if np.ndim(k) == 0 else out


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
) -> np.ndarray:
    """Lift coefficient after a unit step of the uniform gust g at tau' = 0 (tau' > 0).

    The same as a step of the angle of attack without pitch rate. For tau' > 0
    this is the circulatory lift, 2 pi phi(tau') with phi Wagner's function
    (the non-circulatory part is an impulse at tau' = 0).

    * ``rom`` / ``full``: the step of W puts q(0+) = Bq 1 (Eq. 38b integrated
      over the step), after which q = exp(Lam tau'/dx) q(0+), Gamma_a =
      P (1 - K_w Psi q) and C_L = F1 Gamma_a + F2 Gamma_a' (the static
      correction only adds to the impulse at tau' = 0).
    * ``discrete``: Eq. (14) marched from rest with W = 1 from step 1 on,
      the lift's derivative term by central differences; returned at the
      requested times by linear interpolation of the samples tau' = n dx.
    """
    lattice = LatticeParams() if lattice is None else lattice
    tau = np.atleast_1d(np.asarray(tau, dtype=float))
    if np.any(tau <= 0):
        raise ValueError("tau must be > 0 (the step acts at tau' = 0)")
    F1, F2, _, _ = load_vectors(lattice, 0.0)
    basis = lattice_basis(lattice)
    ones = np.ones(lattice.n_chord)
    dx = lattice.dx
    if model in ("rom", "full"):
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
        n_end = int(np.ceil(tau.max() / dx)) + 2
        Ad_inv = np.linalg.inv(basis.Ad)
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
