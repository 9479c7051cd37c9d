"""Lattices off the paper's, with the default options, in the CLI (subprocess) and the FMU (fmpy).

The automatic R (the smallest mode count >= 20 that splits no complex pair of wake modes)
and the automatic relaxation w = 0.996^(40/M). References written here: the valid mode counts
read off each lattice basis's pair structure, the classical p-k flutter speed for the
convergence in M, the library's own run of the same model for the FMU (a consistency check).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from cli_support import run_cli

import airfoil_rom as ar


def cli(*args, env=None, timeout=600):
    return run_cli(*args, env=env, timeout=timeout)


def smallest_valid_R(lat: ar.LatticeParams, at_least: int = 20) -> int:
    """From the basis's pair structure: R is valid if column R (0-based) does not hold the second
    member of a complex pair, or R = n_wake."""
    second = ar.lattice_basis(lat).second_of_pair
    return next(
        r for r in range(min(at_least, lat.n_wake), lat.n_wake + 1) if r == lat.n_wake or not second[r]
    )


#: the lattices on which the default R = 20 used to be refused (issue report), as CLI options
REFUSED_BEFORE = [
    ("--n-wake", "250"),
    ("--n-wake", "300"),
    ("--n-wake", "400"),
    ("--n-chord", "80", "--n-wake", "400"),
    ("--relaxation", "0.95"),
    # the finest documented lattice: a basis of about 20 s to build
    pytest.param(("--n-chord", "160", "--n-wake", "800"), marks=pytest.mark.slow),
]


def _lattice(args) -> ar.LatticeParams:
    kw = {
        a[2:].replace("-", "_"): float(b) if a == "--relaxation" else int(b)
        for a, b in zip(args[::2], args[1::2], strict=True)
    }
    return ar.LatticeParams(**kw)


@pytest.mark.parametrize("args", REFUSED_BEFORE, ids=lambda a: " ".join(a))
def test_every_documented_lattice_builds_with_the_default_R_in_the_cli(args):
    lat = _lattice(args)
    R = smallest_valid_R(lat)
    p = cli("eigenvalues", *args, "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["lattice"]["modes"] == R and out["lattice"]["modes_automatic"] is True
    assert len(out["retained"]) == R
    if R != 20:  # stated: the R used and why it is not 20
        assert f"--modes auto: R = {R} on this lattice" in p.stderr


def test_the_automatic_R_is_stated_in_the_results_of_simulate():
    p = cli("simulate", "--n-wake", "250", "--tau-end", "20", "--json")
    assert p.returncode == 0, p.stderr
    lat = json.loads(p.stdout)["lattice"]
    assert lat["modes"] == smallest_valid_R(ar.LatticeParams(n_wake=250)) == 21


def test_an_explicit_R_that_splits_a_pair_is_refused_before_the_basis_is_built(tmp_path):
    """n_wake = 600 (a basis of seconds to build): --modes 20 splits a pair there; the refusal
    names the valid neighbours (read off the basis built here) and the fresh cache stays empty."""
    lat = ar.LatticeParams(n_wake=600)
    basis = ar.lattice_basis(lat, use_disk=False)
    assert basis.second_of_pair[20]
    lo, hi = 19, 21
    assert basis.valid_mode_counts(22)[-2:] == [lo, hi]
    cache = tmp_path / "cache"
    p = cli("eigenvalues", "--n-wake", "600", "--modes", "20", env={"AIRFOIL_ROM_CACHE": str(cache)})
    assert p.returncode == 2
    (line,) = p.stderr.strip().splitlines()
    assert (
        f"--modes 20: n_modes = 20 splits a complex-conjugate pair of aerodynamic modes; use {lo} or {hi}"
        in line
    )
    assert not cache.exists() or list(cache.iterdir()) == []


@pytest.mark.slow  # a minute or more on 2 cores: make test-slow, .ci/run
def test_refining_M_with_the_default_relaxation_converges():
    """A 5-chord wake (n_wake = 5 M), M = 20, 40, 80, default options: w = 0.996^(40/M), and U_L
    converges (README "Lattices": 6.292, 6.286, 6.282): the change from M = 40 to 80 is smaller
    than from 20 to 40, and every U_L is within 1 % of the classical p-k value (the JSON's own,
    exact C(k)). With w held at 0.996 instead, M = 80 moves U_L away from p-k (-0.66 % measured)."""
    speeds = {}
    for M in (20, 40, 80):
        out = json.loads(cli("flutter", "--n-chord", str(M), "--n-wake", str(5 * M), "--json").stdout)
        assert out["lattice"]["relaxation"] == pytest.approx(0.996 ** (40 / M), rel=1e-15)
        assert out["lattice"]["relaxation_automatic"] is True
        speeds[M] = out["rom"]["speed"]
        pk = out["pk"]["speed"]
        assert abs(speeds[M] / pk - 1) < 0.01, (M, speeds[M], pk)
    assert abs(speeds[80] - speeds[40]) < abs(speeds[40] - speeds[20])
    held = json.loads(
        cli("flutter", "--n-chord", "80", "--n-wake", "400", "--relaxation", "0.996", "--json").stdout
    )
    assert abs(held["rom"]["speed"] / pk - 1) > abs(speeds[80] / pk - 1)


# --------------------------------------------------------------------------- the FMU
def test_the_fmu_with_the_default_n_modes_initialises_on_n_wake_250_and_logs_the_R_used(fmu_dir, md):
    """n_modes = 0 (the default, automatic): R = 21 on n_wake = 250, logged; the run equals the
    library's with R = 21 (a consistency check: the same integrator, bit for bit). An explicit
    n_modes = 20 there keeps its error."""
    from fmu_instance import FMI_ERROR, Instance

    inst = Instance(fmu_dir, md, name="auto_R", start_values={"n_wake": 250, "U": 2.0})
    assert inst.errors() == "", inst.errors()
    assert "(R = 21)" in inst.log()
    out = inst.run(0.05, 200, names=("h", "alpha"))
    inst.close()
    lat = ar.LatticeParams(n_wake=250)
    system = ar.aeroelastic_system(2.0, lattice=lat, rom=ar.RomParams(n_modes=21))
    res = ar.simulate(system, system.initial_state(alpha0=math.radians(3.0)), t_end=10.0, dt_out=0.05)
    assert np.array_equal(out[:, 1], res.alpha) and np.array_equal(out[:, 0], res.h)
    from robustness_helpers import status_of

    bad = Instance(
        fmu_dir, md, name="R20", start_values={"n_wake": 250, "n_modes": 20, "U": 2.0}, initialize=False
    )
    assert status_of(bad.fmu.exitInitializationMode) == FMI_ERROR
    assert "n_modes = 20 splits a complex-conjugate pair" in bad.errors()
    bad.close()


def test_the_fmus_default_relaxation_follows_n_chord(fmu_dir, md):
    """relaxation = 0 (the default): w = 0.996^(40/M). On M = 80, n_wake = 400 the FMU's U_L is
    the root-locus speed of that lattice with the rescaled w (to 1e-12, the same computation) and
    not that of w = 0.996 (0.2 % apart)."""
    from fmu_instance import Instance

    inst = Instance(fmu_dir, md, name="auto_w", start_values={"n_chord": 80, "n_wake": 400, "U": 2.0})
    assert inst.errors() == "", inst.errors()
    UL = inst.get("U_L")[0]
    inst.close()
    auto = ar.flutter_speed(lattice=ar.LatticeParams(n_chord=80, n_wake=400)).speed
    held = ar.flutter_speed(lattice=ar.LatticeParams(n_chord=80, n_wake=400, relaxation=0.996)).speed
    assert UL == pytest.approx(auto, rel=1e-12) and abs(UL / held - 1) > 1e-3
