"""Run every study and write ``report.md``: each of the paper's figures beside the project's.

    python -m scenarios.run_all                # quick mode (coarse sweeps)
    python -m scenarios.run_all --full         # the paper's resolution
    python -m scenarios.run_all --scheduler local   # sweeps on a Dask LocalCluster

Each study is a scenario module with ``run`` (its data), ``plot`` (its figures) and
``report_lines`` (its section of the report, every paper-against-project row ending in a
verdict: *reproduced*, *partly* or *not reproduced*, with the reason and the criterion); this
module only runs them (side by side on a process pool of ``--workers``) and puts the report
together in their order. The FMU's own log messages (a
divergent point of a sweep stops the FMU with fmi2Error, and the FMU says why) go to
``fmu.log`` beside the report, and one line per study summarises them.
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from airfoil_rom.fmu_runner import FMU_LOG_ENV, read_fmu_log

from . import (
    convergence,
    coupling,
    fig04_eigenvalues,
    fig05_lift,
    fig06_flutter,
    fig07_modes,
    fig08_bifurcation,
    fig09_12_lco,
    fig13_branches,
    fig13_eta_k,
    flap_control,
    flap_gust_aero,
    validation,
)
from .common import ensure_fmu, out_dir, write_json

#: The studies in the order they run and appear in the report: (name, module, the run options
#: among mode / workers / scheduler it takes, extra run arguments per mode).
STUDIES = (
    ("fig04", fig04_eigenvalues, (), {}),
    ("fig05", fig05_lift, (), {}),
    ("fig06", fig06_flutter, (), {}),
    ("convergence", convergence, ("mode", "workers", "scheduler"), {}),
    ("fig07", fig07_modes, (), {"tiny": {"t_end": 800.0, "t_transient": 500.0}}),
    ("fig08", fig08_bifurcation, ("mode", "workers", "scheduler"), {}),
    ("fig09_12", fig09_12_lco, ("mode", "workers", "scheduler"), {}),
    ("fig13", fig13_eta_k, ("mode", "workers", "scheduler"), {}),
    ("fig13_branches", fig13_branches, ("mode",), {}),
    ("validation", validation, ("mode",), {}),
    ("coupling", coupling, ("mode",), {}),
    ("flap_gust_aero", flap_gust_aero, (), {}),
    ("flap_control", flap_control, ("mode",), {}),
)


def fmu_log_summary(counts: dict[str, int], R: dict, log_name: str = "fmu.log") -> list[str]:
    """One line per study that logged FMU messages; the expected divergences named as such."""
    lines = []
    for study, n in counts.items():
        if not n:
            continue
        if study == "fig13":
            c0 = R["fig13"]["curves"].get("0.0", R["fig13"]["curves"].get(0.0, []))
            above = [c for c in c0 if c[0] > 1.0]
            n_div = sum(1 for c in above if c[3])
            below = sum(1 for c in c0 if c[3] and c[0] <= 1.0)
            tail = "" if not below else f"; {below} point(s) at or below U_L diverged too: NOT expected"
            lines.append(
                f"fig13: eta_k = 0 diverges above U_L at {n_div} of {len(above)} points, as expected "
                f"(paper: divergent flutter with pure freeplay){tail}; {n} FMU messages, details in {log_name}"
            )
        elif study in ("coupling", "flap_control"):
            lines.append(
                f"{study}: {n} linear run(s) above a flutter speed (open loop at 1.1 U_L, or closed loop "
                "above its own flutter speed) reached the FMU's 60 deg bound, as expected (their growth "
                f"rates are fitted on the record before it); details in {log_name}"
            )
        else:
            lines.append(f"{study}: {n} FMU messages (not expected): see {log_name}")
    return lines


def _run_study(module, options, extra, out: Path, mode: str, workers: int, scheduler) -> dict:
    given = {"mode": mode, "workers": workers, "scheduler": scheduler}
    kw = {k: given[k] for k in options} | extra.get(mode, {})
    result = module.run(out, **kw)
    result["figures"] = module.plot(result, out)
    return result


def _study_in_process(name: str, out: str, mode: str, log_path: str) -> tuple[dict, float]:
    """One study in a pool's worker process: its FMU messages to its own log, its sweeps on this
    process alone (each point is deterministic, so the rows are those of any pool)."""
    os.environ[FMU_LOG_ENV] = log_path
    _, module, options, extra = next(s for s in STUDIES if s[0] == name)
    t = time.time()
    result = _run_study(module, options, extra, Path(out), mode, 1, None)
    return result, time.time() - t


def run(out="out", mode: str = "quick", workers: int = 2, scheduler=None) -> Path:
    """Every study in ``out/<study>``, then ``out/results.json`` and ``out/report.md``.

    With ``workers`` > 1 (and no Dask scheduler) the studies run side by side on a process pool, each
    in one process; otherwise one after the other, each study's sweeps on ``workers`` processes or the
    scheduler. The results are the same either way."""
    out = out_dir(out)
    fmu = ensure_fmu()
    log_path = (out / "fmu.log").resolve()
    log_path.write_text("")
    counts: dict[str, int] = {}
    seconds: dict[str, float] = {}
    R = {}
    t0 = time.time()
    if workers > 1 and scheduler is None:
        logs = {name: out_dir(out / name) / "fmu.log" for name, *_ in STUDIES}
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {
                name: pool.submit(_study_in_process, name, str(out / name), mode, str(logs[name].resolve()))
                for name, *_ in STUDIES
            }
            for name, future in futures.items():
                R[name], seconds[name] = future.result()
                print(f"{name}: {seconds[name]:.1f} s", flush=True)
        with log_path.open("a") as log:  # one log, in the studies' order
            for name, *_ in STUDIES:
                text = logs[name].read_text() if logs[name].exists() else ""
                log.write(text)
                logs[name].unlink(missing_ok=True)
                counts[name] = len(text.splitlines())
    else:
        saved_env = os.environ.get(FMU_LOG_ENV)
        os.environ[FMU_LOG_ENV] = str(log_path)  # the sweeps' worker processes inherit it
        try:
            for name, module, options, extra in STUDIES:
                before = len(read_fmu_log(log_path))
                t_study = time.time()
                R[name] = _run_study(module, options, extra, out / name, mode, workers, scheduler)
                seconds[name] = time.time() - t_study
                print(f"{name}: {seconds[name]:.1f} s", flush=True)
                counts[name] = len(read_fmu_log(log_path)) - before
        finally:
            if saved_env is None:
                os.environ.pop(FMU_LOG_ENV, None)
            else:
                os.environ[FMU_LOG_ENV] = saved_env
    elapsed = time.time() - t0
    write_json(out / "results.json", R)
    write_json(out / "timings.json", {"wall_s": elapsed, "studies_s": seconds, "workers": workers})
    log_lines = fmu_log_summary(counts, R, log_name=str(out / "fmu.log"))
    path = write_report(out, R, mode, elapsed, fmu.name, log_lines)
    for line in log_lines:
        print(line)
    return path


def render(R: dict, mode: str, elapsed: float, fmu_name: str, log_lines: list[str]) -> list[str]:
    """The report's lines: a header, then each study's :func:`report_lines` in order."""
    L = [
        "# airfoil-rom-fmu: reproduction of Zhao & Hu (2004), Figs. 4-13",
        "",
        f"Mode: **{mode}**; wall time {elapsed:.0f} s. All time simulations through the FMU "
        f"(`{fmu_name}`, fmpy); U_L from the R = 20 root locus. Lattice: M = 40, 200 wake "
        "elements (5 chords), w = 0.996, paper shedding; R = 20 with the static correction; "
        "alpha_s = 0.5 deg, eta_k = 3, alpha(0) = 3 deg unless stated. Dimensionless throughout: "
        "lengths / b, tau = omega_alpha t (tau' = U_inf t / b in Fig. 5), U = U_inf / (b omega_alpha); "
        "h positive down, alpha positive nose up; [-] marks a dimensionless axis.",
        "",
        "Every paper-against-project row ends in a verdict: **reproduced**, **partly** or "
        "**not reproduced**, with the reason and the criterion.",
        "",
        "FMU messages (expected divergences of sweeps stop the FMU with fmi2Error; the FMU says why) are in "
        "`fmu.log`: " + ("; ".join(log_lines) if log_lines else "none") + ".",
        "",
    ]
    for name, module, _, _ in STUDIES:
        L += list(module.report_lines(R[name]))
    return L


def write_report(out: Path, R: dict, mode: str, elapsed: float, fmu_name: str, log_lines: list[str]) -> Path:
    path = Path(out) / "report.md"
    path.write_text("\n".join(render(R, mode, elapsed, fmu_name, log_lines)))
    return path


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="out")
    p.add_argument("--full", action="store_true")
    p.add_argument("--mode", choices=("tiny", "quick", "full"), default=None)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--scheduler", default=None)
    a = p.parse_args(argv)
    mode = a.mode or ("full" if a.full else "quick")
    path = run(a.out, mode=mode, workers=a.workers, scheduler=a.scheduler)
    print(f"report written to {path.resolve()}")


if __name__ == "__main__":
    main()
