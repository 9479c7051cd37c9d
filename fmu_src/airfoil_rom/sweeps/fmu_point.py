"""An lco point through an FMU of the airfoil (fmpy ``FMU2Slave``), and what the FMU allows.

The FMU is the same model as the library (the pythonfmu FMU runs the library's session); this
path runs a sweep through the artefact a user ships. Each worker process keeps one instance
(:func:`airfoil_rom.fmu_runner.worker_runner`), reset between points. The largest Lyapunov
exponent comes from two nearby trajectories of the FMU (:func:`fmu_lyapunov`).

An FMU may fix parameters when it is built (a native FMU's lattice): a grid over a parameter
that the FMU does not expose as a fixed or tunable parameter is refused by
:func:`check_fmu_parameters` before any point runs.
"""

from __future__ import annotations

import math

import numpy as np

from .grid import GridError
from .quantities import QUANTITIES, TABLE, analyse_window, missing_row, window_indices

__all__ = ["check_fmu_parameters", "fmu_lyapunov", "lco_through_fmu"]


def check_fmu_parameters(fmu, axes) -> None:
    """GridError if the FMU cannot take the values of ``axes``: (parameter, label, values in the
    parameter's unit) each.

    A settable parameter has causality ``parameter``, variability ``fixed`` or ``tunable`` and
    takes the values inside its declared min/max. One the FMU lacks, declares otherwise
    (fixed when the FMU was built), or bounds more narrowly (a lattice fixed at build time with
    min = max) cannot be swept.
    """
    from fmpy import read_model_description

    md = read_model_description(str(fmu))
    have = {v.name: v for v in md.modelVariables}
    for name, label, values in axes:
        v = have.get(name)
        if v is None:
            why = f"has no parameter {name}"
        elif v.causality != "parameter" or v.variability not in ("fixed", "tunable"):
            why = f"declares {name} {v.causality}/{v.variability}: fixed when the FMU was built"
        else:
            lo = -math.inf if v.min in (None, "") else float(v.min)
            hi = math.inf if v.max in (None, "") else float(v.max)
            out = [x for x in values if not lo <= x <= hi]
            if not out:
                continue
            why = f"takes {name} in [{lo:g}, {hi:g}] only, not {out[0]:g}"
        raise GridError(
            f"{label}: the FMU {fmu} {why}; sweep it without the FMU (the library) or build one FMU per value"
        )


def fmu_lyapunov(runner, t_total: float, dt: float, pulse: float = 1e-9) -> float:
    """Largest Lyapunov exponent from two nearby FMU trajectories.

    The FMU state at the start is saved with ``fmi2GetFMUstate``; the reference and a copy
    nudged by a tiny pitch-moment pulse (one communication step of ``moment_ext``) are advanced
    alternately in the same instance (``fmi2SetFMUstate`` switching between them), and
    lambda_1 is the slope of log(separation) over the range where the separation grows from 1e3
    times its initial size to 1e-2 of the attractor size (least squares); a separation that
    never grows gives lambda_1 <= 0 from the same fit over the whole record.
    """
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
    keys = ("h", "alpha", "hdot", "alphadot")
    for _ in range(n_seg):
        runner.set_state(s_ref, t)
        ya = runner.run(t + seg, dt)
        runner.free_state(s_ref)
        s_ref = runner.get_state()
        runner.set_state(s_pert, t)
        yb = runner.run(t + seg, dt)
        runner.free_state(s_pert)
        s_pert = runner.get_state()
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
    return float(np.polyfit(times[m], logd[m], 1)[0])


def lco_through_fmu(job) -> tuple:
    """The lco row of one point run through the FMU ``job.fmu`` (see :mod:`.quantities`)."""
    from fmpy.fmi1 import FMICallException

    from ..fmu_runner import worker_runner

    st = job.settings
    params = dict(job.params)
    if job.speed_ratio is not None:
        params["speed_ratio"] = job.speed_ratio
    runner = worker_runner(job.fmu)
    try:
        runner.start(params)
    except FMICallException as exc:
        return missing_row("lco", f"the FMU refused the parameters ({exc}); its log says why", kind="")
    U, UL = runner.get_real("U", "U_L")
    n_out, i0 = window_indices(st)
    try:
        tr = runner.run(n_out * st.dt_out, st.dt_out, record_from=i0 * st.dt_out)
    except FMICallException:
        msg = "divergent motion: the FMU stopped with fmi2Error (its log says where)"
        return missing_row("lco", msg, U=U, U_L=UL, kind="divergent", diverged=True)
    alpha_s = dict(job.params).get("alpha_s", _default("alpha_s"))

    def lyapunov():
        try:
            return fmu_lyapunov(runner, st.lyapunov_tau, st.dt_out)
        except (FMICallException, RuntimeError):  # the pair diverged or was lost
            return None

    cols = analyse_window(
        tr.t,
        tr["h"],
        tr["alpha"],
        tr["hdot"],
        tr["alphadot"],
        st.window_start(),
        alpha_s,
        lyapunov if st.lyapunov_tau > 0 else None,
    )
    cols.update(U=U, U_L=UL)
    return tuple(cols[c.name] for c in QUANTITIES["lco"].columns)


def _default(name: str):
    return TABLE[name].default
