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
quasi-periodic 0.340-0.385; jumps at 0.303, 0.467, 0.550, 0.649). A point whose
motion after the transient stays inside the freeplay band (|alpha| <= alpha_s)
is at rest there (a static offset, or an oscillation still decaying: inside the
band the system is linear and, below the band onset, stable); it is classified
as equilibrium and not plotted as a pitch peak. The onset is the lowest speed
from which every point oscillates beyond the band.

The structure behind the diagram comes from periodic-orbit continuation
(:mod:`airfoil_rom.continuation`, library, not the FMU): the symmetric LCO from
0.8 down to its start at the band, the asymmetric LCO pair (one branch and its
mirror image y -> -y), the period-2 asymmetric isola and the branch born at the
first period doubling. Stable branches are solid, unstable dashed; markers:
fold (circle), period doubling (square), pitchfork (triangle), Neimark-Sacker
(diamond), start at the band (star). Stable orbits are checked against the FMU
(started on the orbit's structural state, settled; extremes to 1e-4 deg and the
period to 1e-6). Each paper item is matched to the bifurcation that explains it
(report_lines).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

import airfoil_rom as ar
from airfoil_rom import bifurcation as bif
from airfoil_rom import branch_switching
from airfoil_rom import continuation as co
from airfoil_rom import periodic_orbits as po
from airfoil_rom.sweeps import parallel_map

from .common import airfoil_runner, out_dir, plt, read_csv, write_csv, write_json
from .motion import PointTask, analyse_window, run_point
from .report import fmt3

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
#: which branches each mode computes (tiny: the symmetric LCO near 0.8 only, to stay fast)
BRANCH_MODES = {"tiny": ("symmetric_top",), "quick": ("all",), "full": ("all",)}
#: FMU checks of stable branch orbits: per branch, orbits with max |mu| below this (they settle)
FMU_CHECK = {"tiny": 1, "quick": 2, "full": 3}
MU_SETTLE = 0.6
TOL_DEG, TOL_PERIOD = 1e-4, 1e-6
#: verdict criteria, distance from the paper's value in U/U_L: (reproduced, partly)
ONSET_CRITERIA = (0.005, 0.02)
JUMP_CRITERIA = (0.015, 0.05)


def _point(task: PointTask):
    return run_point(task)


def _continuation(args):
    """One continuation sweep in one FMU: (ratios, U_L, t_settle, t_window, dt, fmu_path)."""
    ratios, UL, t_settle, t_window, dt, fmu = args
    runner = airfoil_runner(fmu, instance_name="continuation")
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


# -- branches ---------------------------------------------------------------------
def _branch_dict(br: co.Branch, label: str, mirror: bool) -> dict:
    d = br.to_dict()
    d["label"] = label
    d["mirror"] = mirror  # asymmetric: its mirror image (y -> -y) is a branch too
    return d


def compute_branches(UL: float, which=("all",)) -> dict:
    """The branches of periodic orbits behind Fig. 8 (library continuation in U/U_L)."""
    import time

    t0 = time.perf_counter()
    fam = lambda r: co.SystemFamily(speed_ratio=r, U_L=UL)  # noqa: E731
    out, notes = [], []
    if "symmetric_top" in which:
        f = fam(0.8)
        orb = po.find_periodic_orbit(f.system(0.8))
        out.append(_branch_dict(co.continue_branch(f, orb, 0.7), "symmetric LCO", False))
    if "all" in which:
        f = fam(0.8)
        orb = po.find_periodic_orbit(f.system(0.8))
        out.append(_branch_dict(co.continue_branch(f, orb, 0.05), "symmetric LCO", False))
        # the stable asymmetric LCO reached from alpha(0) = 3 deg at 0.72, up and down
        f = fam(0.72)
        orb = po.find_periodic_orbit(f.system(0.72))
        up = co.continue_branch(f, orb, 0.8)
        down = co.continue_branch(f, orb, 0.05)
        out.append(_branch_dict(up, "asymmetric LCO (up from 0.72)", True))
        out.append(_branch_dict(down, "asymmetric LCO (down from 0.72)", True))
        pd = [b for b in down.bifurcations if b.type == "period_doubling"]
        if pd:
            try:
                br2 = branch_switching.switch_branch(
                    down, pd[0], 0.3, max_steps=80, stop_at=("period_doubling",)
                )
                out.append(_branch_dict(br2, f"period 2 from the doubling at {pd[0].p:.4f}", True))
            except po.ShootingError as exc:
                notes.append(f"branch switching at the period doubling {pd[0].p:.4f} failed: {exc}")
        # the period-2 asymmetric LCO reached from alpha(0) = 3 deg at 0.3 (a closed branch)
        f = fam(0.3)
        orb = po.find_periodic_orbit(f.system(0.3))
        iso = co.continue_branch(f, orb, 0.8, max_steps=200)
        out.append(_branch_dict(iso, "period-2 asymmetric LCO", True))
        # the first doubling of the isola: the period-4 branch (the cascade towards chaos)
        pd2 = [b for b in iso.bifurcations if b.type == "period_doubling"]
        if pd2:
            try:
                br4 = branch_switching.switch_branch(iso, pd2[0], 0.45, max_steps=60)
                out.append(_branch_dict(br4, f"period 4 from the doubling at {pd2[0].p:.4f}", True))
            except po.ShootingError as exc:
                notes.append(f"branch switching at the period doubling {pd2[0].p:.4f} failed: {exc}")
    bifs = [dict(b, branch=d["label"]) for d in out for b in d["bifurcations"]]
    return {
        "branches": out,
        "bifurcations": bifs,
        "band_onset_ratio": co.band_onset_ratio(co.SystemFamily(U_L=UL)),
        "elapsed_s": time.perf_counter() - t0,
        "notes": notes,
    }


def _fmu_check(args):
    """Run the FMU from a stable orbit's structural state at its speed; compare the settled
    pitch extremes (or those of the mirror image) and the period."""
    ratio, UL, y_struct, T, amin, amax, fmu = args
    runner = airfoil_runner(fmu, instance_name="orbit_check")
    try:
        h0, a0, hd0, ad0 = y_struct
        runner.start({"U": ratio * UL, "h0": h0, "alpha0": a0, "hdot0": hd0, "alphadot0": ad0})
        runner.run(2000.0, 0.5, record_from=math.inf)
        tr = runner.run(runner.t + 4 * T + 1.0, 0.01)
    finally:
        runner.close()
    tmax, xmax, _, xmin = ar.local_extrema(tr.t, tr["alpha"], tr["alphadot"])
    top = xmax.max()
    t_top = tmax[np.abs(xmax - top) < 1e-7]
    period = float((t_top[-1] - t_top[0]) / (len(t_top) - 1)) if len(t_top) > 1 else math.nan
    got = (math.degrees(xmin.min()), math.degrees(top))
    want = (math.degrees(amin), math.degrees(amax))
    mirror = (-want[1], -want[0])
    err = min(max(abs(got[0] - w[0]), abs(got[1] - w[1])) for w in (want, mirror))
    return {
        "speed_ratio": ratio,
        "fmu_alpha_deg": got,
        "orbit_alpha_deg": want,
        "max_error_deg": err,
        "fmu_period": period,
        "orbit_period": T,
        "period_error": abs(period - T) / T if math.isfinite(period) else math.nan,
        "equal": bool(err < TOL_DEG and abs(period - T) < TOL_PERIOD * T),
        # a run from the structural state only (aerodynamic states zero) may reach another attractor
        "other_attractor": bool(err > 1e-2 or not abs(period - T) < 1e-2 * T),
    }


def _fmu_checks(branch_res: dict, UL: float, per_branch: int, fmu, workers, scheduler) -> list[dict]:
    jobs = []
    for b in branch_res["branches"]:
        # stable orbits that attract strongly, away (0.01) from the bifurcations of their branch,
        # where basins are small and a run from the structural state alone may land elsewhere
        bp = [q["speed_ratio"] for q in b["bifurcations"]]
        cand = [
            p
            for p in b["points"]
            if p["stable"]
            and p["max_multiplier"] < MU_SETTLE
            and all(abs(p["speed_ratio"] - q) > 0.01 for q in bp)
        ]
        if not cand:
            continue
        pick = [cand[int(k)] for k in np.linspace(0, len(cand) - 1, min(per_branch, len(cand)))]
        for p in pick:
            jobs.append(
                (
                    p["speed_ratio"],
                    UL,
                    p["y_struct"],
                    p["period"],
                    math.radians(p["alpha_min_deg"]),
                    math.radians(p["alpha_max_deg"]),
                    fmu,
                )
            )
    if not jobs:
        return []
    res = parallel_map(_fmu_check, jobs, workers=workers, scheduler=scheduler, desc="orbit checks (FMU)")
    for r, j in zip(res, jobs, strict=True):
        r["branch_period"] = j[3]
    return res


# -- the data ------------------------------------------------------------------------
def _peak_columns(points, alpha_s_deg: float) -> dict:
    """(ratio, h_peak, alpha_peak_deg) rows of the points not at rest in the band: one row per
    peak, the other column NaN. ``points``: (ratio, summary, h peaks, alpha peaks [rad])."""
    rows = {"ratio": [], "h_peak": [], "alpha_peak_deg": []}
    for ratio, summary, h_peaks, alpha_peaks in points:
        if bif.rests_in_band(summary["alpha_min_deg"], summary["alpha_max_deg"], alpha_s_deg):
            continue
        for hp in h_peaks:
            rows["ratio"].append(ratio)
            rows["h_peak"].append(hp)
            rows["alpha_peak_deg"].append(np.nan)
        for ap in alpha_peaks:
            rows["ratio"].append(ratio)
            rows["h_peak"].append(np.nan)
            rows["alpha_peak_deg"].append(math.degrees(ap))
    return rows


def _independent_runs(out: Path, cfg: dict, ratios, UL: float, workers, scheduler) -> dict:
    """The paper's procedure: every point from alpha(0) = 3 deg, classified; peaks and classes to CSV."""
    alpha_s_deg = math.degrees(ar.PitchStiffness().alpha_s)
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
    results = parallel_map(_point, tasks, workers=workers, scheduler=scheduler, desc="bifurcation")
    kinds_raw = [("divergent" if r.diverged else r.motion["kind"]) for r in results]
    # at rest inside the band: the whole window within |alpha| <= alpha_s (a static offset or an
    # oscillation still decaying there); not an attractor of its own, not a pitch peak
    in_band = [
        (not r.diverged)
        and bif.rests_in_band(r.summary["alpha_min_deg"], r.summary["alpha_max_deg"], alpha_s_deg)
        for r in results
    ]
    kinds = ["equilibrium" if b else k for k, b in zip(kinds_raw, in_band, strict=True)]
    summary = lambda key: [r.summary.get(key, np.nan) for r in results]  # noqa: E731
    points = [
        (rat, r.summary, r.h_peaks, r.alpha_peaks)
        for rat, r in zip(ratios, results, strict=True)
        if not r.diverged
    ]
    write_csv(out / "bifurcation_peaks.csv", _peak_columns(points, alpha_s_deg))
    lyap = [r.motion.get("lyapunov") for r in results]
    write_csv(
        out / "classification.csv",
        {
            "ratio": ratios,
            "kind": kinds,
            "kind_raw": kinds_raw,
            "rest_in_band": in_band,
            "period": [r.motion.get("period", 0) for r in results],
            "lyapunov": [np.nan if v is None else v for v in lyap],
            "alpha_max_deg": summary("alpha_max_deg"),
            "alpha_min_deg": summary("alpha_min_deg"),
            "h_max": summary("h_max"),
            "frequency": summary("dominant_frequency"),
        },
    )
    return {
        "U_L": UL,
        "n_points": len(ratios),
        "windows_found": bif.windows_from_classes(ratios, kinds),
        "onset_found": bif.oscillation_onset(ratios, kinds),
        "onset_definition": "lowest U/U_L from which every point oscillates beyond the freeplay band",
        "onset_first_raw": next(
            (float(r) for r, k in zip(ratios, kinds_raw, strict=True) if k != "equilibrium"), None
        ),
        "rest_in_band_ratios": [float(r) for r, b in zip(ratios, in_band, strict=True) if b],
        "paper": PAPER_WINDOWS,
        "kinds": kinds,
        "ratio_step": float(ratios[1] - ratios[0]) if len(ratios) > 1 else None,
        "ratios": [float(r) for r in ratios],
        "alpha_max_deg": [r.summary.get("alpha_max_deg", math.nan) for r in results],
        "alpha_min_deg": [r.summary.get("alpha_min_deg", math.nan) for r in results],
    }


def _continuation_sweeps(
    out: Path, cfg: dict, ratio_range, UL: float, fmu, workers, scheduler
) -> list[float]:
    """Up and down sweeps of the tunable U (one FMU each); their rows and peaks to CSV; the
    speeds where they differ (hysteresis)."""
    alpha_s_deg = math.degrees(ar.PitchStiffness().alpha_s)
    up = np.linspace(*ratio_range, cfg["n_cont"])
    settle, window = (cfg["t_transient"] / 2, cfg["t_end"] - cfg["t_transient"])
    jobs = [
        (list(up), UL, settle, window, cfg["dt"], fmu),
        (list(up[::-1]), UL, settle, window, cfg["dt"], fmu),
    ]
    cont = parallel_map(
        _continuation, jobs, workers=min(2, workers), scheduler=scheduler, desc="continuation"
    )
    flat = []
    for name, rows_c in zip(("up", "down"), cont, strict=True):
        flat.append(
            [
                {
                    "ratio": r["ratio"],
                    "kind": r["motion"]["kind"],
                    **{k: r["summary"][k] for k in ("alpha_max_deg", "alpha_min_deg", "h_max")},
                }
                for r in rows_c
            ]
        )
        write_csv(
            out / f"continuation_{name}.csv",
            {
                k: [r[k] for r in flat[-1]]
                for k in ("ratio", "alpha_max_deg", "alpha_min_deg", "h_max", "kind")
            },
        )
        points = [(r["ratio"], r["summary"], r["h_peaks"], r["alpha_peaks"]) for r in rows_c]
        write_csv(out / f"continuation_{name}_peaks.csv", _peak_columns(points, alpha_s_deg))
    return bif.hysteresis_points(*flat)


def _branch_analysis(out: Path, mode: str, ratio_range, UL: float, fmu, workers, scheduler) -> dict:
    """The LCO branches, their stability windows, the FMU checks of stable orbits; branches to CSV."""
    br = compute_branches(UL, BRANCH_MODES[mode])
    res = {
        "branches": br["branches"],
        "bifurcations": br["bifurcations"],
        "band_onset_ratio": br["band_onset_ratio"],
        "branch_time_s": br["elapsed_s"],
        "branch_notes": br["notes"],
        **bif.stability_windows(br["branches"], *ratio_range, band_onset=br["band_onset_ratio"]),
        "fmu_checks": _fmu_checks(br, UL, FMU_CHECK[mode], fmu, workers, scheduler),
    }
    for b in br["branches"]:
        write_csv(
            out / f"branch_{_slug(b['label'])}.csv",
            {k: [p[k] for p in b["points"]] for k in b["points"][0] if k != "y_struct"},
        )
    return res


def run(
    out="out/fig08",
    mode: str = "quick",
    workers: int = 2,
    scheduler: str | None = None,
    fmu=None,
    ratio_range=(0.05, 0.8),
    continuation: bool = True,
    branches: bool = True,
) -> dict:
    cfg = MODES[mode]
    out = out_dir(out)
    UL = ar.flutter_speed().speed
    ratios = np.linspace(*ratio_range, cfg["n"])
    result = _independent_runs(out, cfg, ratios, UL, workers, scheduler)
    result["mode"] = mode
    if continuation:
        result["hysteresis_ratios"] = _continuation_sweeps(out, cfg, ratio_range, UL, fmu, workers, scheduler)
    if branches:
        result.update(_branch_analysis(out, mode, ratio_range, UL, fmu, workers, scheduler))
        result["table"] = paper_table(result)
    write_json(out / "fig08.json", result)
    return result


def _slug(label: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in label).strip("_").lower()[:40]


# -- the figure ----------------------------------------------------------------------
MARKERS = {
    "fold": ("o", "fold"),
    "period_doubling": ("s", "period doubling"),
    "pitchfork": ("^", "pitchfork (symmetry breaking)"),
    "branch_point": ("^", "branch point"),
    "neimark_sacker": ("D", "Neimark-Sacker"),
    "equilibrium": ("*", "start at the band (A0 pair crosses)"),
}
COLORS = ["tab:purple", "tab:green", "tab:green", "tab:brown", "tab:olive", "tab:cyan", "tab:pink"]


def _plot_runs(ax, out: Path, continuation: bool) -> None:
    """The independent runs' peaks, the rests in the band and the continuation sweeps' peaks."""
    pk = read_csv(out / "bifurcation_peaks.csv")
    ax[0].plot(pk["ratio"], pk["h_peak"], "k.", ms=4, label="independent runs, alpha(0) = 3 deg (FMU)")
    ax[1].plot(
        pk["ratio"], pk["alpha_peak_deg"], "k.", ms=4, label="independent runs, alpha(0) = 3 deg (FMU)"
    )
    cl = read_csv(out / "classification.csv")
    rest = cl["rest_in_band"] == "True"
    if rest.any():
        ax[1].plot(
            cl["ratio"][rest],
            cl["alpha_max_deg"][rest],
            "x",
            color="0.5",
            ms=6,
            label="at rest inside the band (not a peak)",
        )
    if not continuation:
        return
    for name, c, label in (("up", "tab:blue", "up sweep (FMU)"), ("down", "tab:red", "down sweep (FMU)")):
        cp = read_csv(out / f"continuation_{name}_peaks.csv")
        h, a = ~np.isnan(cp["h_peak"]), ~np.isnan(cp["alpha_peak_deg"])
        ax[0].plot(cp["ratio"][h], cp["h_peak"][h], "+", ms=6, color=c, alpha=0.6, label=label)
        ax[1].plot(cp["ratio"][a], cp["alpha_peak_deg"][a], "+", ms=6, color=c, alpha=0.6, label=label)


def _plot_branches(ax, result: dict) -> None:
    """The LCO branches (solid stable, dashed unstable; thin: the mirror image) and bifurcations."""
    alpha_s_deg = math.degrees(ar.PitchStiffness().alpha_s)
    for i, b in enumerate(result.get("branches", [])):
        col = COLORS[i % len(COLORS)]
        pts = b["points"]
        r = np.array([p["speed_ratio"] for p in pts])
        st = np.array([p["stable"] for p in pts])
        curves = [("alpha_max_deg", "h_max", 1.0)]
        if b["mirror"]:
            curves.append(("alpha_min_deg", "h_min", -1.0))  # the mirror image's peaks
        for j, (ka, kh, sg) in enumerate(curves):
            a_v = sg * np.array([p[ka] for p in pts])
            h_v = sg * np.array([p[kh] for p in pts])
            for a_, y in ((ax[1], a_v), (ax[0], h_v)):
                # a segment is solid when both its ends are stable, dashed otherwise
                seg_st = st[:-1] & st[1:]
                for stable in (True, False):
                    yy = np.full(2 * len(r) - 1, np.nan)
                    xx = np.full_like(yy, np.nan)
                    for k in np.flatnonzero(seg_st == stable):
                        xx[2 * k : 2 * k + 2] = r[k : k + 2]
                        yy[2 * k : 2 * k + 2] = y[k : k + 2]
                    first = a_ is ax[1] and j == 0
                    a_.plot(
                        xx,
                        yy,
                        "-" if stable else "--",
                        color=col,
                        lw=2.0 if j == 0 else 1.0,
                        label=(
                            f"{b['label']}{' (and mirror, thin)' if b['mirror'] else ''}: "
                            f"{'stable' if stable else 'unstable'}"
                        )
                        if first and np.any(seg_st == stable)
                        else None,
                    )
    seen = set()
    for bf in result.get("bifurcations", []):
        mk, name = MARKERS.get(bf["type"], ("x", bf["type"]))
        y = bf.get("alpha_max_deg")
        if bf["type"] == "equilibrium":
            y = alpha_s_deg  # the branch meets the band edge
        if y is None:
            continue
        lab = name if name not in seen else None
        seen.add(name)
        ax[1].plot(bf["speed_ratio"], y, mk, ms=10, mfc="none", mec="k", mew=1.6, label=lab)


def _plot_paper(ax) -> None:
    """The paper's windows (shaded) and jumps (dotted)."""
    for lo, hi in PAPER_WINDOWS["chaotic"]:
        for a_ in ax:
            a_.axvspan(
                lo,
                hi,
                color="orange",
                alpha=0.15,
                label="paper: chaotic window" if (lo == 0.235 and a_ is ax[0]) else None,
            )
    for lo, hi in PAPER_WINDOWS["quasi-periodic"]:
        for a_ in ax:
            a_.axvspan(
                lo,
                hi,
                color="green",
                alpha=0.15,
                label="paper: quasi-periodic window" if a_ is ax[0] else None,
            )
    for x in PAPER_WINDOWS["jumps"]:
        for a_ in ax:
            a_.axvline(x, color="0.6", lw=0.8, ls=":")


def plot(result: dict, out="out/fig08") -> list[str]:
    """Fig. 8 from the result and the peak files of :func:`run`."""
    out = Path(out)
    fig, ax = plt.subplots(2, 1, figsize=(15, 10), sharex=True)
    _plot_runs(ax, out, "hysteresis_ratios" in result)
    _plot_branches(ax, result)
    _plot_paper(ax)
    ax[0].set(
        ylabel="plunge peaks h/b [-]",
        title="(a) plunge peaks; shading: the paper's chaotic (orange) and quasi-periodic (green) "
        "windows; dotted: the paper's jumps",
    )
    ax[1].set(
        ylabel="pitch peaks [deg]",
        xlabel="U/U_L [-]",
        title="(b) pitch peaks with the LCO branches (continuation; solid stable, dashed unstable)",
    )
    ax[0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax[1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(out / "fig08_bifurcation.png", dpi=130)
    plt.close(fig)
    return ["fig08_bifurcation.png"]


# -- the paper against this project ------------------------------------------------
def _near(bifs, x, types=None):
    c = [b for b in bifs if types is None or b["type"] in types]
    return min(c, key=lambda b: abs(b["speed_ratio"] - x)) if c else None


def _graded(d: float, criteria: tuple[float, float]) -> str:
    return "reproduced" if d <= criteria[0] else ("partly" if d <= criteria[1] else "not reproduced")


def _row(item, paper, project, v, reason) -> dict:
    return {"item": item, "paper": paper, "project": project, "verdict": v, "reason": reason}


def _onset_row(result: dict) -> dict:
    bifs = result.get("bifurcations", [])
    folds = [b for b in bifs if b["type"] == "fold" and b["branch"] == "symmetric LCO"]
    if not folds:
        return _row(
            "onset (subcritical Hopf)",
            "0.143",
            "no branch computed",
            "not reproduced",
            "branches not computed in this mode",
        )
    f = min(folds, key=lambda b: b["speed_ratio"])
    ns = [b for b in bifs if b["type"] == "neimark_sacker" and b["branch"] == "symmetric LCO"]
    ns_txt = f", Neimark-Sacker at {ns[0]['speed_ratio']:.4f} (stable above it)" if ns else ""
    d = abs(f["speed_ratio"] - 0.143)
    eqs = [b["speed_ratio"] for b in bifs if b["type"] == "equilibrium" and b["branch"] == "symmetric LCO"]
    eq_p = f"{eqs[0]:.5f}" if eqs else "-"
    band = result.get("band_onset_ratio")
    return _row(
        "onset (subcritical Hopf)",
        "0.143",
        f"fold of cycles at {f['speed_ratio']:.4f}{ns_txt}; the branch starts at the band "
        f"at {eq_p} (the A0 pair crosses the axis at {band:.5f}) and runs unstable down to the fold; "
        f"brute force: oscillating from {fmt3(result.get('onset_found'))}",
        _graded(d, ONSET_CRITERIA),
        f"the subcritical structure (unstable branch from the equilibrium, fold = onset) is "
        f"that of the paper; the fold is {d:.4f} from 0.143 (criteria: 0.005 reproduced, 0.02 partly)",
    )


def _jump_row(result: dict, x: float, switches: list[float]) -> dict:
    b = _near([q for q in result.get("bifurcations", []) if q["type"] != "equilibrium"], x)
    sw = min(switches, key=lambda r: abs(r - x)) if switches else None
    if b is None and sw is None:
        return _row(f"jump {x:.3f}", f"{x:.3f}", "-", "not reproduced", "no bifurcation computed")
    d = abs(b["speed_ratio"] - x) if b is not None else math.inf
    v = _graded(d, JUMP_CRITERIA)
    proj = f"{b['type'].replace('_', ' ')} at {b['speed_ratio']:.4f} on the {b['branch']}" if b else "-"
    why = (
        f"nearest bifurcation {d:.3f} away (criteria: 0.015 reproduced, 0.05 partly); at a fold or "
        "period doubling the attractor reached from alpha(0) = 3 deg changes"
    )
    if v == "not reproduced" and sw is not None and abs(sw - x) <= JUMP_CRITERIA[1]:
        v = "partly"
        proj += f"; the independent runs switch between the mirror-image LCOs at {sw:.3f}"
        why = (
            f"no bifurcation within 0.05; a jump of the pitch peak without a change of the orbit: the "
            f"run from alpha(0) = 3 deg crosses a basin boundary between the two mirror images "
            f"({abs(sw - x):.3f} from the paper's jump)"
        )
    return _row(f"jump {x:.3f}", f"{x:.3f}", proj, v, why)


def _window_row(result: dict, kind: str, window: tuple[float, float]) -> dict:
    lo, hi = window
    bifs = result.get("bifurcations", [])
    gaps = result.get("no_stable_orbit", [])
    cover = bif.coverage(window, gaps)
    inside = [f"{a:.3f}-{b:.3f}" for a, b in gaps if min(hi, b) > max(lo, a)]
    bf_cov = bif.coverage(window, result.get("windows_found", {}).get(kind, []))
    v = "reproduced" if cover >= 0.8 else ("partly" if cover > 0 else "not reproduced")
    cov_br = bif.coverage(window, result.get("branch_coverage", []))
    why = (
        f"{100 * cover:.0f} % of the window has no stable periodic orbit on the computed branches "
        f"(between the period doublings and folds that bound it); brute force classifies "
        f"{100 * bf_cov:.0f} % of it as {kind}"
    )
    if kind == "quasi-periodic":
        nss = [b for b in bifs if b["type"] == "neimark_sacker" and lo - 0.05 < b["speed_ratio"] < hi + 0.05]
        why += (
            "; a Neimark-Sacker bifurcation near it at " + ", ".join(f"{b['speed_ratio']:.4f}" for b in nss)
            if nss
            else "; no Neimark-Sacker bifurcation on the computed branches near it, so the "
            "torus is not explained by them"
        )
        pds = [b for b in bifs if b["type"] == "period_doubling" and lo - 0.01 <= b["speed_ratio"] <= hi]
        if pds:
            why += (
                "; period doublings in it at "
                + ", ".join(f"{b['speed_ratio']:.4f} ({b['branch']})" for b in pds)
                + ": the cascade towards chaos starts there"
            )
        if not nss and v == "reproduced":
            v = "partly"
    if cov_br < 0.999:
        v = "not reproduced" if cov_br == 0 else "partly"
        why += f"; the computed branches cover {100 * cov_br:.0f} % of the window in this mode"
    return _row(
        f"{kind} window",
        f"{lo:.3f}-{hi:.3f}",
        "no stable periodic orbit: " + (", ".join(inside) or "none"),
        v,
        why,
    )


def _hysteresis_row(result: dict) -> dict:
    hyst, coex = result["hysteresis_ratios"], result.get("coexisting", [])
    step = result.get("ratio_step") or 0.02
    inside = [h for h in hyst if any(a - step <= h <= b + step for a, b in coex)]
    v = "reproduced" if hyst and len(inside) == len(hyst) else ("partly" if inside else "not reproduced")
    return _row(
        "hysteresis (up vs down sweep)",
        "-",
        f"sweeps differ at {', '.join(f'{h:.3f}' for h in hyst) or 'none'}; coexisting stable "
        f"attractors (LCOs between folds/pitchforks; the rest in the band below its onset) at "
        f"{', '.join(f'{a:.4f}-{b:.4f}' for a, b in coex) or 'none'}",
        v if hyst else "partly",
        f"{len(inside)} of {len(hyst)} sweep differences inside a coexistence interval (+- one "
        "sweep step); mirror images are not counted (peak-to-peak pitch)",
    )


def _fmu_check_row(checks: list[dict]) -> dict:
    same = [c for c in checks if not c["other_attractor"]]
    ok = sum(c["equal"] for c in same)
    worst = max((c["max_error_deg"] for c in same), default=math.nan)
    worst_T = max((c["period_error"] for c in same), default=math.nan)
    return _row(
        "stable orbits against the FMU",
        "-",
        f"{ok} of {len(same)} runs that reached the orbit equal it (worst {worst:.1e} deg, "
        f"period {worst_T:.1e}); {len(checks) - len(same)} of {len(checks)} runs reached another attractor",
        "reproduced" if same and ok == len(same) else ("partly" if ok else "not reproduced"),
        "FMU started on the orbit's structural state (aerodynamic states zero: the FMU has "
        f"no parameter for them), settled 2000 tau; tolerances {TOL_DEG:g} deg and {TOL_PERIOD:g} "
        "(relative period)",
    )


def paper_table(result: dict) -> list[dict]:
    """Rows: item, paper, project, verdict, reason - one per item the paper states."""
    switches = bif.mirror_switches(
        result["ratios"], result["alpha_max_deg"], result["alpha_min_deg"], result["kinds"]
    )
    rows = [_onset_row(result)]
    rows += [_jump_row(result, x, switches) for x in PAPER_WINDOWS["jumps"]]
    rows += [
        _window_row(result, kind, w) for kind in ("chaotic", "quasi-periodic") for w in PAPER_WINDOWS[kind]
    ]
    if result.get("hysteresis_ratios") is not None:
        rows.append(_hysteresis_row(result))
    if result.get("fmu_checks"):
        rows.append(_fmu_check_row(result["fmu_checks"]))
    return rows


def report_lines(result: dict) -> list[str]:
    """The markdown lines of the Fig. 8 section of the report."""
    wf = result["windows_found"]
    L = [
        "## Fig. 8: bifurcation diagrams",
        "",
        f"{result['n_points']} independent FMU runs from alpha(0) = 3 deg, up and down sweeps of the "
        "tunable U, and the LCO branches by pseudo-arclength continuation of periodic orbits (shooting "
        "with Floquet multipliers, library). Points at rest inside the freeplay band are equilibria "
        f"(at {', '.join(f'{r:.3f}' for r in result.get('rest_in_band_ratios', [])) or 'none'}); "
        f"onset = {result['onset_definition']}: {fmt3(result['onset_found'])} "
        f"(the first point not at rest, {fmt3(result.get('onset_first_raw'))}, counted before this rule).",
        "",
        "Brute-force classes: "
        + (
            "; ".join(f"{k}: " + ", ".join(f"{a:.3f}-{b:.3f}" for a, b in v) for k, v in sorted(wf.items()))
            or "none"
        )
        + ".",
        "",
    ]
    if "branches" in result:
        L += [
            f"Branches ({result.get('branch_time_s', 0):.0f} s): "
            + "; ".join(
                f"{b['label']}: {len(b['points'])} points, {b['stop_reason']}" for b in result["branches"]
            )
            + ".",
            "",
            "Bifurcations: "
            + ", ".join(
                f"{b['type'].replace('_', ' ')} {b['speed_ratio']:.4f} ({b['branch']})"
                for b in result["bifurcations"]
            )
            + ".",
            "",
        ]
        if result.get("branch_notes"):
            L += ["Notes: " + "; ".join(result["branch_notes"]), ""]
        L += [
            "| item | paper | this project | verdict |",
            "|---|---|---|---|",
        ]
        for r in result["table"]:
            L.append(f"| {r['item']} | {r['paper']} | {r['project']} | **{r['verdict']}**: {r['reason']} |")
        L.append("")
    L += ["![](fig08/fig08_bifurcation.png)", ""]
    return L


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="out/fig08")
    p.add_argument("--full", action="store_true", help="paper resolution: 400 points, tau = 3000")
    p.add_argument("--mode", choices=tuple(MODES), default=None)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--scheduler", default=None, help="Dask scheduler address, or 'local' for a LocalCluster")
    a = p.parse_args(argv)
    mode = a.mode or ("full" if a.full else "quick")
    r = run(a.out, mode=mode, workers=a.workers, scheduler=a.scheduler)
    plot(r, a.out)
    print("windows found:", r["windows_found"])


if __name__ == "__main__":
    main()
