"""The FMI API's own costs, measured side by side in one run: reading variables against a step,
and the memory an instantiate/free cycle leaves behind.

    python benchmarks/fmi_api.py                         # builds the FMU into a temporary folder
    python benchmarks/fmi_api.py --fmu dist/AeroelasticAirfoil.fmu [--against old.fmu]

1. Reads (fmpy's ctypes functions, no Python wrapper): fmi2DoStep of 0.05 with the default model;
   fmi2GetReal of U_L, of the outputs, of every Real; fmi2GetInteger/Boolean of every one; and the
   loop of a host that reads every variable after every step (libcosim does). Minimum over
   repeats of the mean per call. Target: reading all Reals costs at most half a doStep.
2. Leak: 300 cycles of instantiate, initialise, 1 step, terminate, free in this process; the
   growth per cycle after 50 cycles of the resident memory (least squares), of Python's allocated
   blocks (``sys.getallocatedblocks``) and of the objects the garbage collector tracks.

With ``--against`` the same figures for another build of the FMU (e.g. the previous one) are
printed beside, from a process of its own.
"""

from __future__ import annotations

import argparse
import ctypes
import gc
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _per_call(fn, n=2000, repeats=7) -> float:
    """Minimum over ``repeats`` of the mean wall time of ``n`` calls, in microseconds."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n)
    return best * 1e6


def _instance(d, md, name="bench"):
    """An initialised instance with the defaults (:class:`airfoil_rom.fmu_runner.FmuInstance`)."""
    from airfoil_rom.fmu_runner import FmuInstance

    inst = FmuInstance(unzipdir=d, model_description=md, instance_name=name)
    inst.start()
    return inst


def reads(d, md) -> dict:
    inst = _instance(d, md)
    f = inst.fmu
    by_type = {t: [v.valueReference for v in md.modelVariables if v.type == t] for t in ("Real", "Integer", "Boolean")}
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    vr = {v.name: v.valueReference for v in md.modelVariables}

    def array(vrs, ctype):
        return (ctypes.c_uint * len(vrs))(*vrs), len(vrs), (ctype * len(vrs))()

    real, integer = f._functions["fmi2GetReal"], f._functions["fmi2GetInteger"]
    boolean, step = f._functions["fmi2GetBoolean"], f._functions["fmi2DoStep"]
    c = f.component
    t = [0.0]

    def do_step():
        step(c, t[0], 0.05, 1)
        t[0] += 0.05

    all_r, all_i, all_b = array(by_type["Real"], ctypes.c_double), array(by_type["Integer"], ctypes.c_int), array(
        by_type["Boolean"], ctypes.c_int)
    out_r, u_l = array(outputs, ctypes.c_double), array([vr["U_L"]], ctypes.c_double)

    def every_variable():
        do_step()
        real(c, *all_r)
        integer(c, *all_i)
        boolean(c, *all_b)

    do_step()
    res = {
        "doStep": _per_call(do_step),
        "getReal U_L": _per_call(lambda: real(c, *u_l)),
        "getReal outputs": _per_call(lambda: real(c, *out_r)),
        f"getReal all {all_r[1]} Reals": _per_call(lambda: real(c, *all_r)),
        "getInteger + getBoolean all": _per_call(lambda: (integer(c, *all_i), boolean(c, *all_b))),
        "doStep + read every variable": _per_call(every_variable),
    }
    res["all Reals / doStep"] = res[f"getReal all {all_r[1]} Reals"] / res["doStep"]
    inst.close()
    return res


def _rss_kb() -> int:
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS:"))


def leak(d, md, cycles=300, warm_up=50) -> dict:
    rss, blocks, objects = [], [], []
    for _ in range(cycles):
        inst = _instance(d, md, name="cycle")
        inst.advance(0.05)
        inst.close()
        del inst
        gc.collect()
        rss.append(_rss_kb())
        blocks.append(sys.getallocatedblocks())
        objects.append(len(gc.get_objects()))
    k = np.arange(warm_up, cycles)

    def slope(x):
        return float(np.polyfit(k, np.asarray(x, dtype=float)[warm_up:], 1)[0])

    return {"RSS kB per cycle": slope(rss), "allocated blocks per cycle": slope(blocks),
            "gc objects per cycle": slope(objects)}


def measure(fmu: Path) -> dict:
    from fmpy import extract, read_model_description

    md = read_model_description(str(fmu))
    with tempfile.TemporaryDirectory() as tmp:
        d = extract(str(fmu), tmp)
        return {"reads (us)": reads(d, md), "leak": leak(d, md)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--fmu", help="the FMU (default: built now)")
    p.add_argument("--against", help="another build of the FMU, measured beside it")
    p.add_argument("--json", action="store_true", help="print JSON only (used for --against)")
    args = p.parse_args(argv)
    fmu = args.fmu
    if fmu is None:
        sys.path.insert(0, str(ROOT))
        import build_fmu

        fmu = build_fmu.build(tempfile.mkdtemp(), verbose=False)
    result = {"this": measure(Path(fmu))}
    if args.json:
        print(json.dumps(result["this"]))
        return 0
    if args.against:
        proc = subprocess.run([sys.executable, __file__, "--fmu", args.against, "--json"],
                              capture_output=True, text=True, check=True)
        result["against"] = json.loads(proc.stdout)
    for section in ("reads (us)", "leak"):
        print(f"\n{section}")
        for name, value in result["this"][section].items():
            other = result.get("against", {}).get(section, {}).get(name)
            print(f"  {name:32s} {value:10.3f}" + (f"   (against: {other:10.3f})" if other is not None else ""))
    ratio = result["this"]["reads (us)"]["all Reals / doStep"]
    print(f"\ntarget: all Reals at most half a doStep: {ratio:.3f} -> {'met' if ratio <= 0.5 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
