"""The CLI on bad input and off the paper's path: one-line errors naming the option and its range,
exit codes, no traceback, options checked as the FMU checks its parameters.

Most cases run the CLI as a subprocess (``python -m airfoil_rom.cli``), as a user does; the
cases that need to replace a library function run ``main`` in-process.
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import tracemalloc
from importlib.metadata import version

import numpy as np
import pytest
from cli_support import run_cli

import airfoil_rom
from airfoil_rom import cli, vg_method
from airfoil_rom.cli import simulate as simulate_command
from airfoil_rom.cosim.spec import parameter_defaults, validate_parameters


def run(*argv, env=None, timeout=300):
    """Run the CLI; assert that it printed no traceback; return the completed process."""
    return run_cli(*argv, env=env, timeout=timeout)


def run_here(capsys, *argv):
    """Run ``main`` in this process (for cases beyond the subprocess ones): (code, stdout, stderr)."""
    code = cli.main(list(argv))
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err, cap.err
    return subprocess.CompletedProcess(argv, code, cap.out, cap.err)


def error_line(p) -> str:
    """The single ``airfoil-rom: error:`` line of stderr."""
    lines = [ln for ln in p.stderr.splitlines() if ln.startswith("airfoil-rom: error:")]
    assert len(lines) == 1, p.stderr
    return lines[0]


# --------------------------------------------------------------------------- flutter
def _failing_jones(monkeypatch):
    """V-g with Jones' C(k) fails as it did for omega_h/omega_alpha = 0.4 and 0.6 (before the
    classical solvers were made robust); the other methods are the library's."""
    vg = vg_method.vg_flutter

    def vg_patched(section, C):
        if C == "jones":
            raise airfoil_rom.NoFlutterCrossing("no V-g flutter crossing found for k in (2.0, 0.005)")
        return vg(section, C)

    monkeypatch.setattr(vg_method, "vg_flutter", vg_patched)


def test_flutter_method_without_crossing_prints_null_and_reason_and_the_others_json(monkeypatch, capsys):
    _failing_jones(monkeypatch)
    assert cli.main(["flutter", "--json"]) == cli.errors.EXIT_NO_RESULT == 3
    cap = capsys.readouterr()
    out = json.loads(cap.out)
    assert out["vg_jones"] is None
    assert "no V-g flutter crossing" in out["reasons"]["vg_jones"]
    assert set(out["reasons"]) == {"vg_jones"}
    # the other methods still give their results: the ROM the paper's U_L = 6.29 (Zhao & Hu 2004,
    # Section 6.1) to the 3e-3 of tests/test_cli.py::test_flutter_json; V-g and p-k with the same
    # exact C(k) solve the same equation at g = Re p = 0, so they agree (1e-4 as in that test)
    assert abs(out["rom"]["speed"] / 6.29 - 1) < 3e-3, out["rom"]
    assert abs(out["vg"]["speed"] - out["pk"]["speed"]) < 1e-4 * out["vg"]["speed"]
    assert "V-g Jones" in cap.err and cap.err.count("\n") == 1


def test_flutter_method_without_crossing_prints_none_and_reason_in_text(monkeypatch, capsys):
    _failing_jones(monkeypatch)
    assert cli.main(["flutter"]) == 3
    lines = capsys.readouterr().out.splitlines()
    jones = [ln for ln in lines if ln.startswith("V-g Jones")]
    assert len(jones) == 1 and "none" in jones[0] and "no V-g flutter crossing" in jones[0]
    for name in ("ROM root locus", "V-g exact C(k)", "p-k exact C(k)"):
        (ln,) = [x for x in lines if x.startswith(name)]
        assert "U_F = " in ln


def test_flutter_section_without_flutter_gives_null_for_every_method_and_exit_3():
    # mass centre ahead of the elastic axis (x_alpha < 0) with the elastic axis at the
    # quarter chord: a mass-balanced section, which has no bending-torsion flutter
    p = run("flutter", "--x-alpha", "-0.2", "--json")
    assert p.returncode == 3
    out = json.loads(p.stdout)
    for key in ("rom", "vg", "pk", "vg_jones"):
        assert out[key] is None and out["reasons"][key]
    assert error_line(p).startswith("airfoil-rom: error: no result from")


@pytest.mark.parametrize("ratio", ["0.4", "0.6"])
def test_flutter_off_the_paper_omega_ratio_never_tracebacks(ratio):
    p = run("flutter", "--omega-ratio", ratio, "--json")
    assert p.returncode in (0, 3), p.stderr
    out = json.loads(p.stdout)
    for key in ("rom", "vg", "pk", "vg_jones"):
        assert out[key] is None and key in out["reasons"] or out[key]["speed"] > 0
    assert p.returncode == (3 if out["reasons"] else 0)


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--u-min", "10", "--u-max", "1"], "--u-min, --u-max and --n-speeds set the speeds of --save-locus"),
        (["--n-speeds", "0"], "--u-min, --u-max and --n-speeds set the speeds of --save-locus"),
        (["--save-locus", "LOCUS", "--u-min", "10", "--u-max", "1"], "--u-min 10 must be below --u-max 1"),
        (["--save-locus", "LOCUS", "--n-speeds", "0"], "--n-speeds 0 is outside its valid range [2, 1e+04]"),
    ],
)
def test_flutter_locus_options_are_checked(tmp_path, argv, needle):
    argv = [a.replace("LOCUS", str(tmp_path / "l.csv")) for a in argv]
    p = run("flutter", *argv)
    assert p.returncode == 2 and p.stdout == ""
    assert needle in error_line(p)
    assert not (tmp_path / "l.csv").exists()


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--save-locus", "LOCUS", "--u-min", "-1"], "--u-min -1 is outside its valid range (0, 1000]"),
        (["--save-locus", "LOCUS", "--u-max", "2000"], "--u-max 2000 is outside its valid range (0, 1000]"),
        (
            ["--save-locus", "/nonexistent/dir/locus.csv"],
            "--save-locus /nonexistent/dir/locus.csv: the folder",
        ),
    ],
)
def test_flutter_locus_range_is_the_fmus_range_of_U(capsys, tmp_path, argv, needle):
    argv = [a.replace("LOCUS", str(tmp_path / "l.csv")) for a in argv]
    p = run_here(capsys, "flutter", *argv)
    assert p.returncode == 2 and p.stdout == ""
    assert needle in error_line(p)


def test_flutter_save_locus_writes_the_requested_speeds(capsys, tmp_path):
    f = tmp_path / "l.csv"
    p = run_here(capsys, "flutter", "--save-locus", str(f), "--u-min", "1", "--u-max", "7", "--n-speeds", "4")
    assert p.returncode == 0
    U = [float(r[0]) for r in list(csv.reader(f.open()))[1:]]
    assert U == [1.0, 3.0, 5.0, 7.0]


# --------------------------------------------------------------------------- FMU ranges
#: (CLI argv, FMU parameter and its value in the FMU's unit, range in the CLI's unit)
FMU_CASES = [
    (["simulate", "--alpha0-deg", "90"], ("alpha0", math.radians(90)), "--alpha0-deg 90", "[-60, 60] deg"),
    (["simulate", "--h0", "1e6"], ("h0", 1e6), "--h0 1e+06", "[-100, 100]"),
    (
        ["simulate", "--freeplay-deg", "40"],
        ("alpha_s", math.radians(40)),
        "--freeplay-deg 40",
        "[0, 28.65] deg",
    ),
    (["simulate", "--max-step", "11"], ("max_step", 11.0), "--max-step 11", "(0, 10]"),
    (["simulate", "--speed", "2000"], ("U", 2000.0), "--speed 2000", "(0, 1000]"),
    (["lco", "--speed", "2000"], ("U", 2000.0), "--speed 2000", "(0, 1000]"),
    (["simulate", "--eta-k", "-1"], ("eta_k", -1.0), "--eta-k -1", "[0, 1e+06]"),
    (["flutter", "--mu", "0"], ("mu", 0.0), "--mu 0", "(0, inf)"),
    (["flutter", "--a", "1"], ("a", 1.0), "--a 1", "(-1, 1)"),
    (["flutter", "--relaxation", "1"], ("relaxation", 1.0), "--relaxation 1", "[0, 1)"),
    (["eigenvalues", "--n-wake", "4001"], ("n_wake", 4001), "--n-wake 4001", "[2, 4000]"),
    (["eigenvalues", "--n-chord", "1"], ("n_chord", 1), "--n-chord 1", "[2, 400]"),
    (["lift", "--modes", "-1"], ("n_modes", -1), "--modes -1", "[0, 4000]"),
]


@pytest.mark.parametrize("argv, fmu, flag, rng", FMU_CASES, ids=[c[2] for c in FMU_CASES])
def test_cli_refuses_what_the_fmu_refuses_naming_option_and_range_in_its_unit(capsys, argv, fmu, flag, rng):
    # the FMU's own check refuses the same value, naming its parameter
    values = parameter_defaults(U=1.0)
    values[fmu[0]] = fmu[1]
    with pytest.raises(ValueError, match=fmu[0]):
        validate_parameters(values)
    # the three cases found by users run as a user runs them; the others in this process
    p = run(*argv) if FMU_CASES.index((argv, fmu, flag, rng)) < 3 else run_here(capsys, *argv)
    assert p.returncode == 2 and p.stdout == ""
    assert error_line(p).startswith(f"airfoil-rom: error: {flag} is outside its valid range {rng}")


@pytest.mark.parametrize(
    "flag, inside, outside",
    [("--alpha0-deg", 60.0, 60.001), ("--freeplay-deg", math.degrees(0.5), math.degrees(0.5) + 1e-6)],
)
def test_angle_limits_in_degrees_are_the_fmus_radian_limits(capsys, flag, inside, outside):
    """The boundary itself passes and just beyond is refused, as in the FMU (the run stops at its
    time-grid check, a usage error after the model's options were accepted)."""
    p = run_here(capsys, "simulate", flag, repr(inside), "--tau-end", "0.1", "--transient", "0.09")
    assert "outside its valid range" not in p.stderr
    p = run_here(capsys, "simulate", flag, repr(outside))
    assert p.returncode == 2 and "outside its valid range" in error_line(p) and " deg" in error_line(p)


def test_transient_must_lie_inside_the_run(capsys):
    p = run("simulate", "--transient", "-1")
    assert p.returncode == 2
    assert "--transient -1 is outside its valid range [0, 2000)" in error_line(p)
    p = run_here(capsys, "simulate", "--tau-end", "100", "--transient", "100")
    assert p.returncode == 2 and "--transient 100 is outside its valid range [0, 100)" in error_line(p)


def test_bad_mode_count_keeps_the_librarys_advice():
    p = run("simulate", "--modes", "3")
    assert p.returncode == 2
    assert "--modes 3: n_modes = 3 splits a complex-conjugate pair" in error_line(p)


# --------------------------------------------------------------------------- options per subcommand
@pytest.mark.parametrize(
    "argv, refused",
    [
        (["lift", "--eta-k", "50", "--mu", "5"], "--eta-k 50 --mu 5"),
        (["eigenvalues", "--eta-k", "3"], "--eta-k 3"),
        (["eigenvalues", "--no-static-correction"], "--no-static-correction"),
        (["lift", "--no-static-correction"], "--no-static-correction"),
        (["statespace", "--speed", "2", "--out", "x.npz", "--freeplay-deg", "1"], "--freeplay-deg 1"),
        (["flutter", "--alpha0-deg", "3"], "--alpha0-deg 3"),
    ],
)
def test_options_without_effect_are_refused(capsys, argv, refused):
    p = run(*argv) if argv[0] in ("lift", "eigenvalues") and "--eta-k" in argv else run_here(capsys, *argv)
    assert p.returncode == 2 and p.stdout == ""
    assert f"airfoil-rom: error: {argv[0]} does not take {refused}:" in error_line(p)


def test_every_option_has_help_with_its_default_and_every_command_a_description():
    parser = cli.parser()
    (sub,) = [a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction"]
    assert set(sub.choices) == {
        "flutter",
        "lift",
        "eigenvalues",
        "simulate",
        "statespace",
        "lco",
        "continuation",
        "sweep",
        "cache",
    }
    top = parser.format_help()
    for name in sub.choices:
        assert name in top
    for markup in ("``", ":func:", ":class:", ".. "):
        assert markup not in top
    commands = list(sub.choices.items())
    for name, p in list(commands):  # a command with sub-commands of its own (sweep QUANTITY): those too
        for a in p._actions:
            if a.__class__.__name__ == "_SubParsersAction":
                commands += [(f"{name} {q}", qp) for q, qp in a.choices.items()]
    for name, p in commands:
        assert p.description, name
        for a in p._actions:
            if a.dest == "help":
                continue
            assert a.help and ("default" in a.help or a.required), (name, a.option_strings, a.help)
    # lift keeps one of the two static-correction switches
    flags = {f for a in sub.choices["lift"]._actions for f in a.option_strings}
    assert "--with-static-correction" in flags and "--no-static-correction" not in flags


def test_version_is_the_distributions():
    p = run("--version")
    assert p.returncode == 0
    assert p.stdout.strip() == f"airfoil-rom {version('airfoil-rom-fmu')}"


# --------------------------------------------------------------------------- simulate
def test_simulate_tau_end_1e9_is_refused_up_front_with_the_memory_limit(capsys):
    p = run("simulate", "--tau-end", "1e9")
    assert p.returncode == 2 and p.stdout == ""
    line = error_line(p)
    assert "--tau-end 1e+09" in line and f"the limit is {simulate_command.MAX_WINDOW_SAMPLES:.4g}" in line
    p = run_here(capsys, "simulate", "--tau-end", "2e9")
    assert p.returncode == 2 and "--tau-end 2e+09 is outside its valid range (0, 1e+09]" in error_line(p)


def test_simulate_streams_the_history_in_bounded_memory(tmp_path, capsys):
    """The peak memory of a run does not grow with its length. From tau_end = 400 to 1600 at
    dt_out 0.1 the history grows by 12000 samples of a 24-state system: holding it and its
    derivative, as the library's simulate does, would add 2 x 12000 x 24 x 8 B = 4.6 MB to the
    peak. The CLI streams the CSV in pieces of 1024 rows (the library's simulate_chunks) and keeps
    only the 101 samples after the transient, so the peaks (traced by tracemalloc) differ by
    less than 0.5 MB (measured: 1.77 MB at tau_end = 400, 1.78 MB at 1600)."""
    cli.main(["simulate", "--tau-end", "10", "--json"])  # lattice and ROM built and cached
    capsys.readouterr()
    peaks = []
    for tau_end in (400, 1600):
        f = tmp_path / f"run{tau_end}.csv"
        argv = ["simulate", "--tau-end", str(tau_end), "--transient", str(tau_end - 10), "--csv", str(f)]
        tracemalloc.start()
        try:
            code = cli.main([*argv, "--json"])
            peaks.append(tracemalloc.get_traced_memory()[1])
        finally:
            tracemalloc.stop()
        assert code == 0
        out = json.loads(capsys.readouterr().out)
        assert out["tau_from"] == pytest.approx(tau_end - 10) and out["tau_to"] == pytest.approx(tau_end)
        with f.open() as fh:
            assert sum(1 for _ in fh) == 10 * tau_end + 2
    assert peaks[1] - peaks[0] < 0.5e6, f"peak traced memory {peaks[0] / 1e6:.2f} -> {peaks[1] / 1e6:.2f} MB"


def test_simulate_dt_out_coarser_than_an_eighth_of_the_shortest_period_is_refused(capsys):
    """The shortest in-vacuo period of the paper's section, written independently from Lagrange's
    equations of the typical section per unit m b^2: M = [[1, x_a], [x_a, r_a^2]],
    K = diag(omega_h^2, r_a^2) in units of omega_alpha, det(K - w^2 M) = 0 (w = 1.1606, T = 5.414)."""
    xa, ra2, wh = 0.25, 0.25, 0.2
    # (1 - x_a^2/r_a^2) r_a^2 w^4 - (wh^2 r_a^2 + r_a^2) w^2 + wh^2 r_a^2 = 0
    A, B, C = ra2 - xa**2, -(wh**2 * ra2 + ra2), wh**2 * ra2
    w_max = math.sqrt((-B + math.sqrt(B * B - 4 * A * C)) / (2 * A))
    dt_max = 2 * math.pi / w_max / 8
    p = run("simulate", "--dt-out", "20")
    assert p.returncode == 2 and p.stdout == ""
    line = error_line(p)
    assert f"--dt-out 20 is outside its valid range (0, {dt_max:.4g}]" in line
    assert "samples per shortest structural period" in line
    # just inside the limit is accepted (a short run: 20 output steps)
    dt = float(f"{dt_max * 0.999:.6g}")
    p = run_here(capsys, "simulate", "--dt-out", repr(dt), "--tau-end", repr(20 * dt), "--json")
    assert p.returncode == 0, p.stderr
    p = run_here(capsys, "simulate", "--dt-out", repr(dt_max * 1.001), "--tau-end", repr(20 * dt_max * 1.001))
    assert p.returncode == 2 and "--dt-out" in error_line(p)


def test_simulate_tau_end_not_a_multiple_of_dt_out_is_refused():
    p = run("simulate", "--tau-end", "1", "--dt-out", "0.4")
    assert p.returncode == 2 and "--tau-end 1 must be a whole multiple of --dt-out 0.4" in error_line(p)


def test_divergent_simulate_exits_4_and_writes_the_csv_up_to_the_divergence(tmp_path):
    """Pure freeplay (eta_k = 0) above the linear flutter speed: outside the band the system is
    the linear one, unstable at 1.2 U_L, so the motion grows until |alpha| passes 60 deg."""
    f = tmp_path / "div.csv"
    p = run("simulate", "--eta-k", "0", "--speed-ratio", "1.2", "--tau-end", "100", "--csv", str(f), "--json")
    assert p.returncode == 4
    out = json.loads(p.stdout)
    assert out["diverged"] is True and "divergent motion" in out["message"]
    assert "divergent motion" in error_line(p) and str(f) in error_line(p)
    with f.open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == list(simulate_command.CSV_HEADER)
    tau = np.array([float(r[0]) for r in rows[1:]])
    alpha = np.array([float(r[2]) for r in rows[1:]])
    # every output up to the divergence, and none after
    assert np.allclose(np.diff(tau), 0.1) and tau[0] == 0.0
    assert tau[-1] == pytest.approx(out["tau_reached"], abs=1e-9) and tau[-1] < 100
    assert np.abs(alpha).max() <= math.radians(60) < 1.5 * np.abs(alpha).max()


def test_simulate_with_speed_prints_U_L_speed_ratio_and_units(capsys):
    p = run("simulate", "--speed", "2.0", "--tau-end", "20", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    UL = airfoil_rom.flutter_speed().speed  # the same root locus: a consistency check
    assert out["U_L"] == pytest.approx(UL, rel=1e-12)
    assert out["speed_ratio"] == pytest.approx(2.0 / UL, rel=1e-12)
    assert out["units"]["dominant_frequency"] == "omega/omega_alpha"
    assert out["units"]["alpha_max_deg"] == "deg"
    p = run_here(capsys, "simulate", "--speed", "2.0", "--tau-end", "20")
    assert "None" not in p.stdout and "U_L (U_inf/(b omega_alpha)): 6.28" in p.stdout
    assert "dominant_frequency (omega/omega_alpha): " in p.stdout


# --------------------------------------------------------------------------- lift
def test_lift_beyond_the_lattice_nyquist_limit_is_refused(capsys):
    """M = 40: an element is 2/40 semichords; k = 100 has wavelength 2 pi/100 = 0.063, i.e.
    pi M/k = 1.26 elements: fewer than the 2 a sampled wave needs (Nyquist)."""
    p = run("lift", "--k", "100")
    assert p.returncode == 2 and p.stdout == ""
    line = error_line(p)
    assert f"--k 100 is outside its valid range [0, {math.pi * 40 / 2:.4g}]" in line
    assert "1.26" in line and "elements" in line
    # a finer lattice resolves more: M = 80 moves the limit to pi 80/2
    p = run_here(capsys, "lift", "--k", "130", "--n-chord", "80")
    assert p.returncode == 2 and f"[0, {math.pi * 80 / 2:.4g}]" in error_line(p)


def test_lift_warns_below_ten_elements_per_wavelength(capsys):
    p = run("lift", "--k", "20", "--json")  # pi 40/20 = 6.3 elements per wavelength
    assert p.returncode == 0
    out = json.loads(p.stdout)
    assert out["elements_per_wavelength"] == pytest.approx(math.pi * 40 / 20)
    assert len(out["warnings"]) == 1 and "6.28 lattice elements per wake wavelength" in out["warnings"][0]
    assert "airfoil-rom: warning: --k 20" in p.stderr
    p = run_here(capsys, "lift", "--k", "0.5", "--json")  # 251 elements: no warning
    assert p.returncode == 0 and p.stderr == "" and "warnings" not in json.loads(p.stdout)


# --------------------------------------------------------------------------- slow lattices
def test_slow_lattice_build_shows_progress():
    p = run("eigenvalues", "--n-wake", "500", "--modes", "19", env={"AIRFOIL_ROM_CACHE": "off"})
    assert p.returncode == 0, p.stderr
    assert "airfoil-rom: building the lattice basis for n_chord = 40, n_wake = 500" in p.stderr
    assert "lattice basis built in" in p.stderr
    assert "500 discrete eigenvalues" in p.stdout


# --------------------------------------------------------------------------- the top-level handler
@pytest.mark.parametrize(
    "exc, code, needle",
    [
        (ZeroDivisionError("float division by zero"), 1, "internal error: ZeroDivisionError: float division"),
        (MemoryError("Unable to allocate 224. GiB"), 1, "out of memory (Unable to allocate 224. GiB)"),
        (ValueError("x = 2 is outside\nits valid range [0, 1]"), 2, "x = 2 is outside its valid range"),
        (OSError(28, "No space left on device"), 1, "No space left on device"),
    ],
)
def test_any_exception_becomes_one_line_and_an_exit_code(monkeypatch, capsys, exc, code, needle):
    def boom(args):
        raise exc

    monkeypatch.setattr(cli.eigenvalues, "run", boom)
    assert cli.main(["eigenvalues"]) == code
    cap = capsys.readouterr()
    assert cap.out == ""
    assert cap.err.count("\n") == 1 and cap.err.startswith("airfoil-rom: error: ") and needle in cap.err


def test_usage_errors_exit_2():
    p = run("bogus")
    assert p.returncode == 2
    p = run("simulate", "--tau-end", "abc")
    assert p.returncode == 2 and "--tau-end" in p.stderr


@pytest.mark.parametrize("cmd", ["simulate", "statespace"])
def test_speed_ratio_for_a_section_without_flutter_exits_3(capsys, tmp_path, cmd):
    # the mass-balanced section of test_flutter_section_without_flutter_gives_null_for_every_method...
    extra = ["--out", str(tmp_path / "ss.npz")] if cmd == "statespace" else ["--tau-end", "10"]
    p = run_here(capsys, cmd, "--x-alpha", "-0.2", "--speed-ratio", "0.5", *extra)
    assert p.returncode == 3 and p.stdout == ""
    assert "--speed-ratio needs the linear flutter speed U_L" in error_line(p) and "--speed" in error_line(p)
    assert not (tmp_path / "ss.npz").exists()


def test_python_warnings_are_one_line(monkeypatch, capsys):
    import warnings

    def warn(args):
        warnings.warn("overflow encountered in multiply\nsecond line", RuntimeWarning, stacklevel=1)
        print('{"ok": 1}')
        return 0

    monkeypatch.setattr(cli.eigenvalues, "run", warn)
    assert cli.main(["eigenvalues", "--json"]) == 0
    err = capsys.readouterr().err
    assert err == "airfoil-rom: warning: RuntimeWarning: overflow encountered in multiply second line\n"
