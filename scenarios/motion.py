"""One operating point through the FMU: attractor, amplitudes, Poincare section, Lyapunov, class.

Used by the bifurcation and LCO studies (Figs. 8-13). The largest Lyapunov
exponent comes from two nearby trajectories of the FMU: the FMU state at the
start of the window is saved with ``fmi2GetFMUstate``; the reference and a
copy nudged by a tiny pitch-moment pulse (one communication step of
``moment_ext``) are advanced alternately in the same instance
(``fmi2SetFMUstate`` switching between them), and lambda_1 is the slope of
log(separation) over the range where the separation grows from 1e3 times its
initial size to 1e-2 of the attractor size (fitted by least squares); a
separation that never grows gives lambda_1 <= 0 from the same fit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

import airfoil_rom as ar

from .common import FmuRunner, Trajectory, worker_runner

__all__ = ["PointTask", "PointResult", "run_point", "fmu_lyapunov", "analyse_window"]


@dataclass(frozen=True)
class PointTask:
    """One sweep point: parameters of the FMU and the run lengths."""

    U: float
    params: tuple = ()  # extra FMU parameters as (name, value) pairs
    t_end: float = 3000.0
    t_transient: float = 2000.0
    dt: float = 0.5
    dt_transient: float = 5.0  # communication step while the transient is discarded (fewer FMU calls)
    lyapunov: bool = False
    t_lyapunov: float = 1500.0
    keep_trajectory: bool = False
    label: str = ""


@dataclass
class PointResult:
    task: PointTask
    h_peaks: np.ndarray
    alpha_peaks: np.ndarray
    summary: dict
    section: np.ndarray  # (n, 2): (h, h') at upward crossings of alpha = 0
    motion: dict
    diverged: bool = False
    message: str = ""
    trajectory: Trajectory | None = field(default=None, repr=False)


def _peaks(t, x, xd):
    _, xmax, _, _ = ar.local_extrema(t, x, xd)
    return xmax


def analyse_window(tr: Trajectory, lyapunov: float | None = None) -> tuple[dict, np.ndarray, dict]:
    """Summary, Poincare section and motion class of a recorded window."""
    t, h, a, hd, ad = tr.t, tr["h"], tr["alpha"], tr["hdot"], tr["alphadot"]
    summary = ar.response_summary(t, h, a, hd, ad, transient=t[0])
    _, xs, xds = ar.poincare_section(t, a, ad, h, hd)
    motion = ar.classify_motion(t, h, a, hd, ad, lyapunov=lyapunov).to_dict()
    return summary, np.column_stack([xs, xds]), motion


def fmu_lyapunov(runner: FmuRunner, t_total: float, dt: float, pulse: float = 1e-9) -> float:
    """Largest Lyapunov exponent from two nearby FMU trajectories (see the module docstring)."""
    t0 = runner.t
    s_ref = runner.get_state()
    runner.set_inputs(moment_ext=pulse)
    runner.advance(dt)
    runner.set_inputs(moment_ext=0.0)
    s_pert = runner.get_state()
    runner.set_state(s_ref, t0)
    runner.advance(dt)
    s_ref2 = runner.get_state()
    runner.free_state(s_ref)
    s_ref = s_ref2
    t = t0 + dt
    seg = 20.0 * dt
    n_seg = max(2, int(round(t_total / seg)))
    times, logd = [], []
    scale = None
    for _ in range(n_seg):
        runner.set_state(s_ref, t)
        ya = runner.run(t + seg, dt)
        runner.free_state(s_ref)
        s_ref = runner.get_state()
        runner.set_state(s_pert, t)
        yb = runner.run(t + seg, dt)
        runner.free_state(s_pert)
        s_pert = runner.get_state()
        keys = ("h", "alpha", "hdot", "alphadot")
        if scale is None:
            scale = max(float(np.ptp(ya["alpha"])), 1e-6)
        d = np.sqrt(sum((yb[k] - ya[k]) ** 2 for k in keys))
        times.extend(ya.t[1:])
        logd.extend(np.log(np.maximum(d[1:], 1e-300)))
        t = ya.t[-1]
        if d[-1] > 1e-2 * scale:
            break
    runner.free_state(s_ref)
    runner.free_state(s_pert)
    times, logd = np.array(times), np.array(logd)
    d0 = logd[: max(1, len(logd) // 50)].mean()
    m = (logd > d0 + math.log(1e3)) & (logd < math.log(1e-2 * scale))
    if m.sum() < 10:  # never grew by 1e3: fit the whole record (periodic: slope ~ 0)
        m = np.ones_like(logd, dtype=bool)
    slope = np.polyfit(times[m], logd[m], 1)[0]
    return float(slope)


def run_point(task: PointTask, runner: FmuRunner | None = None) -> PointResult:
    """Run one point from the FMU's initial conditions to the attractor and analyse it."""
    from fmpy.fmi1 import FMICallException

    runner = worker_runner() if runner is None else runner
    params = {"U": task.U, **dict(task.params)}
    runner.start(params)
    try:
        n_tr = max(1, int(round(task.t_transient / task.dt_transient)))
        runner.run(task.t_transient, task.t_transient / n_tr, record_from=math.inf)
        tr = runner.run(task.t_end, task.dt)
    except FMICallException as exc:  # a divergent point (fmi2Error at the bound) is a result
        return PointResult(
            task,
            np.array([]),
            np.array([]),
            {},
            np.zeros((0, 2)),
            {"kind": "divergent"},
            diverged=True,
            message=str(exc),
        )
    lam, msg = None, ""
    if task.lyapunov:
        try:
            lam = fmu_lyapunov(runner, task.t_lyapunov, task.dt)
        except (FMICallException, RuntimeError) as exc:  # the pair diverged or was lost
            msg = str(exc)
    summary, section, motion = analyse_window(tr, lyapunov=lam)
    return PointResult(
        task,
        _peaks(tr.t, tr["h"], tr["hdot"]),
        _peaks(tr.t, tr["alpha"], tr["alphadot"]),
        summary,
        section,
        motion,
        message=msg,
        trajectory=tr if task.keep_trajectory else None,
    )
