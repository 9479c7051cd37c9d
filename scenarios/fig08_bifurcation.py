"""Fig. 8: bifurcation diagrams of plunge and pitch amplitude against U/U_L (through the FMU).

Two kinds of sweep:

* independent runs (the paper's procedure): every point starts from
  alpha(0) = 3 deg, the transient is discarded and the local maxima of h and
  alpha over the window are plotted; points run in parallel (process pool, one
  FMU per worker, or Dask);
* continuation: one run per direction that changes the tunable U step by step
  and continues from the attractor reached (up and down sweeps), which shows
  coexisting attractors and hysteresis where the two differ.

Each point is classified (periodic with its period count, quasi-periodic,
chaotic) by :mod:`airfoil_rom.dynamics`; the windows found are listed beside
the paper's (onset 0.143; chaos 0.235-0.285, 0.385-0.450, 0.485-0.530;
quasi-periodic 0.340-0.385; jumps at 0.303, 0.467, 0.550, 0.649).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import airfoil_rom as ar

from .common import FmuRunner, out_dir, plt, sweep, write_csv, write_json
from .motion import PointTask, analyse_window, run_point

PAPER_WINDOWS = {
    "onset": 0.143,
    "chaotic": [(0.235, 0.285), (0.385, 0.450), (0.485, 0.530)],
    "quasi-periodic": [(0.340, 0.385)],
    "jumps": [0.303, 0.467, 0.550, 0.649],
}

MODES = {
    "tiny": {"n": 6, "t_end": 600.0, "t_transient": 400.0, "dt": 0.5, "lyapunov": False, "n_cont": 4},
    "quick": {"n": 48, "t_end": 2000.0, "t_transient": 1400.0, "dt": 0.5, "lyapunov": True, "n_cont": 40},
    "full": {"n": 400, "t_end": 3000.0, "t_transient": 2000.0, "dt": 0.5, "lyapunov": True, "n_cont": 150},
}


def _point(task: PointTask):
    return run_point(task)


def _continuation(args):
    """One continuation sweep in one FMU: (ratios, U_L, t_settle, t_window, dt, fmu_path)."""
    ratios, UL, t_settle, t_window, dt, fmu = args
    runner = FmuRunner(fmu, instance_name="continuation")
    rows = []
    try:
        runner.start({"U": ratios[0] * UL})
        runner.run(2 * t_settle, dt, record_from=math.inf)
        for r in ratios:
            runner.set_speed(r * UL)
            runner.run(runner.t + t_settle, dt, record_from=math.inf)
            tr = runner.run(runner.t + t_window, dt)
            summ, _, motion = analyse_window(tr)
            _, amax, _, _ = ar.local_extrema(tr.t, tr["alpha"], tr["alphadot"])
            _, hmax, _, _ = ar.local_extrema(tr.t, tr["h"], tr["hdot"])
            rows.append({"ratio": r, "summary": summ, "motion": motion, "alpha_peaks": amax, "h_peaks": hmax})
    finally:
        runner.close()
    return rows


def windows_from_classes(ratios, kinds) -> dict:
    """Contiguous ranges of the same motion class along the sweep."""
    out: dict[str, list] = {}
    start = 0
    for i in range(1, len(ratios) + 1):
        if i == len(ratios) or kinds[i] != kinds[start]:
            out.setdefault(kinds[start], []).append((float(ratios[start]), float(ratios[i - 1])))
            start = i
    return out


def run(
    out="out/fig08",
    mode: str = "quick",
    workers: int = 2,
    scheduler: str | None = None,
    plot: bool = False,
    fmu=None,
    ratio_range=(0.05, 0.8),
    continuation: bool = True,
) -> dict:
    cfg = MODES[mode]
    out = out_dir(out)
    UL = ar.flutter_speed().speed
    ratios = np.linspace(*ratio_range, cfg["n"])
    tasks = [
        PointTask(
            U=r * UL,
            t_end=cfg["t_end"],
            t_transient=cfg["t_transient"],
            dt=cfg["dt"],
            lyapunov=cfg["lyapunov"],
            label=f"{r:.4f}",
        )
        for r in ratios
    ]
    results = sweep(_point, tasks, workers=workers, scheduler=scheduler, desc="bifurcation")
    kinds = [("divergent" if r.diverged else r.motion["kind"]) for r in results]
    periods = [r.motion.get("period", 0) for r in results]
    lyap = [r.motion.get("lyapunov") for r in results]
    rows = {"ratio": [], "h_peak": [], "alpha_peak_deg": []}
    for rat, r in zip(ratios, results, strict=True):
        for hp in r.h_peaks:
            rows["ratio"].append(rat)
            rows["h_peak"].append(hp)
            rows["alpha_peak_deg"].append(np.nan)
        for ap in r.alpha_peaks:
            rows["ratio"].append(rat)
            rows["h_peak"].append(np.nan)
            rows["alpha_peak_deg"].append(math.degrees(ap))
    write_csv(out / "bifurcation_peaks.csv", rows)
    write_csv(
        out / "classification.csv",
        {
            "ratio": ratios,
            "kind": kinds,
            "period": periods,
            "lyapunov": [np.nan if v is None else v for v in lyap],
            "alpha_max_deg": [r.summary.get("alpha_max_deg", np.nan) for r in results],
            "alpha_min_deg": [r.summary.get("alpha_min_deg", np.nan) for r in results],
            "h_max": [r.summary.get("h_max", np.nan) for r in results],
            "frequency": [r.summary.get("dominant_frequency", np.nan) for r in results],
        },
    )
    found = windows_from_classes(ratios, kinds)
    onset = next((float(r) for r, k in zip(ratios, kinds, strict=True) if k not in ("equilibrium",)), None)
    result = {
        "U_L": UL,
        "mode": mode,
        "n_points": len(ratios),
        "windows_found": found,
        "onset_found": onset,
        "paper": PAPER_WINDOWS,
        "kinds": kinds,
    }
    cont = None
    if continuation:
        n_c = cfg["n_cont"]
        up = np.linspace(*ratio_range, n_c)
        settle, window = (cfg["t_transient"] / 2, cfg["t_end"] - cfg["t_transient"])
        jobs = [
            (list(up), UL, settle, window, cfg["dt"], fmu),
            (list(up[::-1]), UL, settle, window, cfg["dt"], fmu),
        ]
        cont = sweep(_continuation, jobs, workers=min(2, workers), scheduler=scheduler, desc="continuation")
        for name, rows_c in zip(("up", "down"), cont, strict=True):
            write_csv(
                out / f"continuation_{name}.csv",
                {
                    "ratio": [r["ratio"] for r in rows_c],
                    "alpha_max_deg": [r["summary"]["alpha_max_deg"] for r in rows_c],
                    "alpha_min_deg": [r["summary"]["alpha_min_deg"] for r in rows_c],
                    "h_max": [r["summary"]["h_max"] for r in rows_c],
                    "kind": [r["motion"]["kind"] for r in rows_c],
                },
            )
        down = {round(r["ratio"], 10): r for r in cont[1]}
        hyst = []
        for r in cont[0]:
            d = down.get(round(r["ratio"], 10))
            if d is None or {r["motion"]["kind"], d["motion"]["kind"]} & {"chaotic", "quasi-periodic"}:
                continue  # only coexisting regular attractors count; chaotic windows differ anyway
            amp_up = r["summary"]["alpha_max_deg"] - r["summary"]["alpha_min_deg"]
            amp_dn = d["summary"]["alpha_max_deg"] - d["summary"]["alpha_min_deg"]
            # resting positions inside the freeplay band differ between sweeps without being
            # coexisting attractors: an oscillation must be present (> 0.05 deg) on one side
            if max(amp_up, amp_dn) > 0.05 and abs(amp_up - amp_dn) > 0.05 * max(amp_up, amp_dn):
                hyst.append(float(r["ratio"]))
        result["hysteresis_ratios"] = hyst
    write_json(out / "fig08.json", result)
    if plot:
        fig, ax = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
        rr = np.array(rows["ratio"])
        hp, ap = np.array(rows["h_peak"]), np.array(rows["alpha_peak_deg"])
        ax[0].plot(rr, hp, "k.", ms=1.5)
        ax[1].plot(rr, ap, "k.", ms=1.5, label="independent runs (alpha(0) = 3 deg)")
        if cont is not None:
            for rows_c, c, name in ((cont[0], "tab:blue", "up sweep"), (cont[1], "tab:red", "down sweep")):
                for r in rows_c:
                    ax[1].plot(
                        [r["ratio"]] * len(r["alpha_peaks"]),
                        np.degrees(r["alpha_peaks"]),
                        ".",
                        ms=2,
                        color=c,
                        alpha=0.5,
                        label=name if r is rows_c[0] else None,
                    )
        for lo, hi in PAPER_WINDOWS["chaotic"]:
            for a_ in ax:
                a_.axvspan(lo, hi, color="orange", alpha=0.12)
        for lo, hi in PAPER_WINDOWS["quasi-periodic"]:
            for a_ in ax:
                a_.axvspan(lo, hi, color="green", alpha=0.12)
        ax[0].set(
            ylabel="plunge peaks h/b", title="(a) plunge (shaded: paper's chaotic/quasi-periodic windows)"
        )
        ax[1].set(ylabel="pitch peaks [deg]", xlabel="U/U_L", title="(b) pitch")
        ax[1].legend(fontsize=7, markerscale=4)
        fig.tight_layout()
        fig.savefig(out / "fig08_bifurcation.png", dpi=130)
        plt.close(fig)
        result["figures"] = ["fig08_bifurcation.png"]
    return result


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="out/fig08")
    p.add_argument("--full", action="store_true", help="paper resolution: 400 points, tau = 3000")
    p.add_argument("--mode", choices=tuple(MODES), default=None)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--scheduler", default=None, help="Dask scheduler address, or 'local' for a LocalCluster")
    a = p.parse_args(argv)
    mode = a.mode or ("full" if a.full else "quick")
    r = run(a.out, mode=mode, workers=a.workers, scheduler=a.scheduler, plot=True)
    print("windows found:", r["windows_found"])


if __name__ == "__main__":
    main()
