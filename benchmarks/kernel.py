"""Speed of the compiled kernel, measured side by side in one run against a plain C ETDRK4 probe.

    python benchmarks/kernel.py                      # the figures with this checkout
    python benchmarks/kernel.py --before /work/main  # also the same figures with another checkout

The probe is built here: the paper case at U/U_L = 0.3, tau 0-2000, h = 0.1, one step = the exact
linear propagation (E = expm(A_lin h)) plus the ETDRK4 of the non-linear part of the pitch moment
(Cox & Matthews 2002, Eqs. 26-29) in physical coordinates: 3 dense mat-vecs a step (E_h u, E_h a,
E u), no event location. Its phi-function coefficients come from one expm of an augmented matrix;
it is compiled with gcc -O2 and times itself (median of 5 runs).

Rows: ``simulate`` with dt_out 0.1 (target within 3x of the probe); the pythonfmu FMU through fmpy
FMU2Slave at communication steps 0.05 (target within 10x) and 0.5, alpha read every step (the
stepping loop, median of 3 instances after one that imports the FMU's bundled library, as the
native rows; the whole run with fmi2Instantiate to fmi2FreeInstance; and at 0.05 with moment_ext set
before every step, a controller's pattern); per-step costs; a 400-point
bifurcation sweep (a plain loop over ``simulate``, tau 0-600 each, alpha(0) = 3 deg); and
``benchmarks/continuation.py`` (a branch through its folds).

The native FMU's rows (``build_native.py``, built here): through fmpy FMU2Slave at communication
steps 0.5 (target within 3x of the probe) and 0.05; in a C host at communication step 0.1 (target
within 2x): a minimal loop compiled here (dlopen, fmi2DoStep and fmi2GetReal of alpha each step,
timed by itself as the probe is, median of 5 instances), and the project's C host
(``tests/c_host``, its ``run`` command, which also formats and flushes one line of output per
step; wall time of the process less that of the same script with no step).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))


T_END, H, RATIO = 2000.0, 0.1, 0.3

PROBE_C = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
static void mv(int n, const double *A, const double *x, double *y)
{ for (int i = 0; i < n; ++i) { double s = 0; for (int j = 0; j < n; ++j) s += A[i * n + j] * x[j]; y[i] = s; } }
int main(int argc, char **argv)
{
    FILE *f = fopen(argv[1], "rb"); int n, ia, steps; double as, eta;
    if (!f || fread(&n, sizeof n, 1, f) != 1) return 1;
    if (fread(&ia, sizeof ia, 1, f) != 1 || fread(&steps, sizeof steps, 1, f) != 1) return 1;
    if (fread(&as, sizeof as, 1, f) != 1 || fread(&eta, sizeof eta, 1, f) != 1) return 1;
    size_t nn = (size_t)n * n; double *E = malloc(nn * 8), *E2 = malloc(nn * 8), *v = malloc(6 * n * 8);
    if (fread(E, 8, nn, f) != nn || fread(E2, 8, nn, f) != nn || fread(v, 8, 5 * n, f) != (size_t)5 * n) return 1;
    double *Q = v, *w1 = v + n, *w2 = v + 2 * n, *w3 = v + 3 * n, *u0 = v + 4 * n;
    double *u = malloc(n * 8), *a = malloc(n * 8), *b = malloc(n * 8), *t1 = malloc(n * 8), *t2 = malloc(n * 8);
    double best[5], alpha = 0;
    for (int rep = 0; rep < 5; ++rep) {
        for (int i = 0; i < n; ++i) u[i] = u0[i];
        double t0 = now();
        for (int s = 0; s < steps; ++s) {
#define G(al) ((al) > as ? ((al) - as) + eta * ((al) - as) * ((al) - as) * ((al) - as) - (al) : \
               (al) < -as ? ((al) + as) + eta * ((al) + as) * ((al) + as) * ((al) + as) - (al) : -(al))
            double gu = G(u[ia]);
            mv(n, E2, u, t1);
            for (int i = 0; i < n; ++i) a[i] = t1[i] + Q[i] * gu;
            double ga = G(a[ia]);
            for (int i = 0; i < n; ++i) b[i] = t1[i] + Q[i] * ga;
            double gb = G(b[ia]);
            mv(n, E2, a, t2);
            double ac = 0; for (int i = 0; i < n; ++i) if (i == ia) ac = t2[i] + Q[i] * (2 * gb - gu);
            double gc = G(ac);
            mv(n, E, u, t1);
            for (int i = 0; i < n; ++i) u[i] = t1[i] + w1[i] * gu + w2[i] * (ga + gb) + w3[i] * gc;
        }
        best[rep] = now() - t0; alpha = u[ia];
    }
    for (int i = 0; i < 5; ++i) for (int j = i + 1; j < 5; ++j) if (best[j] < best[i]) { double x = best[i]; best[i] = best[j]; best[j] = x; }
    printf("%.9g %.17g\n", best[2], alpha);
    return 0;
}
"""


def _phi_blocks(A, h):
    """phi_1..3(A h) from one expm of [[A h, I, 0, 0], [0, 0, I, 0], [0, 0, 0, I], [0, 0, 0, 0]]."""
    from scipy.linalg import expm

    n = A.shape[0]
    M = np.zeros((4 * n, 4 * n))
    M[:n, :n] = A * h
    for k in range(3):
        M[k * n : (k + 1) * n, (k + 1) * n : (k + 2) * n] = np.eye(n)
    X = expm(M)
    return X[:n, :n], X[:n, n : 2 * n], X[:n, 2 * n : 3 * n], X[:n, 3 * n :]


def probe(system, y0, tmp: Path) -> float:
    """Seconds of the plain C ETDRK4 over tau 0-2000 (median of 5)."""
    A, e, h = system.A_lin, system.e, H
    E, p1, p2, p3 = _phi_blocks(A, h)
    E2, q1, _, _ = _phi_blocks(A, h / 2)
    Q = 0.5 * h * q1 @ e
    w1, w2, w3 = h * (p1 - 3 * p2 + 4 * p3) @ e, 2 * h * (p2 - 2 * p3) @ e, h * (-p2 + 4 * p3) @ e
    data = tmp / "probe.bin"
    with open(data, "wb") as f:
        f.write(np.array([system.n, system.i_alpha, int(round(T_END / h))], dtype=np.int32).tobytes())
        f.write(np.array([system.stiffness.alpha_s, system.stiffness.eta_k]).tobytes())
        for a in (E, E2, Q, w1, w2, w3, y0):
            f.write(np.ascontiguousarray(a, dtype=float).tobytes())
    src, exe = tmp / "probe.c", tmp / "probe"
    src.write_text(PROBE_C)
    subprocess.run(["gcc", "-O2", "-std=c99", "-D_POSIX_C_SOURCE=199309L", "-o", str(exe), str(src)], check=True)
    out = subprocess.run([str(exe), str(data)], check=True, capture_output=True, text=True).stdout.split()
    return float(out[0])


LIBRARY_SNIPPET = r"""
import json, math, sys, time, statistics, tempfile
sys.path.insert(0, "{root}")
import airfoil_rom as ar
import build_fmu
s = ar.aeroelastic_system({ratio} * ar.flutter_speed().speed)
y0 = ar.initial_state(s, alpha0=math.radians(3.0)) if hasattr(ar, "initial_state") else s.initial_state(alpha0=math.radians(3.0))
def med(fn, k):
    ts = []
    for _ in range(k):
        t0 = time.perf_counter(); fn(); ts.append(time.perf_counter() - t0)
    return statistics.median(ts)
out = {{"simulate": med(lambda: ar.simulate(s, y0, {t_end}, dt_out=0.1), 3)}}
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
with tempfile.TemporaryDirectory() as tmp:
    fmu = build_fmu.build(tmp, verbose=False) if "verbose" in build_fmu.build.__code__.co_varnames else build_fmu.build(tmp)
    md = read_model_description(str(fmu)); d = extract(str(fmu))
    vr = {{v.name: v.valueReference for v in md.modelVariables}}
    def instance():
        f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="b")
        f.instantiate(); f.setupExperiment(startTime=0.0); f.enterInitializationMode(); f.exitInitializationMode()
        return f
    f = instance(); f.terminate(); f.freeInstance()  # the first instance imports the bundled library
    for dt in (0.05, 0.5):
        def run(dt=dt):
            t_start = time.perf_counter()
            f = instance()
            n = int(round({t_end} / dt)); t = 0.0; a = vr["alpha"]
            t0 = time.perf_counter()
            for i in range(n):
                f.doStep(t, dt); f.getReal([a]); t += dt
            steps = time.perf_counter() - t0
            f.terminate(); f.freeInstance()
            return steps, time.perf_counter() - t_start
        runs = [run() for _ in range(3)]
        out[f"fmu_{{dt}}"] = statistics.median(r[0] for r in runs)
        out[f"fmu_{{dt}}_run"] = statistics.median(r[1] for r in runs)
    def controlled(dt=0.05):  # a controller's pattern: an input set before every step
        f = instance()
        n = int(round({t_end} / dt)); t = 0.0; a = vr["alpha"]; m = [vr["moment_ext"]]
        t0 = time.perf_counter()
        for i in range(n):
            f.setReal(m, [1e-4 * math.sin(0.1 * t)]); f.doStep(t, dt); f.getReal([a]); t += dt
        steps = time.perf_counter() - t0
        f.terminate(); f.freeInstance()
        return steps
    out["fmu_0.05_set"] = statistics.median(controlled() for _ in range(3))
print("RESULT " + json.dumps(out))
"""


def library_figures(root: Path, python: str) -> dict:
    """simulate and the pythonfmu FMU (comm steps 0.05, 0.5) with the checkout at ``root``."""
    code = LIBRARY_SNIPPET.format(root=root, ratio=RATIO, t_end=T_END)
    env = {"PYTHONPATH": f"{root / 'fmu_src'}:{root}", "PATH": "/usr/bin:/bin", "HOME": str(Path.home())}
    res = subprocess.run([python, "-c", code], capture_output=True, text=True, cwd=root, env=env, timeout=3600)
    line = [x for x in res.stdout.splitlines() if x.startswith("RESULT ")]
    if not line:
        raise RuntimeError(f"the figures of {root} failed:\n{res.stderr[-3000:]}")
    return json.loads(line[0][7:])


NATIVE_LOOP_C = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "fmi2Functions.h"
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
static void logger(fmi2ComponentEnvironment e, fmi2String i, fmi2Status s, fmi2String c, fmi2String m, ...)
{ (void)e, (void)i, (void)c; if (s >= fmi2Warning) fprintf(stderr, "%s\n", m); }
int main(int argc, char **argv)
{
    /* argv: library guid resources_uri vr_speed_ratio vr_alpha speed_ratio dt n */
    void *h = dlopen(argv[1], RTLD_NOW);
    if (!h) { fprintf(stderr, "%s\n", dlerror()); return 1; }
#define F(name) fmi2##name##TYPE *name = (fmi2##name##TYPE *)dlsym(h, "fmi2" #name)
    F(Instantiate); F(SetupExperiment); F(EnterInitializationMode); F(ExitInitializationMode); F(SetReal);
    F(GetReal); F(DoStep); F(Terminate); F(FreeInstance);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference vr_ratio = atoi(argv[4]), vr_alpha = atoi(argv[5]);
    double ratio = atof(argv[6]), dt = atof(argv[7]), best[5], alpha = 0;
    long n = atol(argv[8]);
    for (int rep = 0; rep < 5; ++rep) {
        fmi2Component c = Instantiate("bench", fmi2CoSimulation, argv[2], argv[3], &cb, 0, 0);
        if (!c) return 2;
        SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0); EnterInitializationMode(c);
        SetReal(c, &vr_ratio, 1, &ratio); ExitInitializationMode(c);
        double t = 0.0, t0 = now();
        for (long k = 0; k < n; ++k) {
            if (DoStep(c, t, dt, 1) != fmi2OK || GetReal(c, &vr_alpha, 1, &alpha) != fmi2OK) return 3;
            t += dt;
        }
        best[rep] = now() - t0;
        Terminate(c); FreeInstance(c);
    }
    for (int i = 0; i < 5; ++i) for (int j = i + 1; j < 5; ++j) if (best[j] < best[i]) { double x = best[i]; best[i] = best[j]; best[j] = x; }
    printf("%.9g %.17g\n", best[2], alpha);
    return 0;
}
"""


def native_figures(tmp: Path) -> dict:
    """The native FMU's rows (module docstring), built and measured here."""
    from fmpy import extract, read_model_description

    import build_native
    from airfoil_rom.fmu_runner import FmuInstance

    fmu = build_native.build_native(tmp / "native", platforms=("linux64",), verbose=False)
    md = read_model_description(str(fmu))
    fdir = Path(extract(str(fmu), str(tmp / "native_x")))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    lib = fdir / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    out = {}
    for dt in (0.05, 0.5):

        def run(dt=dt):
            inst = FmuInstance(unzipdir=fdir, model_description=md, instance_name="b")
            inst.start({"speed_ratio": RATIO})
            f = inst.fmu
            n, t, a = int(round(T_END / dt)), 0.0, [vr["alpha"]]
            t0 = time.perf_counter()
            for _ in range(n):
                f.doStep(t, dt)
                f.getReal(a)
                t += dt
            seconds = time.perf_counter() - t0
            inst.close()
            return seconds

        out[f"native_fmpy_{dt}"] = sorted(run() for _ in range(3))[1]
    src, exe = tmp / "loop.c", tmp / "loop"
    src.write_text(NATIVE_LOOP_C)
    headers = ROOT / "fmu_src" / "fmi_front" / "include"
    subprocess.run(["gcc", "-O2", "-std=gnu11", f"-I{headers}", "-o", str(exe), str(src), "-ldl"], check=True)
    args = [
        str(lib),
        md.guid,
        (fdir / "resources").as_uri(),
        str(vr["speed_ratio"]),
        str(vr["alpha"]),
        str(RATIO),
    ]
    for dt in (0.1, 0.5):
        res = subprocess.run(
            [str(exe), *args, str(dt), str(int(round(T_END / dt)))],
            check=True,
            capture_output=True,
            text=True,
        )
        out[f"native_loop_{dt}"] = float(res.stdout.split()[0])
    out["native_host_0.1"] = _project_host_seconds(tmp, fdir, md, vr, 0.1)
    return out


def _project_host_seconds(tmp: Path, fdir: Path, md, vr: dict, dt: float) -> float:
    """The project's C host (tests/c_host) running the native FMU: its ``run`` command, alpha every
    step (a formatted, flushed line each), less the same script without steps (median of 3)."""
    sources = sorted((ROOT / "tests" / "c_host").glob("*.c"))
    host = tmp / "fmi_host"
    headers = ROOT / "fmu_src" / "fmi_front" / "include"
    subprocess.run(
        [
            "gcc",
            "-O2",
            "-std=gnu11",
            f"-I{headers}",
            "-o",
            str(host),
            *map(str, sources),
            "-ldl",
            "-lpthread",
            "-lm",
        ],
        check=True,
    )
    uri = (fdir / "resources").as_uri()
    ident = md.coSimulation.modelIdentifier

    def seconds(n: int) -> float:
        script = tmp / f"host-{n}.txt"
        script.write_text(
            "\n".join(
                [
                    f"load 0 {fdir} {ident}",
                    f"inst 0 0 b cs {md.guid} {uri} 0",
                    "setup 0 0",
                    "enter 0",
                    f"setr 0 {vr['speed_ratio']} {RATIO}",
                    "exit 0",
                    f"run 0 {dt} {n} {vr['alpha']}",
                    "free 0",
                ]
            )
            + "\n"
        )
        times = []
        for _ in range(3):
            with open(tmp / "host.out", "w") as sink:
                t0 = time.perf_counter()
                subprocess.run(
                    [str(host), str(script)], check=True, stdout=sink, env={"PATH": "/usr/bin:/bin"}
                )
                times.append(time.perf_counter() - t0)
        return sorted(times)[1]

    return seconds(int(round(T_END / dt))) - seconds(0)


def sweep_seconds(n_points: int = 400) -> float:
    import airfoil_rom as ar

    UL = ar.flutter_speed().speed
    t0 = time.perf_counter()
    for r in np.linspace(0.1, 0.95, n_points):
        s = ar.aeroelastic_system(r * UL)
        ar.simulate(s, s.initial_state(alpha0=math.radians(3.0)), 600.0, dt_out=0.1)
    return time.perf_counter() - t0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--before", default=None, help="another checkout (e.g. git main) to measure beside this one")
    p.add_argument("--quick", action="store_true", help="skip the sweep and the continuation branch")
    args = p.parse_args(argv)
    import airfoil_rom as ar

    s = ar.aeroelastic_system(RATIO * ar.flutter_speed().speed)
    y0 = s.initial_state(alpha0=math.radians(3.0))
    steps = int(round(T_END / H))
    with tempfile.TemporaryDirectory() as tmp:
        t_probe = probe(s, y0, Path(tmp))
    figures = {"after": library_figures(ROOT, sys.executable)}
    if args.before:
        before = Path(args.before).resolve()
        py = before / ".venv" / "bin" / "python"
        figures["before"] = library_figures(before, str(py if py.exists() else sys.executable))
    print(f"paper case, U/U_L = {RATIO}, tau 0-{T_END:g}; C ETDRK4 probe h = {H}: {t_probe * 1e3:.2f} ms "
          f"({t_probe / steps * 1e6:.3f} us/step)")  # fmt: skip
    print(f"{'case':44s} {'checkout':8s} {'seconds':>9s} {'us/step':>9s} {'x probe':>8s}")
    for label, key, n in (("simulate, dt_out 0.1", "simulate", steps),
                          ("pythonfmu FMU (fmpy FMU2Slave), comm 0.05", "fmu_0.05", int(T_END / 0.05)),
                          ("pythonfmu FMU (fmpy FMU2Slave), comm 0.5", "fmu_0.5", int(T_END / 0.5)),
                          ("  comm 0.05, whole run (instantiate..free)", "fmu_0.05_run", int(T_END / 0.05)),
                          ("  comm 0.5, whole run (instantiate..free)", "fmu_0.5_run", int(T_END / 0.5)),
                          ("  comm 0.05, moment_ext set every step", "fmu_0.05_set", int(T_END / 0.05))):  # fmt: skip
        for which, fig in figures.items():
            if key not in fig:  # a checkout whose benchmark has no such figure
                continue
            sec = fig[key]
            aim = "  (target <= 10x)" if key == "fmu_0.05" else ""
            print(f"{label:44s} {which:8s} {sec:9.3f} {sec / n * 1e6:9.2f} {sec / t_probe:8.1f}{aim}")
    with tempfile.TemporaryDirectory() as tmp:
        native = native_figures(Path(tmp))
    for label, key, n, target in (
        ("native FMU (fmpy FMU2Slave), comm 0.5", "native_fmpy_0.5", int(T_END / 0.5), 3.0),
        ("native FMU (fmpy FMU2Slave), comm 0.05", "native_fmpy_0.05", int(T_END / 0.05), None),
        ("native FMU (C loop), comm 0.1", "native_loop_0.1", int(T_END / 0.1), 2.0),
        ("native FMU (C loop), comm 0.5", "native_loop_0.5", int(T_END / 0.5), None),
        ("native FMU (project C host, run), comm 0.1", "native_host_0.1", int(T_END / 0.1), None),
    ):
        sec = native[key]
        aim = f"  (target <= {target:g}x)" if target else ""
        print(f"{label:44s} {'after':8s} {sec:9.3f} {sec / n * 1e6:9.2f} {sec / t_probe:8.1f}{aim}")
    if not args.quick:
        print(f"400-point bifurcation sweep (simulate, tau 0-600 each): {sweep_seconds():.1f} s")
        res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "continuation.py")], capture_output=True, text=True)
        print("benchmarks/continuation.py:\n" + res.stdout.strip())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
