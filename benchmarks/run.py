"""Benchmarks of airfoil_rom, measured side by side in one run (medians of repeats).

    python benchmarks/run.py            # full: tau = 0-2000, 3 repeats
    python benchmarks/run.py --quick    # tau = 0-500, 1 repeat of the baseline

Prints a table: lattice build cold / from the disk cache / from memory, ROM
assembly, and a single non-linear run at U/U_L = 0.3 (alpha_s = 0.5 deg,
eta_k = 3, alpha(0) = 3 deg) with the library's integrator against scipy's
solve_ivp (DOP853, rtol 1e-9, atol 1e-11, events at +-alpha_s) on the same ROM,
with the pitch-extreme difference between the two. Target (issue 2): the
library's integrator >= 10x faster at a difference <= 1e-3 deg.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import tempfile
import time

import numpy as np


def _median_time(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true")
    p.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    args = p.parse_args(argv)
    tau = 500.0 if args.quick else 2000.0
    rep = 1 if args.quick else 3

    os.environ["AIRFOIL_ROM_CACHE"] = tempfile.mkdtemp(prefix="airfoil-rom-bench-")
    import airfoil_rom as ar
    from airfoil_rom.vortex_lattice import clear_memory_cache

    rows = []
    lat = ar.LatticeParams()

    def cold():
        clear_memory_cache()
        for f in os.listdir(os.environ["AIRFOIL_ROM_CACHE"]):
            os.unlink(os.path.join(os.environ["AIRFOIL_ROM_CACHE"], f))
        return ar.lattice_basis(lat)

    def disk():
        clear_memory_cache()
        return ar.lattice_basis(lat)

    t_cold, _ = _median_time(cold, rep)
    t_disk, b = _median_time(disk, max(rep, 3))
    assert b.origin == "disk"
    t_mem, _ = _median_time(lambda: ar.lattice_basis(lat), 20)
    rows += [
        ("lattice basis, cold (logm + eig, M=40, 200 wake)", t_cold, ""),
        ("lattice basis, disk cache", t_disk, f"{t_cold / t_disk:.0f}x faster than cold"),
        ("lattice basis, memory cache", t_mem, ""),
    ]

    UL = ar.flutter_speed().speed
    ar.aeroelastic_system(0.3 * UL)  # warm the ROM cache
    t_asm, system = _median_time(lambda: ar.aeroelastic_system(0.3 * UL), 20)
    rows.append(("ROM assembly at one U (R=20)", t_asm, ""))
    t_fl, _ = _median_time(lambda: ar.flutter_speed(), rep)
    rows.append(("flutter speed, root locus + Brent", t_fl, f"U_L = {UL:.6f}"))

    y0 = ar.initial_state(system, alpha0=math.radians(3.0))

    def ext(res):
        s = ar.response_summary(res.t, res.h, res.alpha, res.hdot, res.alphadot)
        return np.array([s["alpha_min_deg"], s["alpha_max_deg"]])

    t_ivp, r_ivp = _median_time(lambda: ar.simulate_solve_ivp(system, y0, tau, dt_out=0.1), max(1, rep - 1))
    e_ivp = ext(r_ivp)
    rows.append((f"solve_ivp DOP853 rtol 1e-9, tau 0-{tau:g}", t_ivp, f"alpha extremes {e_ivp.round(6)} deg"))
    results = {}
    for h in (0.1, 0.05):
        t_lib, r_lib = _median_time(lambda h=h: ar.simulate(system, y0, tau, dt_out=0.1, h_max=h), rep)
        d = np.abs(ext(r_lib) - e_ivp).max()
        results[h] = (t_lib, d)
        rows.append(
            (
                f"airfoil_rom integrator h={h}, tau 0-{tau:g}",
                t_lib,
                f"{t_ivp / t_lib:.1f}x faster, |d alpha_ext| = {d:.1e} deg",
            )
        )

    w = max(len(r[0]) for r in rows)
    print(f"airfoil_rom benchmarks (python {sys.version.split()[0]}, {os.cpu_count()} cores)")
    print(f"{'case':<{w}}  {'time':>10}  notes")
    for name, t, note in rows:
        print(f"{name:<{w}}  {t * 1e3:8.2f}ms  {note}")
    t_lib, d = results[0.1]
    ok = t_ivp / t_lib >= 10 and d <= 1e-3
    print(
        f"\ntarget: integrator >= 10x faster than solve_ivp at <= 1e-3 deg: "
        f"{t_ivp / t_lib:.1f}x at {d:.1e} deg -> {'met' if ok else 'NOT met'}"
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump({name: {"seconds": t, "note": note} for name, t, note in rows}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
