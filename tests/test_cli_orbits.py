"""The ``lco`` and ``continuation`` commands at their edges, as a user runs them (subprocess).

References written here: the library's time integrator (a code path apart from the shooting
propagator) for orbits, the band onset and the Hopf point; the linear flutter speed for the
Hopf point of the pure cubic spring; two runs of one command for reproducibility.
"""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from cli_support import run_cli
from scipy.optimize import brentq

import airfoil_rom as ar


def cli(*args, timeout=600):
    p = run_cli(*args, timeout=timeout)
    # no numpy RuntimeWarning (overflow, invalid) and no internal names reach the user
    assert "RuntimeWarning" not in p.stderr and "p_end" not in p.stdout + p.stderr, p.stderr
    return p


def error_lines(p) -> list[str]:
    return [ln for ln in p.stderr.splitlines() if ln.startswith("airfoil-rom: error:")]


def settled_extremes(system, alpha0_deg=3.0, t_settle=1500.0, t_window=300.0):
    """Pitch extremes (deg) of a library time simulation after it settles."""
    y0 = system.initial_state(alpha0=math.radians(alpha0_deg))
    res = ar.simulate(system, y0, t_end=t_settle + t_window, dt_out=0.05)
    late = res.t >= t_settle
    _, amax, _, amin = ar.local_extrema(res.t[late], res.alpha[late], res.alphadot[late])
    return math.degrees(amin.min()), math.degrees(amax.max())


def test_lco_prints_U_frequency_harmonic_and_a_summary_of_the_papers_orbit():
    """Paper section at 0.3 U_L from alpha(0) = 3 deg: alpha between -0.753926 and +0.918087 deg
    (the independent model of tests/test_lco_independent.py), a stable period-2 orbit: its
    dominant pitch harmonic is the 2nd, and 2 x 2 pi/T is the dominant frequency of the time
    simulation (the simulate command over tau 1500-3000; the FFT peak is refined, agreement
    measured 4e-8, tolerance 1e-5 relative)."""
    p = cli("lco", "--speed-ratio", "0.3", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    UL = ar.flutter_speed().speed
    assert out["U_L"] == pytest.approx(UL, rel=1e-12) and out["U"] == pytest.approx(0.3 * UL, rel=1e-12)
    assert out["speed_ratio"] == pytest.approx(0.3, rel=1e-12)
    assert out["alpha_min_deg"] == pytest.approx(-0.753926, abs=1e-4)
    assert out["alpha_max_deg"] == pytest.approx(0.918087, abs=1e-4)
    assert out["stable"] is True and out["n_unstable_multipliers"] == 0
    assert out["frequency"] == pytest.approx(2 * math.pi / out["period"], rel=1e-12)
    assert out["dominant_harmonic"] == 2
    sim = json.loads(cli("simulate", "--tau-end", "3000", "--transient", "1500", "--json").stdout)
    assert out["dominant_frequency"] == pytest.approx(sim["dominant_frequency"], rel=1e-5)
    text = cli("lco", "--speed-ratio", "0.3")
    assert text.returncode == 0 and len(text.stdout.splitlines()) <= 6  # a summary, not 23 multipliers
    assert "stable" in text.stdout and "dominant pitch harmonic 2" in text.stdout


def test_lco_speed_is_U_and_speed_ratio_is_U_over_U_L_on_another_section():
    """--omega-ratio 0.4 (U_L = 5.2138): --speed 2.0 is U = 2.0, not U/U_L = 2 (once read as the
    ratio, which put the orbit far above U_L). The orbit equals a time simulation at U = 2.0
    (extremes within 1e-4 deg: the simulation's Hermite extremes after 1500 tau), and
    --speed-ratio 2.0/U_L gives the same orbit (the same U: a consistency check)."""
    sec = ar.SectionParams(omega_ratio=0.4)
    UL = ar.flutter_speed(section=sec).speed
    p = cli("lco", "--speed", "2.0", "--omega-ratio", "0.4", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["U"] == 2.0 and out["speed_ratio"] == pytest.approx(2.0 / UL, rel=1e-12)
    lo, hi = settled_extremes(ar.aeroelastic_system(2.0, section=sec))
    assert out["alpha_min_deg"] == pytest.approx(lo, abs=1e-4) and out["alpha_max_deg"] == pytest.approx(
        hi, abs=1e-4
    )
    same = json.loads(cli("lco", "--speed-ratio", repr(2.0 / UL), "--omega-ratio", "0.4", "--json").stdout)
    assert same["alpha_max_deg"] == pytest.approx(out["alpha_max_deg"], abs=1e-9)


@pytest.mark.parametrize(
    "args",
    [
        ("lco", "--speed-ratio", "1.1", "--eta-k", "0"),
        ("lco", "--speed-ratio", "5"),
        ("continuation", "--speed-ratio", "1.1", "--eta-k", "0", "--to", "0.5"),
    ],
)
def test_a_divergent_motion_is_one_line_and_exit_4(args):
    """Pure freeplay above U_L (the linear system outside the band is unstable) and the paper's
    section at 5 U_L: the settling run leaves |alpha| <= 60 deg."""
    p = cli(*args)
    assert p.returncode == 4 and p.stdout == ""
    (line,) = error_lines(p)
    assert (
        "no periodic orbit" in line
        and "the motion diverges at tau = " in line
        and "internal error" not in line
    )


@pytest.mark.parametrize(
    "args",
    [
        ("--speed-ratio", "0.5", "--freeplay-deg", "0"),
        (
            "--speed-ratio",
            "0.1",
        ),
    ],
)
def test_the_rest_state_is_not_reported_as_an_lco(args):
    """Without freeplay below U_L the motion decays (shooting converges the equilibrium, whose
    "trivial" multiplier is its decay, 0.43); with freeplay at 0.1 U_L it settles inside the band."""
    p = cli("lco", *args, "--json")
    assert p.returncode == 3 and p.stdout == ""
    (line,) = error_lines(p)
    assert "settles to rest" in line


def test_continuation_of_the_pure_cubic_orbit_ends_at_the_hopf_point_at_U_L():
    """alpha_s = 0 from 1.1 U_L down: the amplitude shrinks to zero and the branch ends with a
    Hopf bifurcation at U/U_L = 1 within 0.01 (the linear flutter speed of the same ROM is the
    Hopf point of the cubic spring), never below it. Time simulations from alpha(0) = 3 deg
    (the integrator, not the shooting) confirm the side: at 1.01 U_L the motion settles on an
    LCO of several degrees, at 0.99 U_L it decays."""
    p = cli("continuation", "--freeplay-deg", "0", "--speed-ratio", "1.1", "--to", "0.9", "--json")
    assert p.returncode == 3, p.stderr  # the branch cannot reach --to 0.9
    out = json.loads(p.stdout)
    hopf = out["bifurcations"][-1]
    assert out["end"] == "hopf" and hopf["type"] == "hopf"
    assert abs(hopf["speed_ratio"] - 1.0) < 0.01
    assert all(pt["speed_ratio"] >= hopf["speed_ratio"] for pt in out["points"])
    assert all(abs(pt["alpha_max_deg"]) > 0.1 for pt in out["points"])  # no zero-amplitude "orbits"
    # a pair of multipliers -> 1: the largest non-trivial one approaches 1 at the last point
    assert out["points"][-1]["max_multiplier"] > max(pt["max_multiplier"] for pt in out["points"][:-1])
    (line,) = error_lines(p)
    assert "Hopf bifurcation at U/U_L = 1.0000" in line
    st = ar.PitchStiffness(alpha_s=0.0, eta_k=3.0)
    UL = out["U_L"]
    above = settled_extremes(ar.aeroelastic_system(1.01 * UL, stiffness=st), t_settle=1500.0)
    below = settled_extremes(ar.aeroelastic_system(0.99 * UL, stiffness=st), t_settle=1500.0)
    assert above[1] > 2.0 and below[1] < 1.0, (above, below)


def test_continuation_stays_within_from_and_to_and_ends_at_to(tmp_path):
    """From 0.2 up to 0.9 (it used to end at 0.926): every point in [0.2, 0.9], the last one at
    0.9 itself (corrected there), exit 0; the CSV holds the same points."""
    f = tmp_path / "branch.csv"
    p = cli("continuation", "--speed-ratio", "0.2", "--to", "0.9", "--json", "--csv", str(f))
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    r = [pt["speed_ratio"] for pt in out["points"]]
    assert min(r) >= 0.2 - 1e-12 and max(r) <= 0.9 + 1e-12
    assert r[-1] == pytest.approx(0.9, abs=1e-12) and out["reached"] is True
    rows = list(csv.DictReader(f.open()))
    assert [float(row["speed_ratio"]) for row in rows] == r
    assert float(rows[-1]["U"]) == pytest.approx(0.9 * out["U_L"], rel=1e-12)


def _band_onset(UL: float) -> float:
    """U/U_L where the band's linear system (the section without pitch stiffness) gets an
    unstable oscillatory pair: Brent's method on the largest real part, written here."""

    def growth(r):
        A0 = ar.aeroelastic_system(r * UL).A0
        ev = np.linalg.eigvals(A0)
        return ev[ev.imag > 1e-9].real.max()

    return brentq(growth, 0.15, 0.2, xtol=1e-13)


def test_a_branch_that_turns_at_a_fold_says_so_and_its_end_row_is_reproducible():
    """From 0.8 down to 0.1: the symmetric branch turns at the fold near 0.1332 and ends at the
    freeplay band, so --to 0.1 is not reached (one line, exit 3). The end row (it depended on the
    step: 0.3266 deg in one run, 0.4636 in another) is the grazing orbit at the band onset: the
    same with two step sizes, pitch amplitude alpha_s = 0.5 deg exactly, at the onset computed
    here to 1e-9."""
    ends = []
    for ds in ("0.05", "0.07"):
        p = cli("continuation", "--speed-ratio", "0.8", "--to", "0.1", "--ds", ds, "--json")
        assert p.returncode == 3, p.stderr
        (line,) = error_lines(p)
        assert "does not reach --to 0.1" in line and "fold at U/U_L = 0.133" in line and "band" in line
        out = json.loads(p.stdout)
        assert all(0.1 <= pt["speed_ratio"] <= 0.8 + 1e-12 for pt in out["points"])
        assert all(abs(pt["alpha_max_deg"]) >= 0.5 for pt in out["points"])  # none inside the band
        ends.append(out["bifurcations"][-1])
    assert ends[0]["type"] == ends[1]["type"] == "equilibrium"
    assert ends[0]["speed_ratio"] == pytest.approx(ends[1]["speed_ratio"], abs=1e-9)
    assert ends[0]["alpha_max_deg"] == ends[1]["alpha_max_deg"] == pytest.approx(0.5, abs=1e-12)
    assert ends[0]["speed_ratio"] == pytest.approx(_band_onset(out["U_L"]), abs=1e-9)


def test_lco_state_out_seeds_simulate_on_the_same_orbit(tmp_path):
    """The asymmetric orbit at 0.72 U_L: simulate --initial-state from lco --state-out stays on it
    (the integrator from the shooting's state: extremes within 1e-6 deg over 200 tau; an error of
    the state would drift off the orbit, whose least stable multiplier is 0.2 per period)."""
    f = tmp_path / "orbit.json"
    p = cli("lco", "--speed-ratio", "0.72", "--state-out", str(f), "--json")
    assert p.returncode == 0, p.stderr
    orbit = json.loads(p.stdout)
    assert orbit["symmetric"] is False
    saved = json.loads(f.read_text())
    assert saved["n_states"] == len(saved["state"]) == 24 and saved["U"] == orbit["U"]
    s = cli("simulate", "--initial-state", str(f), "--tau-end", "200", "--transient", "0", "--json")
    assert s.returncode == 0, s.stderr
    sim = json.loads(s.stdout)
    assert sim["U"] == orbit["U"]  # the file's speed: no --speed given
    assert sim["alpha_max_deg"] == pytest.approx(orbit["alpha_max_deg"], abs=1e-6)
    assert sim["alpha_min_deg"] == pytest.approx(orbit["alpha_min_deg"], abs=1e-6)
    other = cli("simulate", "--initial-state", str(f), "--n-wake", "250", "--tau-end", "10")
    assert other.returncode == 2 and "give the same lattice" in error_lines(other)[0]


@pytest.mark.parametrize(
    "args, flag",
    [
        (("lco", "--speed-ratio", "0"), "--speed-ratio"),
        (("lco", "--speed-ratio", "7"), "--speed-ratio"),
        (("lco", "--speed", "-1"), "--speed"),
        (("continuation", "--speed-ratio", "0.8", "--to", "-1"), "--to"),
        (("continuation", "--speed-ratio", "0.8", "--to", "0.7", "--csv", "/nonexistent/x.csv"), "--csv"),
        (("lco", "--freeplay-deg", "40"), "--freeplay-deg"),
        (("lco", "--speed", "2", "--speed-ratio", "0.3"), "--speed"),
    ],
)
def test_bad_orbit_options_are_one_line_errors_naming_the_option(args, flag):
    p = cli(*args, timeout=120)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and flag in lines[0]
