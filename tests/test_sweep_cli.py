"""``airfoil-rom sweep`` in a subprocess: the same file on every executor, each row equal to the
single-point command, resumable after a kill, no point lost with a killed worker, bad grids
refused before computing, the FMU path.

The sweep command runs as ``airfoil-rom sweep``; the single-point references run as
``airfoil-rom simulate|flutter|lco``.
"""

from __future__ import annotations

import json
import math
import re
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

import airfoil_rom as ar

AIRFOIL_ROM = str(Path(sys.executable).with_name("airfoil-rom"))
SWEEP = [AIRFOIL_ROM, "sweep"]
#: the grid of the identity tests: 8 points across Fig. 8, tau = 600
GRID = ("--speed-ratio", "0.1:0.8:8")
RUN = ("--tau-end", "600", "--lyapunov-tau", "0", "--no-progress")
#: the kill tests' points must outlast the kill: 12 points of tau = 20000 (about 0.5 s each here)
LONG_GRID = ("--speed-ratio", "0.1:0.8:12")
LONG_RUN = ("--tau-end", "20000", "--lyapunov-tau", "0", "--no-progress", "--no-plot")


def sweep(*args, cwd, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run([*SWEEP, *args], cwd=cwd, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> str:
    """The 8-point lco sweep straight through in one process (workers = 1): the file every other
    way of running it must reproduce byte for byte."""
    d = tmp_path_factory.mktemp("reference")
    p = sweep("lco", *GRID, *RUN, "--out", "ref.csv", "--no-plot", cwd=d)
    assert p.returncode == 0, p.stderr
    return (d / "ref.csv").read_text()


@pytest.fixture(scope="module")
def long_reference(tmp_path_factory) -> str:
    """The kill tests' sweep straight through in one process."""
    d = tmp_path_factory.mktemp("long_reference")
    p = sweep("lco", *LONG_GRID, *LONG_RUN, "--out", "ref.csv", cwd=d)
    assert p.returncode == 0, p.stderr
    return (d / "ref.csv").read_text()


def _rows(text: str) -> int:
    return max(0, text.count("\n") - 1)


@pytest.mark.slow  # a minute or more on 2 cores: make test-slow, .ci/run
def test_a_pool_of_two_and_a_local_dask_cluster_give_the_same_file(reference, tmp_path):
    for how in (("--workers", "2"), ("--scheduler", "local", "--workers", "2")):
        p = sweep("lco", *GRID, *RUN, "--out", "s.csv", *how, cwd=tmp_path)
        assert p.returncode == 0, p.stderr
        assert (tmp_path / "s.csv").read_text() == reference, how
        units = json.loads((tmp_path / "s.json").read_text())["units"]
        assert units["alpha_max_deg"].startswith("deg") and units["speed_ratio"] == "U/U_L"
        assert (tmp_path / "s.png").stat().st_size > 10_000  # the bifurcation diagram
        for f in ("s.csv", "s.json", "s.png"):
            (tmp_path / f).unlink()


def test_each_row_equals_the_single_point_simulate_command(reference):
    """The reference for each row: ``airfoil-rom simulate`` at that point, same run settings;
    extremes to 1e-12 deg (both run airfoil_rom.simulate's integrator and response_summary on
    the same samples, so they agree to rounding)."""
    import csv
    import io

    rows = list(csv.DictReader(io.StringIO(reference)))
    for row in (rows[0], rows[3], rows[7]):
        p = subprocess.run(
            [AIRFOIL_ROM, "simulate", "--speed-ratio", row["speed_ratio"], "--tau-end", "600", "--json"],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert p.returncode == 0, p.stderr
        single = json.loads(p.stdout)
        for key in ("alpha_min_deg", "alpha_max_deg"):
            assert abs(float(row[key]) - single[key]) <= 1e-12, (row["speed_ratio"], key)
        for key in ("h_min", "h_max", "dominant_frequency", "U", "U_L"):
            assert float(row[key]) == pytest.approx(single[key], rel=1e-12, abs=1e-15), key
        assert int(row["n_alpha_maxima"]) == single["n_alpha_maxima"]


@pytest.mark.slow  # seconds to a minute on 2 cores: make test-slow, .ci/run
def test_a_flutter_sweep_over_three_sections_equals_the_flutter_command(tmp_path):
    p = sweep(
        "flutter", "--mu", "20,50", "--x-alpha", "0.1,0.25", "--out", "f.csv", "--no-progress", cwd=tmp_path
    )
    assert p.returncode == 0, p.stderr
    import csv

    rows = list(csv.DictReader((tmp_path / "f.csv").open()))
    assert (tmp_path / "f.png").exists()  # the flutter boundary over (mu, x_alpha)
    for row in rows[:3]:
        q = subprocess.run(
            [AIRFOIL_ROM, "flutter", "--mu", row["mu"], "--x-alpha", row["x_alpha"], "--json"],
            capture_output=True,
            text=True,
            timeout=120,
        )
        single = json.loads(q.stdout)
        for m in ("rom", "vg", "pk", "vg_jones"):  # the same library calls: equal to the bit
            assert float(row[f"{m}_speed"]) == single[m]["speed"], (row["mu"], m)
            assert float(row[f"{m}_frequency"]) == single[m]["frequency"], (row["mu"], m)


def test_an_orbit_row_equals_the_lco_command(tmp_path):
    p = sweep("orbit", "--speed-ratio", "0.3,0.7", "--out", "o.csv", "--no-progress", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    import csv

    row = list(csv.DictReader((tmp_path / "o.csv").open()))[1]
    q = subprocess.run(
        [AIRFOIL_ROM, "lco", "--speed-ratio", "0.7", "--json"], capture_output=True, text=True, timeout=300
    )
    single = json.loads(q.stdout)
    for key in ("period", "alpha_min_deg", "alpha_max_deg", "h_min", "h_max"):
        assert float(row[key]) == single[key], key
    assert (row["stable"] == "True") == single["stable"]


def _wait_for_rows(path: Path, n: int, proc, limit: float = 120.0) -> int:
    t0 = time.monotonic()
    while time.monotonic() - t0 < limit:
        if path.exists() and _rows(path.read_text()) >= n:
            return _rows(path.read_text())
        if proc.poll() is not None:
            raise AssertionError(f"the sweep ended before {n} rows: {proc.stderr.read()}")
        time.sleep(0.02)
    raise AssertionError(f"no {n} rows after {limit} s")


def test_a_sweep_killed_partway_and_run_again_gives_the_same_file(long_reference, tmp_path):
    out = tmp_path / "k.csv"
    proc = subprocess.Popen(
        [*SWEEP, "lco", *LONG_GRID, *LONG_RUN, "--out", "k.csv"],
        cwd=tmp_path,
        stderr=subprocess.PIPE,
        text=True,
    )
    _wait_for_rows(out, 2, proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    kept = _rows(out.read_text())
    assert 2 <= kept < 12  # killed partway
    p = sweep("lco", *LONG_GRID, *LONG_RUN, "--out", "k.csv", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert out.read_text() == long_reference


def _workers(pid: int, dask: bool) -> list:
    import psutil

    kids = psutil.Process(pid).children(recursive=True)
    if dask:
        return [k for k in kids if "spawn_main" in " ".join(k.cmdline())]
    return [k for k in kids if "resource_tracker" not in " ".join(k.cmdline())]


@pytest.mark.slow  # seconds to a minute on 2 cores: make test-slow, .ci/run
@pytest.mark.parametrize(
    "how",
    [pytest.param(("--scheduler", "local", "--workers", "2"), marks=pytest.mark.slow), ("--workers", "2")],
)
def test_a_worker_killed_mid_sweep_loses_no_point(long_reference, tmp_path, how):
    """Dask reschedules the points of a lost worker (its nanny starts another); the process pool
    is replaced and the unfinished points resubmitted."""
    out = tmp_path / "w.csv"
    proc = subprocess.Popen(
        [*SWEEP, "lco", *LONG_GRID, *LONG_RUN, "--out", "w.csv", *how],
        cwd=tmp_path,
        stderr=subprocess.PIPE,
        text=True,
    )
    _wait_for_rows(out, 1, proc)
    victims = _workers(proc.pid, dask="local" in how)
    assert victims, "no worker process found"
    victims[0].kill()
    killed_at = _rows(out.read_text())
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert killed_at < 12  # the kill came before the end
    assert out.read_text() == long_reference


@pytest.mark.parametrize(
    "args, words",
    [
        (("lco", "--speed-ratio", "0.5:0.5:3"), "--speed-ratio: 0.5:0.5:3 is an empty range"),
        (("lco", "--speed-ratio", "0.1:0.8:0"), "the count of 0.1:0.8:0 is 0"),
        (("lco", "--freeplay-deg", "0.5,,1"), "--freeplay-deg: '0.5,,1' has an empty item"),
        (("lco", "--mu", "0,100"), "--mu 0: mu = 0 is outside its valid range"),
        (("lco", "--stiffness", "3"), "does not take --stiffness"),
        (("flutter", "--eta-k", "3"), "does not take --eta-k"),
        (("lco", "--speed-ratio", "0.1:0.8:10001"), "10001 points, more than 10000: confirm with --yes"),
        (("lco", "--fmu", "missing.fmu"), "fmu missing.fmu: no such file"),
        (("lco", "--dt-out", "0.3", "--tau-end", "100"), "whole multiple of dt_out"),
        (("flutter", "--scheduler", "head:8786"), "the address of a Dask scheduler, e.g. tcp://host:8786"),
        pytest.param(  # waits for the connection timeout (10 s)
            ("flutter", "--scheduler", "tcp://127.0.0.1:9"),
            "cannot reach the Dask scheduler at tcp://127.0.0.1:9",
            marks=pytest.mark.slow,
        ),
        (("flutter", "--workers", "0"), "workers 0: at least 1"),
    ],
)
def test_a_bad_grid_is_refused_in_one_line_before_computing(tmp_path, args, words):
    p = sweep(*args, "--out", "bad.csv", cwd=tmp_path, timeout=60)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("airfoil-rom: error: ") and words in lines[0], p.stderr
    assert not (tmp_path / "bad.csv").exists()


@pytest.mark.slow  # seconds to a minute on 2 cores: make test-slow, .ci/run
def test_a_resumed_sweep_of_another_grid_is_refused(tmp_path):
    assert sweep("flutter", "--mu", "50,100", "--out", "f.csv", "--no-progress", cwd=tmp_path).returncode == 0
    p = sweep("flutter", "--mu", "50,200", "--out", "f.csv", "--no-progress", cwd=tmp_path)
    assert p.returncode == 2 and "holds another sweep (grid differ)" in p.stderr


def _fmu_with(fmu_path: Path, dest: Path, old: str, new: str) -> Path:
    """A copy of the FMU with one change to its model description."""
    with zipfile.ZipFile(fmu_path) as src, zipfile.ZipFile(dest, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                text, n = re.subn(old, new, data.decode())
                assert n == 1
                data = text.encode()
            dst.writestr(item, data)
    return dest


N_CHORD = (
    r'(name="n_chord"[^>]*?)causality="parameter" variability="fixed" initial="exact">'
    r'\s*<Integer start="40" min="2" max="400"/>'
)


@pytest.mark.parametrize(
    "new, words",
    [
        # the lattice fixed at build time, the variable kept with its range collapsed to the value
        (r'\1causality="parameter" variability="fixed" initial="exact">'
         r'<Integer start="40" min="40" max="40"/>',
         "takes n_chord in [40, 40] only, not 20"),
        # the lattice reported, not set
        (r'\1causality="calculatedParameter" variability="fixed" initial="calculated"><Integer/>',
         "declares n_chord calculatedParameter/fixed: fixed when the FMU was built"),
    ],
)  # fmt: skip
def test_the_fmu_path_refuses_a_grid_over_a_parameter_the_fmu_fixes(fmu_path, tmp_path, new, words):
    fixed = _fmu_with(fmu_path, tmp_path / "fixed.fmu", N_CHORD, new)
    p = sweep("lco", "--fmu", str(fixed), "--n-chord", "20,40", "--out", "bad.csv", cwd=tmp_path, timeout=60)
    assert p.returncode == 2, p.stderr
    assert p.stderr.startswith("airfoil-rom: error: --n-chord: the FMU") and words in p.stderr, p.stderr
    assert not (tmp_path / "bad.csv").exists()


@pytest.mark.slow  # a minute or more on 2 cores: make test-slow, .ci/run
def test_the_fmu_path_gives_the_library_rows(fmu_path, tmp_path):
    """Consistency check of two paths through the same integrator (the pythonfmu FMU runs the
    library's session, one communication step per output step): equal to the bit."""
    args = (
        "lco",
        "--speed-ratio",
        "0.2,0.6",
        "--eta-k",
        "0,3",
        "--tau-end",
        "300",
        "--no-progress",
        "--no-plot",
    )
    assert sweep(*args, "--out", "lib.csv", cwd=tmp_path).returncode == 0
    p = sweep(*args, "--fmu", str(fmu_path), "--out", "fmu.csv", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    import csv

    lib = list(csv.DictReader((tmp_path / "lib.csv").open()))
    via = list(csv.DictReader((tmp_path / "fmu.csv").open()))
    for a, b in zip(lib, via, strict=True):
        for key in (
            "U",
            "U_L",
            "alpha_min_deg",
            "alpha_max_deg",
            "h_min",
            "h_max",
            "kind",
            "alpha_peaks_deg",
        ):
            assert a[key] == b[key], key
    assert not math.isnan(float(lib[0]["alpha_max_deg"]))


def test_the_library_function_and_the_command_write_the_same_rows(reference, tmp_path):
    res = ar.sweep(
        "lco", {"speed_ratio": "0.1:0.8:8"}, out=tmp_path / "lib.csv", progress=False, plot=False,
        tau_end=600.0, lyapunov_tau=0.0,
    )  # fmt: skip
    assert (tmp_path / "lib.csv").read_text() == reference
    assert len(res.rows) == 8 and res.rows[-1]["speed_ratio"] == 0.8
