"""The AeroelasticAirfoil FMU through importers other than fmpy's Python API.

The ``fmpy simulate`` command line, a fresh process without an installed airfoil_rom,
libcosimpy, a host process that must exit cleanly, and a C host with a preloaded libpython;
each compared with the library's own integration (``airfoil_rom.simulate``) of the same case
or with the FMU through fmpy's ``FMU2Slave`` (tests/fmu_instance.py). The FMU is built once
per session (``build_fmu.build``, tests/conftest.py).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]

fmpy = pytest.importorskip("fmpy")
from fmu_instance import Instance, fmpy_simulate_command, reference  # noqa: E402

pytestmark = pytest.mark.skipif(
    platform.system() != "Linux" or platform.machine() != "x86_64",
    reason="the FMU ships a Linux x86-64 binary with the status front",
)


def _run_python(code: str, timeout=240) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=ROOT,
    )


def test_fmpy_command_line(fmu_path, start, tmp_path):
    out = tmp_path / "cli.csv"
    cmd = fmpy_simulate_command(fmu_path, 50, 0.05, {"alpha0": 0.04}, ("h", "alpha", "lift"), out)
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr
    data = np.genfromtxt(out, delimiter=",", names=True)
    ref = reference(start, 50.0, 0.05, alpha0=0.04)
    assert np.abs(data["alpha"] - ref.alpha).max() < 1e-10
    assert np.abs(data["lift"] - ref.loads()["cl"]).max() < 1e-9

    bad = subprocess.run(
        cmd[:-2] + [str(tmp_path / "bad.csv"), "--start-values", "U", "-1"],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert bad.returncode != 0
    assert "invalid parameter: U = -1" in bad.stdout + bad.stderr


def test_bundled_library_needs_only_numpy_and_scipy(fmu_path):
    """A fresh process where ``import airfoil_rom`` fails runs the FMU from its bundle."""
    proc = _run_python(f"""
        import sys, time
        sys.modules["airfoil_rom"] = None  # an installed airfoil_rom would be found otherwise
        t0 = time.perf_counter()
        from fmpy import simulate_fmu
        r = simulate_fmu({str(fmu_path)!r}, stop_time=10.0, output_interval=0.05,
                         output=["alpha"])
        print("OK", len(r), r["alpha"][-1], time.perf_counter() - t0)
        assert not any(m == "airfoil_rom" or m.startswith("airfoil_rom.")
                       for m in sys.modules if sys.modules[m] is not None)
    """)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.startswith("OK 201"), proc.stdout


def test_libcosimpy_run_equals_fmpy(fmu_path, fmu_dir, md):
    pytest.importorskip("libcosimpy")
    dt, n = 0.05, 1000
    proc = _run_python(f"""
        import json
        from libcosimpy.CosimEnums import CosimVariableType
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy.CosimSlave import CosimLocalSlave

        log_output_level(CosimLogLevel.ERROR)
        ex = CosimExecution.from_step_size({int(round(dt * 1e9))})
        i = ex.add_local_slave(CosimLocalSlave(fmu_path={str(fmu_path)!r}, instance_name="wing"))
        refs = {{v.name.decode(): v.reference for v in ex.slave_variables(i)}}
        obs = CosimObserver.create_time_series()
        ex.add_observer(obs)
        names = ["h", "alpha", "lift"]
        for name in names:
            obs.start_time_series(i, refs[name], CosimVariableType.REAL)
        assert ex.step({n})
        out = {{}}
        for name in names:
            _, steps, values = obs.time_series_real_samples(i, refs[name], from_step=0,
                                                            sample_count={n + 1})
            out[name] = [list(steps), list(values)]
        print("RESULT" + json.dumps(out))
    """)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    line = next(x for x in proc.stdout.splitlines() if x.startswith("RESULT"))
    cosim = json.loads(line[len("RESULT") :])
    inst = Instance(fmu_dir, md)
    ours = inst.run(dt, n, names=("h", "alpha", "lift"))
    inst.close()
    for j, name in enumerate(("h", "alpha", "lift")):
        steps, values = cosim[name]
        assert len(values) >= n - 1
        got = ours[np.array(steps, dtype=int), j]
        scale = np.abs(ours[:, j]).max()
        assert np.abs(np.array(values) - got).max() <= 1e-10 * scale, name


EXIT_CHECK = """
import sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
fmu, ident = sys.argv[1], sys.argv[2]
d = extract(fmu)
md = read_model_description(fmu)
for j in range(2):
    f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=ident, instanceName="x")
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    f.doStep(0.0, 0.5)
    f.terminate()
    f.freeInstance()
print("done")
"""


@pytest.mark.slow  # seconds to a minute on 2 cores: make test-slow, .ci/run
def test_host_process_exits_cleanly(fmu_path):
    """pythonfmu 0.7.0's library writes into freed memory at process exit (its static
    shared_ptr is reset from an ELF destructor after the C++ exit handlers destroyed it);
    the status front resets it first. Through the front the host exits with 0; the bare
    pythonfmu library, loaded directly, typically aborts."""
    runs = [
        subprocess.run(
            [sys.executable, "-c", EXIT_CHECK, str(fmu_path), "AeroelasticAirfoil"],
            capture_output=True,
            text=True,
            timeout=240,
        )
        for _ in range(3)
    ]
    for r in runs:
        assert r.returncode == 0 and "done" in r.stdout, (r.returncode, r.stderr[-2000:])
    bare = subprocess.run(
        [sys.executable, "-c", EXIT_CHECK, str(fmu_path), "AeroelasticAirfoil_pythonfmu"],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert "done" in bare.stdout  # the results are not affected, only the exit


C_HOST = r"""
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
typedef void *C;
typedef unsigned int VR;
typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*alloc)(size_t, size_t);
    void (*release)(void *);
    void *step_finished;
    void *env;
} Callbacks;
static void logger(void *env, const char *name, int status, const char *cat, const char *msg, ...)
{
    va_list ap;
    va_start(ap, msg);
    printf("LOG %d ", status);
    vprintf(msg, ap);
    printf("\n");
    va_end(ap);
}
int main(int argc, char **argv)
{
    /* argv: library, resource URI, value reference of alpha, of mu, mu value */
    void *h = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!h) { printf("dlopen: %s\n", dlerror()); return 2; }
    C (*inst)(const char *, int, const char *, const char *, const Callbacks *, int, int) =
        dlsym(h, "fmi2Instantiate");
    int (*setup)(C, int, double, double, int, double) = dlsym(h, "fmi2SetupExperiment");
    int (*enter)(C) = dlsym(h, "fmi2EnterInitializationMode");
    int (*leave)(C) = dlsym(h, "fmi2ExitInitializationMode");
    int (*step)(C, double, double, int) = dlsym(h, "fmi2DoStep");
    int (*get)(C, const VR *, size_t, double *) = dlsym(h, "fmi2GetReal");
    int (*set)(C, const VR *, size_t, const double *) = dlsym(h, "fmi2SetReal");
    int (*terminate)(C) = dlsym(h, "fmi2Terminate");
    void (*release)(C) = dlsym(h, "fmi2FreeInstance");
    Callbacks cb = {logger, calloc, free, NULL, NULL};
    C c = inst("c_host", 1, argv[6], argv[2], &cb, 0, 0); /* argv[6]: the GUID */
    if (!c) { printf("instantiate failed\n"); return 3; }
    VR alpha = (VR)atoi(argv[3]), mu = (VR)atoi(argv[4]);
    double mu_value = atof(argv[5]), t = 0.0, value = 0.0;
    setup(c, 0, 0.0, 0.0, 0, 0.0);
    enter(c);
    set(c, &mu, 1, &mu_value);
    int s = leave(c);
    printf("EXIT %d\n", s);
    for (int i = 0; s == 0 && i < 200; ++i, t += 0.05) s = step(c, t, 0.05, 1);
    get(c, &alpha, 1, &value);
    printf("ALPHA %.17g\n", value);
    printf("TERMINATE %d\n", terminate(c));
    release(c);
    return 0;
}
"""


@pytest.mark.slow
def test_non_python_importer_with_preloaded_libpython(fmu_dir, md, start, tmp_path):
    """A C host needs LD_PRELOAD of libpython, PYTHONHOME (else the embedded interpreter may
    take another Python's standard library from PATH) and PYTHONPATH to numpy and scipy."""
    import shutil
    import sysconfig

    cc = shutil.which("cc") or shutil.which("gcc")
    libdir, ldlib = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")
    libpython = Path(libdir or "", ldlib or "")
    if not cc or not sysconfig.get_config_var("Py_ENABLE_SHARED") or not libpython.is_file():
        pytest.skip("needs a C compiler and a shared libpython")
    src = tmp_path / "host.c"
    src.write_text(C_HOST)
    exe = tmp_path / "host"
    subprocess.run([cc, "-o", str(exe), str(src), "-ldl"], check=True, capture_output=True)
    import numpy
    import scipy

    site = {str(Path(numpy.__file__).parents[1]), str(Path(scipy.__file__).parents[1])}
    env = {
        "LD_PRELOAD": str(libpython),
        "PYTHONHOME": sys.base_prefix,
        "PYTHONPATH": ":".join(sorted(site)),
        "PATH": "/usr/bin:/bin",
    }
    # the same BLAS set-up as this process (a machine may pin OpenBLAS's core type): the run
    # is compared with the library's in this process bit for bit
    env.update({k: v for k, v in os.environ.items() if k.startswith(("OPENBLAS_", "OMP_", "MKL_"))})
    vr = {v.name: v.valueReference for v in md.modelVariables}
    lib = fmu_dir / "binaries" / "linux64" / "AeroelasticAirfoil.so"
    uri = (fmu_dir / "resources").as_uri()

    def run(mu):
        return subprocess.run(
            [str(exe), str(lib), uri, str(vr["alpha"]), str(vr["mu"]), repr(mu), md.guid],
            capture_output=True,
            text=True,
            env=env,
            timeout=240,
        )

    ok = run(start["mu"])
    assert ok.returncode == 0, (ok.returncode, ok.stdout, ok.stderr[-2000:])
    assert "EXIT 0" in ok.stdout
    alpha = float(ok.stdout.split("ALPHA ")[1].split()[0])
    assert alpha == reference(start, 10.0, 0.05).alpha[-1]
    bad = run(-1.0)
    assert bad.returncode == 0, (bad.returncode, bad.stdout, bad.stderr[-2000:])
    assert "EXIT 3" in bad.stdout and "invalid parameter: mu = -1" in bad.stdout
