"""Each scenario driver in a tiny mode, headless, through the FMU; assertions on the numbers.

The thresholds are the paper's statements or the physics-core criteria (issue 2)
at the reduced run lengths of the tiny modes; the quick and full modes are for
``make demo`` and ``python -m scenarios.run_all --full``.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from airfoil_rom.fmu_runner import FMU_LOG_ENV, read_fmu_log  # noqa: E402
from airfoil_rom.sweeps import parallel_map  # noqa: E402
from scenarios import (  # noqa: E402
    common,
    fig04_eigenvalues,
    fig05_lift,
    fig06_flutter,
    fig07_modes,
    fig08_bifurcation,
    fig09_12_lco,
    fig13_eta_k,
    validation,
)
from scenarios.motion import PointTask, run_point  # noqa: E402


@pytest.fixture(autouse=True)
def _fmu(fmu_path):
    return fmu_path


def test_fig04_eigenvalues(tmp_path):
    r = fig04_eigenvalues.run(tmp_path)
    assert fig04_eigenvalues.plot(r, tmp_path) == ["fig04_eigenvalues.png"]
    assert r["checks"] == {"discrete_inside_unit_circle": True, "continuous_left_half_plane": True}
    assert (tmp_path / "fig04_eigenvalues.png").stat().st_size > 10_000
    assert len((tmp_path / "continuous_eigenvalues.csv").read_text().splitlines()) == 201


@pytest.mark.slow  # a minute or more on 2 cores: make test-slow, .ci/run
def test_fig05_lift(tmp_path):
    r = fig05_lift.run(tmp_path, n_k=12)
    fig05_lift.plot(r, tmp_path)
    w = r["worst_at_k_0.5_1.0"]
    assert w["rom"]["amplitude"] < 0.05 and w["rom"]["phase_deg"] < 5.0
    assert w["discrete"]["amplitude"] < 0.02 and w["discrete"]["phase_deg"] < 1.0
    assert (tmp_path / "fig05_errors.png").exists()


def test_fig06_flutter(tmp_path):
    r = fig06_flutter.run(tmp_path, n_speeds=30)
    fig06_flutter.plot(r, tmp_path)
    assert abs(r["rom_vs_paper"]) < 3e-3
    assert abs(r["vg"]["speed"] / r["pk"]["speed"] - 1) < 1e-4
    assert (tmp_path / "root_locus.csv").exists() and (tmp_path / "fig06_flutter.png").exists()


def test_fig07_modes(tmp_path):
    r = fig07_modes.run(tmp_path, t_end=800.0, t_transient=500.0)
    assert (tmp_path / fig07_modes.plot(r, tmp_path)[0]).stat().st_size > 10_000
    assert r["pitch_extreme_difference_deg"] < 0.01  # paper Fig. 7: R = 20 and 30 almost identical
    assert r["R20"]["alpha_max_deg"] > 0.5


def test_fig08_bifurcation_tiny(tmp_path):
    r = fig08_bifurcation.run(tmp_path, mode="tiny", workers=2)
    fig08_bifurcation.plot(r, tmp_path)
    assert r["n_points"] == 6 and len(r["kinds"]) == 6
    rows = np.genfromtxt(
        tmp_path / "classification.csv", delimiter=",", names=True, dtype=None, encoding=None
    )
    amp = rows["alpha_max_deg"]
    # amplitude grows with speed (Fig. 8): the last point's pitch peak exceeds the onset region's
    assert amp[-1] > amp[1] > 0.3
    assert (tmp_path / "continuation_up.csv").exists() and (tmp_path / "fig08_bifurcation.png").exists()


@pytest.mark.slow  # a minute or more on 2 cores: make test-slow, .ci/run
def test_fig09_12_tiny(tmp_path):
    r = fig09_12_lco.run(tmp_path, mode="tiny", workers=2)
    r["figures"] = fig09_12_lco.plot(r, tmp_path)
    chaos = r["cases"]["chaos"]["motion"]
    assert chaos["kind"] == "chaotic" and chaos["lyapunov"] > 1.5e-3  # paper Fig. 12
    lo, hi = r["cases"]["pair3_lo"]["motion"], r["cases"]["pair3_hi"]["motion"]
    assert lo["kind"] == hi["kind"] == "periodic"
    assert abs(lo["lyapunov"]) < 1.5e-3
    assert r["cases"]["onset"]["summary"]["alpha_max_deg"] > 0.5  # an oscillation beyond the freeplay band
    assert r["cases"]["chaos"]["n_section_points"] > 20
    for f in r["figures"]:
        assert (tmp_path / f).exists()


def test_fig13_eta_k_tiny(tmp_path):
    r = fig13_eta_k.run(tmp_path, mode="tiny", workers=2)
    assert (tmp_path / fig13_eta_k.plot(r, tmp_path)[0]).exists()
    c = r["checks"]
    assert c["freeplay_diverges_above_UL"] is True  # paper: divergent above U_L for eta_k = 0
    assert c["combined_bounded_above_UL"] is True
    assert c["amplitude_falls_with_eta_k_above_UL"] is True
    assert c["frequency_falls_with_eta_k_above_UL"] is True  # paper Fig. 13b
    assert c["amplitude_and_frequency_rise_with_speed_above_UL"] is True  # paper Fig. 13a-b
    assert set(c) == {  # every check the scenario computes is asserted here
        "freeplay_diverges_above_UL",
        "combined_bounded_above_UL",
        "amplitude_falls_with_eta_k_above_UL",
        "frequency_falls_with_eta_k_above_UL",
        "amplitude_and_frequency_rise_with_speed_above_UL",
    }


@pytest.mark.slow  # a minute or more on 2 cores: make test-slow, .ci/run
def test_validation_tiny(tmp_path):
    r = validation.run(tmp_path, mode="tiny")
    assert r["cases"]["linear"]["max_rel_error_alpha"] < 1e-8
    for key in ("U/U_L=0.2", "U/U_L=0.3"):
        assert r["cases"][key]["max_error_alpha_deg_vs_solve_ivp"] < 1e-4
        assert r["cases"][key]["extreme_difference_vs_full_deg"] < 0.01
    assert r["cases"]["U/U_L=0.5"]["envelope_difference_deg"] < 0.2
    json.loads((tmp_path / "validation.json").read_text())


def _task(ratio):
    return PointTask(U=ratio * 6.285934233987095, t_end=300.0, t_transient=200.0, dt=0.5)


def _summary(task):
    r = run_point(task)
    return r.summary["alpha_max_deg"], len(r.alpha_peaks)


@pytest.mark.slow  # a minute or more on 2 cores: make test-slow, .ci/run
def test_sweep_is_identical_in_process_pool_and_dask_local_cluster():
    """The scenarios' points (through the FMU) on the library's executor, the one airfoil-rom sweep uses."""
    tasks = [_task(0.3), _task(0.6)]
    serial = parallel_map(_summary, tasks, workers=1, progress=False)
    pool = parallel_map(_summary, tasks, workers=2, progress=False)
    dask = parallel_map(_summary, tasks, workers=2, scheduler="local", progress=False)
    assert serial == pool == dask  # one FMU per worker, reset between points: bit-identical
    assert all(math.isfinite(a) for a, _ in serial)


@pytest.mark.slow  # a minute or more on 2 cores: make test-slow, .ci/run
def test_coupling_tiny(tmp_path, tmp_path_factory):
    import os

    sys.path.insert(0, str(ROOT))
    import build_fmu

    ctl = build_fmu.build_controller(tmp_path_factory.mktemp("ctl"), verbose=False)
    os.environ["AIRFOIL_CONTROLLER_FMU"] = str(ctl)
    from scenarios import coupling

    r = coupling.run(tmp_path, mode="tiny")
    assert coupling.plot(r, tmp_path) == ["coupling.png"]
    # (a) stable above the open-loop U_L, and the co-simulated flutter speed is the sampled loop's
    assert r["at_1.1_U_L"]["open_loop_growth_rate"] > 0 > r["at_1.1_U_L"]["closed_loop_growth_rate"]
    assert abs(r["cosim_vs_sampled_root_locus"]) < 1e-4
    assert abs(r["cosim_vs_continuous_root_locus"]) < 2e-3  # O(dt) sampling effect at dt = 0.05
    # (b) the LCO at U/U_L = 0.5 is reduced
    assert r["lco_0.5"]["reduction"] > 0.5
    # libcosim as master equals the fmpy Jacobi loop
    assert r["libcosim_vs_fmpy_jacobi_max_alpha_difference_deg"] < 1e-8
    # (c) the FMU's gust step equals the state-space export
    assert r["gust_step_fmu_vs_statespace"]["alpha_rel_error"] < 1e-8
    assert r["gust_step_fmu_vs_statespace"]["lift_rel_error"] < 1e-8
    assert (
        r["gust_step_fmu_vs_statespace"]["samples"] == 121
    )  # every sample of tau = 0-60 step 0.5, 0 included


@pytest.mark.slow  # a minute or more on 2 cores: make test-slow, .ci/run
def test_fig05_gust_against_wagner_and_theodorsen(tmp_path):
    r = fig05_lift.run(tmp_path, n_k=6)
    g = r["gust"]
    assert g["wagner_max_error_1_20"]["discrete"] < 0.01 and g["wagner_max_error_1_20"]["rom"] < 0.03
    for key in ("k0.5", "k1.0"):
        assert abs(g[key]["rom"]["amplitude_error"]) < 0.05 and abs(g[key]["rom"]["phase_error_deg"]) < 5


@pytest.mark.slow  # a minute or more on 2 cores: make test-slow, .ci/run
def test_fig05_gust_step_early_time_static_correction_acts_only_at_tau_0(tmp_path):
    """The static correction of Eq. (29) is proportional to dW/dtau' (Eqs. 28-29), so in the harmonic
    response it is a polynomial c1 s + c2 s^2 with no constant or rational part: for a step it acts only
    at tau' = 0. The fit of five frequencies must be exact to rounding (measured residual 7e-15; bound
    1e-10, far below any physical effect, which would show at the 1e-3 level of the lift errors)."""
    r = fig05_lift.run(tmp_path, n_k=4)
    e = r["gust"]["early"]
    assert e["static_correction_fit_residual"] < 1e-10
    v = e["values"]
    # the ROM's spike the report explains: R = 20 well above Wagner at tau' = 0.25 (Wagner 0.529 from the
    # exact function; measured ROM 0.821, i.e. 0.29 above), and within the 0.03 of the tested tau' = 1-20
    # bound only from tau' ~ 1 (measured 0.980; bound 1.05, the report says "after tau' ~ 1")
    rom = "ROM R = 20, no static correction"
    assert v[rom][0] - v["wagner"][0] > 0.2
    assert e["settles_after"][rom] < 1.05
    # more modes do not remove it before tau' = 1 (measured max errors 0.78 at R = 40, 0.42 at R = 80)
    assert e["max_error_0.1_1"]["ROM R = 40"] > 0.1 and e["max_error_0.1_1"]["ROM R = 80"] > 0.1
    header = (tmp_path / "gust_step.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "tau_prime" and "tau" not in header


def test_fmu_messages_go_to_the_log_file_and_not_to_the_console(tmp_path, capfd, monkeypatch):
    """A divergent point (eta_k = 0 above U_L: divergent flutter with pure freeplay, paper Section 6.2)
    ends the FMU's run with fmi2Discard at its 60 deg bound; its message goes to $AIRFOIL_FMU_LOG."""
    log = tmp_path / "fmu.log"
    monkeypatch.setenv(FMU_LOG_ENV, str(log))
    runner = common.airfoil_runner(instance_name="logtest")
    try:
        r = run_point(
            PointTask(U=1.3 * 6.285934233987095, params=(("eta_k", 0.0),), t_end=600.0, t_transient=400.0),
            runner,
        )
    finally:
        runner.close()
    assert r.diverged
    lines = read_fmu_log(log)
    assert len(lines) == 1 and lines[0].startswith("[DISCARD] logtest: doStep stopped: divergent motion")
    out = capfd.readouterr()
    assert "[DISCARD]" not in out.out and "[DISCARD]" not in out.err


def test_fmu_logger_survives_freed_instances_and_prints_without_a_log_file(capfd, monkeypatch):
    """fmpy's message-formatting proxy keeps one logger per process: after an instance is freed
    (and garbage-collected) another instance's message must still reach a live logger (a dangling
    one crashed the next sweep's worker), printed as fmpy prints it when no log file is set."""
    import gc

    monkeypatch.delenv(FMU_LOG_ENV, raising=False)
    common.airfoil_runner(instance_name="first").close()
    gc.collect()
    runner = common.airfoil_runner(instance_name="second")
    try:
        task = PointTask(U=1.3 * 6.285934233987095, params=(("eta_k", 0.0),), t_end=600.0, t_transient=400.0)
        assert run_point(task, runner).diverged
    finally:
        runner.close()
    assert "[DISCARD] doStep stopped: divergent motion" in capfd.readouterr().out


def test_fmu_log_summary_counts_the_expected_divergences():
    from scenarios import run_all

    # hand-made curves (ratio, amplitude, frequency, diverged): 3 of 4 points above U_L diverged
    curves = {"0.0": [(0.5, 1.0, 0.3, False), (1.1, None, None, True), (1.2, None, None, True)]}
    curves["0.0"] += [(1.3, None, None, True), (1.4, 30.0, 0.6, False)]
    R = {"fig13": {"curves": curves}}
    lines = run_all.fmu_log_summary({"fig13": 3, "fig08": 0, "validation": 2}, R, "out/fmu.log")
    assert lines[0].startswith("fig13: eta_k = 0 diverges above U_L at 3 of 4 points, as expected")
    assert "out/fmu.log" in lines[0]
    assert lines[1] == "validation: 2 FMU messages (not expected): see out/fmu.log"
    assert len(lines) == 2  # nothing for a study without messages


def _table_rows(lines):
    """Body rows of the markdown tables in ``lines`` (header and separator lines dropped)."""
    return [
        x
        for i, x in enumerate(lines)
        if x.startswith("|")
        and not x.startswith("|---")
        and not (i + 1 < len(lines) and lines[i + 1].startswith("|---"))
    ]


def test_report_fig06_verdicts_follow_the_papers_printed_digits():
    """Paper: U_L ~ 6.29; reproduced within half a unit of the last digit (6.285-6.295)."""

    def f6(rom, vg):
        e = {"speed": vg, "frequency": 0.52}
        return {
            "rom": {"speed": rom, "frequency": 0.508},
            "rom_vs_paper": rom / 6.29 - 1,
            "vg": e,
            "pk": e,
            "vg_jones": {"speed": 6.2851, "frequency": 0.528},
        }

    rows = _table_rows(fig06_flutter.report_lines(f6(6.2859, 6.2566)))
    assert "**reproduced**" in rows[1] and "**partly**" in rows[2] and "**reproduced**" in rows[4]
    rows = _table_rows(fig06_flutter.report_lines(f6(6.2849, 6.0)))
    assert "**partly**" in rows[1] and "**not reproduced**" in rows[2]


def test_report_fig10_says_the_papers_jumps_are_not_reproduced():
    """Hand-made pairs: a mirror pair (b = -a) with no jump, and a pair on one branch."""
    from scenarios.report import VERDICTS

    def case(ratio, lo, hi, kind="periodic"):
        motion = {"kind": kind, "period": 1, "lyapunov": -1e-5}
        summ = {"alpha_min_deg": lo, "alpha_max_deg": hi}
        return {"ratio": ratio, "motion": motion, "summary": summ, "period_tau": 19.5}

    mirror = {
        "ratios": (0.466, 0.468),
        "kinds": ("periodic", "periodic"),
        "mirror_error_deg": 0.0,
        "amplitude_jump_deg": 0.0,
        "asymmetry_deg": (0.2, -0.2),
    }
    branch = dict(mirror, ratios=(0.648, 0.65), mirror_error_deg=0.8, amplitude_jump_deg=0.016)
    branch["asymmetry_deg"] = (0.43, 0.43)
    f9 = {
        "paper": {"0.143": "LCO", "0.35": "quasi-periodic", "0.5": "chaotic"},
        "cases": {
            "onset": case(0.143, -0.59, 0.59),
            "pair0_lo": case(0.466, -1.3, 1.1),
            "pair0_hi": case(0.468, -1.1, 1.3),
            "pair1_lo": case(0.648, -1.36, 1.79),
            "pair1_hi": case(0.65, -1.37, 1.80),
        },
        "pairs": [mirror, branch],
    }
    L = fig09_12_lco.report_lines(f9)
    rows = _table_rows(L)
    assert all(any(f"**{v}**" in r for v in VERDICTS) for r in rows)
    assert "**reproduced**" in rows[0]  # onset: periodic as the paper's LCO
    pair_rows = [r for r in rows if r.startswith("| 0.")]
    assert "**partly**" in pair_rows[0] and "mirror" in pair_rows[0]
    assert "**not reproduced**" in pair_rows[1]
    text = "\n".join(L)
    assert "the paper's amplitude jumps are not reproduced" in text
    assert "+0.0000 deg to +0.0160 deg" in text and "1 of the 2 pairs are not mirror images" in text


def test_controller_fmu_validates_and_reports_bad_gains(tmp_path_factory):
    from fmpy.fmi1 import FMICallException
    from fmpy.validation import validate_fmu

    from airfoil_rom.fmu_runner import FmuInstance

    sys.path.insert(0, str(ROOT))
    import build_fmu

    path = build_fmu.build_controller(tmp_path_factory.mktemp("ctl2"), verbose=False)
    assert validate_fmu(str(path)) == []
    f = FmuInstance(path, "ok")
    f.start()
    f.set(alpha=0.1, alphadot=-0.2)
    # the PDGains law with the defaults k_alpha = 0.5, k_alphadot = 0.2
    assert f.get_real("moment_ext")[0] == pytest.approx(-(0.5 * 0.1 - 0.2 * 0.2), rel=1e-15)
    f.close()
    f = FmuInstance(path, "bad")
    f.setup()
    f.set(k_alpha=float("nan"))
    with pytest.raises(FMICallException, match="status 3"):
        f.fmu.exitInitializationMode()
    f.close()


def test_coupling_zero_crossing_is_exact_for_a_linear_rate_and_refuses_no_sign_change():
    from scenarios import coupling

    # rate = 2 (U - 7.9): the zero is 7.9 whichever bracket is used (linear interpolation is exact)
    speeds = [7.7, 7.8, 8.0, 8.1]
    assert coupling._zero_crossing(speeds, [2 * (u - 7.9) for u in speeds]) == pytest.approx(7.9, rel=1e-15)
    with pytest.raises(RuntimeError, match="do not change sign"):
        coupling._zero_crossing([1.0, 2.0], [0.1, 0.2])


def test_report_verdict_refuses_an_unknown_kind():
    from scenarios.report import verdict

    assert verdict("partly", "why") == "**partly**: why"
    with pytest.raises(ValueError, match="verdict must be one of"):
        verdict("ok", "why")


def test_every_study_computes_plots_and_reports_apart_and_run_all_only_orchestrates():
    """Issue 21 section 4: each scenario has run (data), plot (figures), report_lines (verdicts)
    and main; run_all renders no study's verdicts itself (its report is their report_lines)."""
    import inspect

    from scenarios import run_all

    for name, module, _, _ in run_all.STUDIES:
        for fn in ("run", "plot", "report_lines", "main"):
            assert callable(getattr(module, fn, None)), (name, fn)
        assert "plot" not in inspect.signature(module.run).parameters, name
    assert "verdict(" not in inspect.getsource(run_all)


@pytest.mark.slow  # every study twice in tiny mode, about a minute on 2 cores
def test_run_all_side_by_side_equals_one_after_the_other(tmp_path):
    """The studies on a pool of two processes give the results of the sequential run (consistency:
    two schedules of the same code), every value but the measured timings; the FMU log the same lines."""
    import json

    from scenarios import run_all

    paths = {w: run_all.run(tmp_path / f"w{w}", mode="tiny", workers=w) for w in (1, 2)}
    res = {w: json.loads((p.parent / "results.json").read_text()) for w, p in paths.items()}

    measured = ("time", "elapsed", "cost_per")  # wall-clock figures, not results

    def strip(x):
        if isinstance(x, dict):
            return {k: strip(v) for k, v in x.items() if not any(t in k for t in measured)}
        return [strip(v) for v in x] if isinstance(x, list) else x

    assert strip(res[1]) == strip(res[2])
    logs = {w: sorted((p.parent / "fmu.log").read_text().splitlines()) for w, p in paths.items()}
    assert logs[1] == logs[2]
