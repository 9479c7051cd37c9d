"""The one simulation driver over :class:`~airfoil_rom.integrator.PiecewiseIntegrator`, its result,
and the :func:`scipy.integrate.solve_ivp` reference it is validated against.

:func:`simulate` integrates on a uniform output grid, the inputs held over each output interval
(zero-order hold) or, with ``hold="linear"``, interpolated linearly between their samples at the
interval's ends (the kernel's inputs with slopes); the gust is uniform or, with ``convected=True``,
the leading-edge gust of the convected (frozen) gust, carried to each collocation point by the
kernel's delay line. The outputs - state, derivative and loads - come from the compiled kernel
(:mod:`airfoil_rom.kernel_binding`); with the inputs held a whole run is one kernel call.
:func:`simulate_chunks` yields the same history in consecutive pieces (bounded memory, for a CSV
stream). :func:`simulate_solve_ivp` is an independent integration (DOP853, restarted at every
crossing of alpha = +-alpha_s) used by the tests and the benchmark.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from .aeroelastic import AeroelasticSystem
from .integrator import DEFAULT_STEP, PiecewiseIntegrator
from .parameters import check_range

__all__ = [
    "SimulationResult",
    "simulate",
    "simulate_chunks",
    "simulate_solve_ivp",
    "output_grid",
    "T_END_MAX",
]

#: the longest run a driver accepts (tau): 1e9 steps of the default output interval are already
#: far beyond any study; beyond it t/dt_out loses the digits of the output grid
T_END_MAX = 1e9


@dataclass
class SimulationResult:
    """Time history on a uniform output grid.

    Attributes
    ----------
    t : (n_t,) times tau.
    y : (n_t, n) states.
    ydot : (n_t, n) state derivatives.
    system : the system integrated.
    n_events : number of switching events located.
    inputs : (n_t, 3) force_ext, moment_ext, gust acting over the interval ending at t_i (at its
        start with ``hold="linear"``); (n_t, 4) with a fourth column flap_cmd when the system has
        a flap. With ``convected=True`` the gust column is the leading-edge gust.
    gust_points : (n_t, M) the gust at each collocation point at t_i (convected gust), else None.
    lmh : (n_t, 3) the loads [l, m, m_h] of Eq. (30) and the hinge moment at t_i, from the kernel
        (:meth:`PiecewiseIntegrator.loads`, the FMU's outputs); None for the solve_ivp reference.
    """

    t: np.ndarray
    y: np.ndarray
    ydot: np.ndarray
    system: AeroelasticSystem
    n_events: int
    inputs: np.ndarray | None = None
    gust_points: np.ndarray | None = None
    lmh: np.ndarray | None = None

    @property
    def h(self) -> np.ndarray:
        return self.y[:, self.system.i_h]

    @property
    def alpha(self) -> np.ndarray:
        return self.y[:, self.system.i_alpha]

    @property
    def hdot(self) -> np.ndarray:
        return self.y[:, self.system.i_hdot]

    @property
    def alphadot(self) -> np.ndarray:
        return self.y[:, self.system.i_alphadot]

    @property
    def beta(self) -> np.ndarray:
        """Flap angle [rad], TE down (zeros without a flap)."""
        if self.system.flap is None:
            return np.zeros(len(self.t))
        return self.y[:, self.system.i_beta]

    def loads(self) -> dict[str, np.ndarray]:
        if self.lmh is not None:
            return self.system.load_dict(*self.lmh.T)
        gust = 0.0 if self.inputs is None else self.inputs[:, 2]
        return self.system.load_dict(*np.moveaxis(self._lmh_from_states(gust), -1, 0))

    def _lmh_from_states(self, gust):
        Ly, Lyd, Lg = self.system.load_rows
        return self.y @ Ly + self.ydot @ Lyd + np.multiply.outer(np.asarray(gust, dtype=float), Lg)


def output_grid(t_end: float, dt_out: float) -> int:
    """The number of output intervals of a run to t_end every dt_out (ValueError naming a bad one)."""
    t_end = check_range("t_end", t_end, 0.0, T_END_MAX, lo_open=True)
    dt_out = check_range("dt_out", dt_out, 0.0, t_end, lo_open=True)
    return int(round(t_end / dt_out))


def simulate(
    system: AeroelasticSystem,
    y0,
    t_end: float,
    dt_out: float = 0.05,
    h_max: float = DEFAULT_STEP,
    force_ext: float = 0.0,
    moment_ext: float = 0.0,
    gust: float | Callable[[float], float] = 0.0,
    inputs=None,
    flap_cmd: float = 0.0,
    convected: bool = False,
    hold: str = "zero",
) -> SimulationResult:
    """Integrate from tau = 0 to t_end with outputs every dt_out (t_end a multiple of dt_out).

    ``y0`` is the state at tau = 0 before any input acts. The inputs - constants ``force_ext``,
    ``moment_ext``, ``gust`` (or ``gust(tau)``), ``flap_cmd`` (with a flap), or
    ``inputs(tau) -> (force, moment, gust)`` (``(force, moment, gust, flap_cmd)`` with a flap) -
    are sampled at the start of each output interval and held over it (``hold="zero"``; a
    non-zero constant is a step at tau = 0), or with ``hold="linear"`` sampled at both ends and
    interpolated linearly (the kernel's input slopes), or with ``hold="causal"`` as the FMU treats
    a host that gives no input derivatives: held, but the uniform gust by a causal first-order
    hold, linear over each interval from the previous sample to this one (docs/gust.md 4.3). The
    result's ``inputs`` row i is the sample that acted over the interval ending at t_i (row 0:
    zeros). ``convected=True`` (a system built with ``gust_convected=True``) gives the gust at the
    leading edge, convected over the chord (each change crossing each element as a ramp one element
    long); the loads carry the gust's rate (docs/gust.md), the convected points' as the central
    difference over each interval where it is known.
    """
    pieces = list(_pieces(system, y0, t_end, dt_out, h_max, (force_ext, moment_ext, gust, flap_cmd),
                          inputs, convected, hold, None))  # fmt: skip
    return _join(system, pieces)


def simulate_chunks(
    system: AeroelasticSystem,
    y0,
    t_end: float,
    dt_out: float = 0.05,
    h_max: float = DEFAULT_STEP,
    force_ext: float = 0.0,
    moment_ext: float = 0.0,
    gust: float | Callable[[float], float] = 0.0,
    inputs=None,
    flap_cmd: float = 0.0,
    convected: bool = False,
    hold: str = "zero",
    chunk: int = 10000,
) -> Iterator[SimulationResult]:
    """:func:`simulate` in consecutive pieces of at most ``chunk`` rows (the first holds tau = 0):
    the same rows, bit for bit, in bounded memory."""
    chunk = int(check_range("chunk", chunk, 1, None))
    for piece in _pieces(system, y0, t_end, dt_out, h_max, (force_ext, moment_ext, gust, flap_cmd),
                         inputs, convected, hold, chunk):  # fmt: skip
        yield _join(system, [piece])


def _join(system, pieces) -> SimulationResult:
    cat = [np.concatenate([p[j] for p in pieces]) if pieces[0][j] is not None else None for j in range(6)]
    t, Y, Yd, L, U_in, G = cat
    return SimulationResult(t=t, y=Y, ydot=Yd, system=system, n_events=pieces[-1][6], inputs=U_in,
                            gust_points=G, lmh=L)  # fmt: skip


def _input_sampler(system, const, inputs, convected):
    """u(tau) -> (force, moment, gust, flap_cmd), and whether it is constant."""
    force, moment, gust, flap_cmd = const
    if system.flap is None and flap_cmd != 0.0:
        system.input_vector(flap_cmd=flap_cmd)  # ValueError naming flap_cmd
    if convected and not system.gust_convected:
        raise ValueError("convected=True needs a system built with gust_convected=True")
    if inputs is not None:

        def sample(t):
            u = tuple(inputs(t))
            return u if len(u) == 4 else (*u, 0.0)

        return sample, False
    if callable(gust):
        return (lambda t: (force, moment, float(gust(t)), flap_cmd)), False
    return (lambda t: (force, moment, float(gust), flap_cmd)), True


def _pieces(system, y0, t_end, dt_out, h_max, const, inputs, convected, hold, chunk):
    """(t, Y, Ydot, L, inputs, gust points, n_events) pieces of a run (see :func:`simulate`)."""
    if hold not in ("zero", "linear", "causal"):
        raise ValueError(f"hold must be 'zero', 'linear' or 'causal', got {hold!r}")
    n_out = output_grid(t_end, dt_out)
    integ = PiecewiseIntegrator(system, y0, h_max=h_max)
    sample, constant = _input_sampler(system, const, inputs, convected)
    n_in = 3 if system.flap is None else 4
    chunk = n_out + 1 if chunk is None else chunk
    i = 0
    while i <= n_out:
        rows = np.arange(i, min(n_out + 1, i + chunk))
        if constant:
            U = np.tile(np.array(sample(0.0), dtype=float), (rows.size, 1))
            U[rows == 0] = 0.0
        else:
            U = np.array([sample((r - 1) * dt_out) if r > 0 else (0.0,) * 4 for r in rows], dtype=float)
        Y, Yd, L = np.empty((rows.size, system.n)), np.empty((rows.size, system.n)), np.empty((rows.size, 3))
        G = np.empty((rows.size, system.x_colloc.size)) if convected else None
        first = 0
        if i == 0:
            Y[0], Yd[0], L[0] = integ.y, integ.derivative(), integ.loads()
            if G is not None:
                G[0] = integ.gust_points
            first = 1
        _advance_rows(integ, U[first:], dt_out, sample, rows[first:], convected, hold, constant,
                      (Y[first:], Yd[first:], L[first:], None if G is None else G[first:]))  # fmt: skip
        yield dt_out * rows, Y, Yd, L, U[:, :n_in], G, integ.n_events
        i = rows[-1] + 1


def _advance_rows(integ, U, dt, sample, rows, convected, hold, constant, out):
    """Fill out = (Y, Ydot, L, G) for the rows with the inputs U (rows of u over each interval)."""
    Y, Yd, L, G = out
    if not len(rows):
        return
    if hold == "zero" and not convected:
        uniform = U.copy()
        if constant:  # one kernel call for the whole piece
            integ.set_inputs(*uniform[0])
            Y[:], Yd[:], L[:] = integ.simulate_rows(len(rows), dt)
        else:
            Y[:], Yd[:], L[:] = integ.simulate_rows(len(rows), dt, uniform)
        return
    for j in range(len(rows)):
        f, m, g, b = U[j]
        if convected:
            integ.set_inputs(f, m, 0.0, b)
            integ.set_leading_edge_gust(g, 0.0 if hold != "linear" else (sample(rows[j] * dt)[2] - g) / dt)
        elif hold == "causal":  # the FMU's set of each input without a derivative (CoSimSession.set_input)
            integ.set_input_values({0: f, 1: m, 3: b})
            integ.hold_gust(g)
        else:
            integ.set_inputs(f, m, g, b)
        if hold == "linear":
            nxt = np.array(sample(rows[j] * dt), dtype=float)
            rate = (nxt - U[j]) / dt
            integ.set_input_rates(rate[0], rate[1], 0.0 if convected else rate[2], rate[3])
        Y[j : j + 1], Yd[j : j + 1], L[j : j + 1] = integ.simulate_rows(1, dt)
        if G is not None:
            G[j] = integ.gust_points


def _result(system, t, Y, U_in, n_events) -> SimulationResult:
    from .structure import pitch_moment

    f = pitch_moment(Y[:, system.i_alpha], system.stiffness)
    Yd = Y @ system.A0.T + np.outer(f, system.e)
    if system.flap is None:
        Yd += U_in[:, :2] @ system.B_in.T + np.outer(U_in[:, 2], system.B_g)
    else:
        Yd += U_in[:, [0, 1, 3]] @ system.B_in.T + np.outer(U_in[:, 2], system.B_g)
    return SimulationResult(t=t, y=Y, ydot=Yd, system=system, n_events=n_events, inputs=U_in)


def simulate_solve_ivp(
    system: AeroelasticSystem,
    y0,
    t_end: float,
    dt_out: float = 0.05,
    rtol: float = 1e-9,
    atol: float = 1e-11,
    method: str = "DOP853",
    force_ext: float = 0.0,
    moment_ext: float = 0.0,
) -> SimulationResult:
    """Reference integration with :func:`scipy.integrate.solve_ivp` and event location.

    The integration is restarted at every crossing of alpha = +-alpha_s (a
    terminal event), so that no step straddles the slope discontinuity of the
    pitch moment. Used to validate :func:`simulate` and as the benchmark baseline.
    """
    from scipy.integrate import solve_ivp

    from .structure import pitch_moment

    n_out = output_grid(t_end, dt_out)
    t_grid = dt_out * np.arange(n_out + 1)
    A0, e, Bu = system.A0, system.e, system.B_in @ system.input_vector(force_ext, moment_ext)
    stiffness = system.stiffness
    ia = system.i_alpha

    def rhs(t, y):
        return A0 @ y + e * float(pitch_moment(y[ia], stiffness)) + Bu

    events = []
    if stiffness.alpha_s > 0:
        for b in (stiffness.alpha_s, -stiffness.alpha_s):

            def ev(t, y, b=b):
                return y[ia] - b

            ev.terminal = True
            events.append(ev)
    Y = np.empty((n_out + 1, system.n))
    Y[0] = y0
    t, y = 0.0, np.asarray(y0, dtype=float)
    filled = 1
    n_events = 0
    while t < t_end * (1 - 1e-15):
        # events that start at the boundary are skipped by nudging the start past them
        sol = solve_ivp(
            rhs, (t, t_end), y, method=method, rtol=rtol, atol=atol, dense_output=True, events=events or None
        )
        t_stop = sol.t[-1]
        while filled <= n_out and t_grid[filled] <= t_stop:
            Y[filled] = sol.sol(t_grid[filled])
            filled += 1
        if sol.status == 1:
            n_events += 1
            # step just past the event so the restarted run does not stop on it again
            t_new = t_stop
            y = sol.y[:, -1]
            nudge = 1e-12
            y = sol.sol(min(t_new + nudge, t_end)) if t_new + nudge < t_end else y
            t = min(t_new + nudge, t_end)
            while filled <= n_out and t_grid[filled] <= t:
                Y[filled] = sol.sol(t_grid[filled]) if t_grid[filled] <= t_stop else y
                filled += 1
        else:
            t = t_end
    U_in = np.zeros((n_out + 1, 3 if system.flap is None else 4))
    U_in[1:, :3] = (force_ext, moment_ext, 0.0)
    return _result(system, t_grid, Y, U_in, n_events)
