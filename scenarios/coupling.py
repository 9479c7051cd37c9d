"""Coupling: the airfoil FMU in closed loop with the PitchController FMU, with fmpy and libcosim as masters.

Masters
-------
* fmpy, Gauss-Seidel (the default): both FMUs through ``FMU2Slave``, fixed
  communication step dt. At each communication point t_k the airfoil's
  outputs (h, alpha, hdot, alphadot) are written to the controller, its fresh
  output ``moment_ext`` is read and written to the airfoil, and both are
  stepped from t_k to t_k + dt: the moment held over the step is computed from
  the state at t_k - the sampled-data loop x_{k+1} = (Phi - Gamma K) x_k of
  :mod:`airfoil_rom.control`.
* fmpy, Jacobi: all outputs are read first, then all inputs written, so the
  moment applied over [t_k, t_k + dt] was computed from the state at t_{k-1}
  (at k = 0 from t_0): one step more delay. This is what libcosim's fixed-step
  algorithm does (its initial transfer makes the first command consistent).
* libcosim (libcosimpy): the same two FMUs with the connections
  airfoil.{h, alpha, hdot, alphadot} -> controller, controller.moment_ext ->
  airfoil.moment_ext, its fixed-step algorithm (run in a subprocess: libcosim
  loads the FMUs into its own process state). It is compared with the fmpy
  Jacobi loop (equal to rounding) and with the Gauss-Seidel loop.

Shown
-----
(a) above the open-loop U_L the closed loop is stable; the closed-loop flutter
    speed from the co-simulation (growth rates of the linear response at speeds
    around it, interpolated to zero) against the library's closed-loop root
    locus, continuous and for the sampled loop of step dt;
(b) the LCO amplitude at U/U_L = 0.5 with and without the controller;
(c) a gust step through the airfoil FMU against the linear state-space export.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np

import airfoil_rom as ar
from airfoil_rom.control import PDGains, closed_loop_flutter_speed, sampled_closed_loop_flutter_speed
from airfoil_rom.fmu_runner import FmuInstance, FmuRunner
from airfoil_rom.statespace import linear_state_space

from .common import ROOT, airfoil_runner, ensure_fmu, out_dir, plt, read_csv, write_csv, write_json
from .report import check, verdict

CONTROLLER = ROOT / "dist" / "PitchController.fmu"
MEASURED = ("h", "alpha", "hdot", "alphadot")


def ensure_controller(path=None) -> Path:
    import os

    p = Path(path or os.environ.get("AIRFOIL_CONTROLLER_FMU", CONTROLLER))
    if not p.exists():
        sys.path.insert(0, str(ROOT))
        import build_fmu

        build_fmu.build_controller(p.parent, verbose=False)
    return p


#: the controller's gain parameters set at initialisation
GAIN_NAMES = ("k_h", "k_alpha", "k_hdot", "k_alphadot", "limit")


class ControllerRunner(FmuInstance):
    """The PitchController FMU through fmpy's FMU2Slave (:class:`airfoil_rom.fmu_runner.FmuInstance`)."""

    gain_names = GAIN_NAMES
    command_names = ("moment_ext",)

    def __init__(self, path=None, instance_name="controller"):
        super().__init__(ensure_controller(path), instance_name)

    def start(self, gains: PDGains):
        super().start({n: float(getattr(gains, n)) for n in self.gain_names})
        self._in = [self.vr(n) for n in MEASURED]
        self._out = [self.vr(n) for n in self.command_names]

    def command(self, measured):
        """The controller's output for the measured (h, alpha, hdot, alphadot)."""
        self.fmu.setReal(self._in, list(measured))
        out = self.fmu.getReal(self._out)
        return out[0] if len(out) == 1 else out

    def step(self, t, dt):
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=dt)


def cosim_fmpy(
    plant: FmuRunner,
    ctrl: ControllerRunner | None,
    params: dict,
    gains: PDGains,
    t_end: float,
    dt: float,
    scheme: str = "gauss-seidel",
) -> dict:
    """The fmpy master loop; returns time histories.

    ``scheme="gauss-seidel"``: at t_k the plant's outputs go to the controller
    first and its fresh command is applied over [t_k, t_k + dt] (see the module
    docstring). ``scheme="jacobi"``: all outputs are read first and then all
    inputs written, so the command applied over [t_k, t_k + dt] is the one the
    controller computed from the plant's outputs at t_{k-1}
    (at k = 0 from those at t_0, as libcosim's initial transfer does): the
    algorithm of libcosim's fixed-step master, one step of extra delay.
    """
    if scheme not in ("gauss-seidel", "jacobi"):
        raise ValueError(f"scheme must be 'gauss-seidel' or 'jacobi', got {scheme!r}")
    plant.start(params)
    if ctrl is not None:
        ctrl.start(gains)
    vr_meas = [plant.vr(n) for n in MEASURED]
    vr_m = [plant.vr("moment_ext")]
    from fmpy.fmi1 import FMICallException

    n = int(round(t_end / dt))
    out = np.empty((n + 1, 5))
    diverged = False
    m_prev = None
    for k in range(n + 1):
        meas = plant.fmu.getReal(vr_meas)
        if ctrl is None:
            m = 0.0
        elif scheme == "gauss-seidel":
            m = ctrl.command(meas)
        else:
            fresh = ctrl.command(meas)
            m, m_prev = (fresh if m_prev is None else m_prev), fresh
        out[k, :4], out[k, 4] = meas, m
        if k == n:
            break
        plant.fmu.setReal(vr_m, [m])
        t = k * dt
        try:
            plant.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
        except FMICallException:  # the plant reached its divergence bound: keep the record so far
            diverged = True
            out = out[: k + 1]
            break
        if ctrl is not None:
            ctrl.step(t, dt)
    rec = {name: out[:, j] for j, name in enumerate((*MEASURED, "moment_ext"))}
    return {"t": dt * np.arange(out.shape[0]), "diverged": diverged, **rec}


LIBCOSIM_SCRIPT = textwrap.dedent("""
    import json, sys
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    a = json.loads(sys.argv[1])
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(int(round(a["dt"] * 1e9)))
    p = ex.add_local_slave(CosimLocalSlave(fmu_path=a["plant"], instance_name="airfoil"))
    c = ex.add_local_slave(CosimLocalSlave(fmu_path=a["controller"], instance_name="controller"))
    rp = {v.name.decode(): v.reference for v in ex.slave_variables(p)}
    rc = {v.name.decode(): v.reference for v in ex.slave_variables(c)}
    for k, v in a["plant_params"].items():
        ex.real_initial_value(p, rp[k], float(v))
    for k, v in a["gains"].items():
        ex.real_initial_value(c, rc[k], float(v))
    for name in ("h", "alpha", "hdot", "alphadot"):
        ex.connect_real_variables(p, rp[name], c, rc[name])
    ex.connect_real_variables(c, rc["moment_ext"], p, rp["moment_ext"])
    obs = CosimObserver.create_time_series()
    ex.add_observer(obs)
    for name in ("alpha", "h"):
        obs.start_time_series(p, rp[name], CosimVariableType.REAL)
    assert ex.step(a["n"])
    out = {}
    for name in ("alpha", "h"):
        _, steps, values = obs.time_series_real_samples(p, rp[name], from_step=0, sample_count=a["n"] + 1)
        out[name] = [list(steps), list(values)]
    print("RESULT" + json.dumps(out))
""")


def cosim_libcosim(plant_path, ctrl_path, params: dict, gains: PDGains, t_end: float, dt: float) -> dict:
    """The same loop with libcosim as master (libcosimpy, in a subprocess)."""
    arg = {
        "plant": str(plant_path),
        "controller": str(ctrl_path),
        "dt": dt,
        "n": int(round(t_end / dt)),
        "plant_params": params,
        "gains": {n: getattr(gains, n) for n in GAIN_NAMES},
    }
    proc = subprocess.run(
        [sys.executable, "-c", LIBCOSIM_SCRIPT, json.dumps(arg)], capture_output=True, text=True, timeout=600
    )
    if proc.returncode != 0:
        raise RuntimeError(f"libcosim run failed: {proc.stderr[-2000:]}")
    line = next(x for x in proc.stdout.splitlines() if x.startswith("RESULT"))
    res = json.loads(line[len("RESULT") :])
    steps = np.array(res["alpha"][0], dtype=int)
    return {"step": steps, "alpha": np.array(res["alpha"][1]), "h": np.array(res["h"][1])}


def growth_rate(t, x) -> float:
    """Exponential growth rate of an oscillation from a least-squares fit of log|peaks|."""
    xd = np.gradient(x, t)
    tm, xm, tn, xn = ar.local_extrema(t, x, xd)
    tt = np.concatenate([tm, tn])
    aa = np.abs(np.concatenate([xm, xn]))
    keep = (tt > t[-1] * 0.2) & (aa > 0)
    if keep.sum() < 4:
        raise RuntimeError("too few peaks to fit a growth rate")
    return float(np.polyfit(tt[keep], np.log(aa[keep]), 1)[0])


MODES = {
    "tiny": {"t_lin": 300.0, "t_lco": 800.0, "n_speeds": 3, "secant_steps": 1},
    "quick": {"t_lin": 600.0, "t_lco": 2000.0, "n_speeds": 4, "secant_steps": 2},
    "full": {"t_lin": 1500.0, "t_lco": 4000.0, "n_speeds": 6, "secant_steps": 2},
}


def _zero_crossing(speeds, rates) -> float:
    """Linear interpolation of the growth rate to zero between the closest speeds on either side."""
    pts = sorted(zip(speeds, rates, strict=True))
    below = [p for p in pts if p[1] < 0]
    above = [p for p in pts if p[1] >= 0]
    if not below or not above:
        raise RuntimeError(
            f"the growth rates {[p[1] for p in pts]} do not change sign over {[p[0] for p in pts]}"
        )
    (u0, r0), (u1, r1) = max(below), min(above)
    return float(u0 - r0 * (u1 - u0) / (r1 - r0))


def _flutter_suppression(plant, ctrl, gains, cfg, dt, UL, UF_samp, lin, out) -> dict:
    """(a): open and closed loop at 1.1 U_L, and the closed-loop flutter speed from co-simulations."""
    U_a = 1.1 * UL
    ol = cosim_fmpy(plant, None, {"U": U_a, **lin}, gains, cfg["t_lin"], dt)
    cl = cosim_fmpy(plant, ctrl, {"U": U_a, **lin}, gains, cfg["t_lin"], dt)
    res = {
        "at_1.1_U_L": {
            "open_loop_growth_rate": growth_rate(ol["t"], ol["alpha"]),
            "closed_loop_growth_rate": growth_rate(cl["t"], cl["alpha"]),
            "open_loop_diverged": ol["diverged"],
            "closed_loop_diverged": cl["diverged"],
        }
    }
    speeds = list(UF_samp * np.linspace(0.97, 1.03, cfg["n_speeds"]))
    rates = []
    for U in speeds:
        r = cosim_fmpy(plant, ctrl, {"U": U, **lin}, gains, cfg["t_lin"], dt)
        rates.append(growth_rate(r["t"], r["alpha"]))
    # the zero of the growth rate: linear interpolation between speeds 2 % apart is off by
    # ~1e-4 (the rate's curvature), so the bracket is refined by secant steps, each one more
    # co-simulation at the interpolated speed
    UF_cosim = _zero_crossing(speeds, rates)
    for _ in range(cfg["secant_steps"]):
        r = cosim_fmpy(plant, ctrl, {"U": UF_cosim, **lin}, gains, cfg["t_lin"], dt)
        speeds.append(UF_cosim)
        rates.append(growth_rate(r["t"], r["alpha"]))
        UF_cosim = _zero_crossing(speeds, rates)
    order = np.argsort(speeds)
    write_csv(
        out / "closed_loop_growth.csv", {"U": np.array(speeds)[order], "growth_rate": np.array(rates)[order]}
    )
    res["U_F_closed_loop_cosim"] = UF_cosim
    return res


def _lco(plant, ctrl, gains, cfg, dt, UL, out) -> dict:
    """(b): the LCO at U/U_L = 0.5 (alpha_s = 0.5 deg, eta_k = 3) without and with the controller."""
    lco, last = {}, {}
    for name, c in (("open_loop", None), ("closed_loop", ctrl)):
        r = cosim_fmpy(plant, c, {"U": 0.5 * UL}, gains, cfg["t_lco"], dt)
        m = r["t"] >= cfg["t_lco"] / 2
        lco[name] = {
            "alpha_amplitude_deg": float(np.degrees(np.ptp(r["alpha"][m])) / 2),
            "h_amplitude": float(np.ptp(r["h"][m]) / 2),
        }
        last[name] = r
    m = last["open_loop"]["t"] >= last["open_loop"]["t"][-1] - 200
    write_csv(
        out / "lco_0.5.csv",
        {"tau": last["open_loop"]["t"][m], **{f"alpha_{k}": v["alpha"][m] for k, v in last.items()}},
    )
    lco["reduction"] = 1 - lco["closed_loop"]["alpha_amplitude_deg"] / lco["open_loop"]["alpha_amplitude_deg"]
    return lco


def _gust_step(plant, UL, lin, out) -> dict:
    """(c): a gust step through the airfoil FMU against the linear state-space export (open loop)."""
    U_c = 0.5 * UL
    ss = linear_state_space(U_c)
    g = 0.01
    # from rest, the gust set in initialization mode: a step at tau = 0 (set during the run without a
    # derivative, the uniform gust would follow the FMU's first-order hold over the next step instead)
    plant.start({"U": U_c, **lin, "alpha0": 0.0, "gust": g})
    tr = plant.run(60.0, 0.5)
    # every sample, tau = 0 included: with the input set, the FMU's outputs at tau = 0 are
    # those of the state just after the step (y = x + T_g g, the export's t = 0+)
    ref = ss.step_response(tr.t, 2, g)
    t_fine = np.linspace(0.0, 60.0, 1201)
    write_csv(out / "gust_step_fmu.csv", {"tau": tr.t, "lift": tr["lift"]})
    write_csv(out / "gust_step_statespace.csv", {"tau": t_fine, "lift": ss.step_response(t_fine, 2, g)[:, 2]})
    return {
        "alpha_rel_error": float(np.abs(tr["alpha"] - ref[:, 1]).max() / np.abs(ref[:, 1]).max()),
        "lift_rel_error": float(np.abs(tr["lift"] - ref[:, 2]).max() / np.abs(ref[:, 2]).max()),
        "samples": int(len(tr.t)),
        "lift_at_tau_0_fmu": float(tr["lift"][0]),
        "lift_at_tau_0_statespace": float(ref[0, 2]),
        "gust": g,
    }


def run(
    out="out/coupling",
    mode: str = "quick",
    dt: float = 0.05,
    gains: PDGains | None = None,
    libcosim: bool = True,
) -> dict:
    cfg = MODES[mode]
    out = out_dir(out)
    gains = gains or PDGains()
    UL = ar.flutter_speed().speed
    UF_cont = closed_loop_flutter_speed(gains)
    UF_samp = sampled_closed_loop_flutter_speed(gains, dt)
    plant_path, ctrl_path = ensure_fmu(), ensure_controller()
    plant = airfoil_runner(plant_path, instance_name="plant")
    ctrl = ControllerRunner(ctrl_path)
    # linear runs start from a small pitch so that growing ones stay far from the FMU's bound
    lin = {"alpha_s": 0.0, "eta_k": 0.0, "alpha0": 1e-3}
    result = {
        "U_L_open_loop": UL,
        "gains": gains.__dict__,
        "dt": dt,
        "U_F_closed_loop_root_locus": UF_cont,
        "U_F_closed_loop_sampled_dt": UF_samp,
    }
    try:
        result.update(_flutter_suppression(plant, ctrl, gains, cfg, dt, UL, UF_samp, lin, out))
        result["cosim_vs_sampled_root_locus"] = result["U_F_closed_loop_cosim"] / UF_samp - 1
        result["cosim_vs_continuous_root_locus"] = result["U_F_closed_loop_cosim"] / UF_cont - 1
        result["lco_0.5"] = _lco(plant, ctrl, gains, cfg, dt, UL, out)
        if libcosim:  # libcosim as the second master
            lc = cosim_libcosim(plant_path, ctrl_path, {"U": 0.5 * UL}, gains, 200.0, dt)
            for scheme in ("jacobi", "gauss-seidel"):
                ref = cosim_fmpy(plant, ctrl, {"U": 0.5 * UL}, gains, 200.0, dt, scheme=scheme)
                got = ref["alpha"][lc["step"]]
                result[f"libcosim_vs_fmpy_{scheme}_max_alpha_difference_deg"] = float(
                    np.degrees(np.abs(lc["alpha"] - got).max())
                )
        result["gust_step_fmu_vs_statespace"] = _gust_step(plant, UL, lin, out)
    finally:
        plant.close()
        ctrl.close()
    write_json(out / "coupling.json", result)
    return result


def plot(result: dict, out="out/coupling") -> list[str]:
    """(a) growth rates around the closed-loop flutter speed, (b) the LCO, (c) the gust step."""
    out = Path(out)
    gr = read_csv(out / "closed_loop_growth.csv")
    fig, ax = plt.subplots(1, 3, figsize=(14, 4))
    ax[0].plot(gr["U"], gr["growth_rate"], "o-")
    ax[0].axhline(0, color="k", lw=0.5)
    for key, lab, st in (
        ("U_F_closed_loop_root_locus", "root locus", "--"),
        ("U_F_closed_loop_sampled_dt", f"sampled dt={result['dt']}", ":"),
        ("U_F_closed_loop_cosim", "co-simulation", "-"),
    ):
        ax[0].axvline(result[key], ls=st, color="r", lw=0.8, label=f"{lab} {result[key]:.4f}")
    ax[0].set(
        xlabel="U = U_inf / (b omega_alpha) [-]",
        ylabel="growth rate of alpha [1/tau]",
        title="(a) closed-loop flutter (linear)",
    )
    ax[0].legend(fontsize=7)
    lco = read_csv(out / "lco_0.5.csv")
    for name in ("open_loop", "closed_loop"):
        ax[1].plot(lco["tau"], np.degrees(lco[f"alpha_{name}"]), "-", lw=0.8, label=name.replace("_", " "))
    ax[1].set(
        xlabel="tau = omega_alpha t [-]",
        ylabel="alpha [deg]",
        title="(b) LCO at U/U_L = 0.5 (alpha_s = 0.5 deg, eta_k = 3)",
    )
    ax[1].legend(fontsize=8)
    fine, fmu = read_csv(out / "gust_step_statespace.csv"), read_csv(out / "gust_step_fmu.csv")
    ax[2].plot(fine["tau"], fine["lift"], "-", label="state-space export (from tau = 0+)")
    ax[2].plot(fmu["tau"], fmu["lift"], "o", ms=3, mfc="none", label="FMU, gust step (every sample)")
    ax[2].set(
        xlabel="tau = omega_alpha t [-]",
        ylabel="c_l [-]",
        title=f"(c) gust step g = {result['gust_step_fmu_vs_statespace']['gust']} at U/U_L = 0.5 (linear)",
    )
    ax[2].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "coupling.png", dpi=120)
    plt.close(fig)
    return ["coupling.png"]


def report_lines(c: dict) -> list[str]:
    """The coupling section of the report: the library's closed-loop references against the co-simulations."""
    g = c["gust_step_fmu_vs_statespace"]
    a11 = c["at_1.1_U_L"]
    lco = c["lco_0.5"]
    jac = c.get("libcosim_vs_fmpy_jacobi_max_alpha_difference_deg", float("nan"))
    gs = c.get("libcosim_vs_fmpy_gauss-seidel_max_alpha_difference_deg", float("nan"))
    return [
        "## Coupling: airfoil FMU + PitchController FMU (fmpy and libcosim masters)",
        "",
        f"Beyond the paper (its conclusion names control as the use of a continuous-time ROM). PD pitch "
        f"feedback, gains {c['gains']}, communication step {c['dt']}. References: the library's closed-loop "
        "root locus (continuous and sampled with the step dt) and the linear state-space export.",
        "",
        "| quantity | value | verdict |",
        "|---|---|---|",
        f"| open-loop U_L | {c['U_L_open_loop']:.6f} | reference (library) |",
        f"| closed-loop U_F, continuous root locus (library) | {c['U_F_closed_loop_root_locus']:.6f} | reference (library) |",
        f"| closed-loop U_F, sampled loop of step dt (library) | {c['U_F_closed_loop_sampled_dt']:.6f} | reference (library) |",
        f"| closed-loop U_F from the fmpy co-simulation | {c['U_F_closed_loop_cosim']:.6f} "
        f"({100 * c['cosim_vs_sampled_root_locus']:+.2e} % vs sampled, "
        f"{100 * c['cosim_vs_continuous_root_locus']:+.3f} % vs continuous) | "
        + check(
            abs(c["cosim_vs_sampled_root_locus"]) < 1e-4,
            "equal to the sampled loop's root locus within 1e-4; the difference to the continuous loop is the "
            "O(dt) sampling delay",
            "differs from the sampled loop's root locus by more than 1e-4",
        )
        + " |",
        f"| growth rate at 1.1 U_L, open / closed loop | {a11['open_loop_growth_rate']:+.4f} / "
        f"{a11['closed_loop_growth_rate']:+.4f} | "
        + check(
            a11["open_loop_growth_rate"] > 0 > a11["closed_loop_growth_rate"],
            "unstable open loop, stable closed loop",
            "the controller does not stabilise",
        )
        + " |",
        f"| LCO pitch amplitude at U/U_L = 0.5, open / closed loop [deg] | "
        f"{lco['open_loop']['alpha_amplitude_deg']:.4f} / {lco['closed_loop']['alpha_amplitude_deg']:.2e} | "
        + check(
            lco["reduction"] > 0.5, f"reduced by {100 * lco['reduction']:.3f} %", "reduced by less than half"
        )
        + " |",
        f"| libcosim vs fmpy Jacobi loop, max alpha difference [deg] | {jac:.2e} | "
        + check(jac < 1e-8, "the same loop to rounding", "the two masters differ")
        + " |",
        f"| libcosim vs fmpy Gauss-Seidel loop (one step less delay) [deg] | {gs:.3f} | "
        + verdict(
            "reproduced", "a difference expected from the Jacobi scheme's extra step of delay, not an error"
        )
        + " |",
        f"| gust step, FMU vs state-space export, all {g.get('samples', '-')} samples from tau = 0: alpha / lift "
        f"relative error | {g['alpha_rel_error']:.1e} / {g['lift_rel_error']:.1e} | "
        + check(
            max(g["alpha_rel_error"], g["lift_rel_error"]) < 1e-8,
            "equal to rounding, tau = 0 included (both give the state just after the step there)",
            "above 1e-8",
        )
        + " |",
        "",
        "![](coupling/coupling.png)",
        "",
    ]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="out/coupling")
    p.add_argument("--full", action="store_true")
    p.add_argument("--dt", type=float, default=0.05)
    a = p.parse_args(argv)
    r = run(a.out, mode="full" if a.full else "quick", dt=a.dt)
    plot(r, a.out)
    print(json.dumps({k: v for k, v in r.items() if k != "figures"}, indent=1, default=str))


if __name__ == "__main__":
    main()
