"""The native FMU through importers other than fmpy's Python API: libcosim (a C++ co-simulation
library, through libcosimpy) and the ``fmpy simulate`` command line, each in a process of its own.

Reference: the pythonfmu FMU through fmpy's ``FMU2Slave`` (tests/fmu_instance.py) on the same case,
which runs the library in Python; the tolerance is the issue's for the two FMUs' agreement (1e-9 rad
in alpha, 1e-8 in lift), well above what they differ by (1e-13, tests/test_native_fmu_agreement.py).
The native FMU is the default lattice's, built once per process (tests/native_lib.py).
"""

from __future__ import annotations

import csv
import json
import platform
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmu_instance import Instance, fmpy_simulate_command  # noqa: E402
from native_lib import native_fmu  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
NAMES = ("h", "alpha", "lift")
TOL = {"h": 1e-9, "alpha": 1e-9, "lift": 1e-8}

pytestmark = pytest.mark.skipif(
    platform.system() != "Linux" or platform.machine() != "x86_64", reason="linux64 binaries run here"
)


def _python_fmu_run(fmu_dir, md, dt, n, start=None):
    inst = Instance(fmu_dir, md, start_values=start)
    try:
        return inst.run(dt, n, names=NAMES)
    finally:
        inst.close()


def _run(cmd, timeout=240):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def test_libcosim_runs_the_native_fmu_as_the_pythonfmu_fmu_runs(fmu_dir, md):
    pytest.importorskip("libcosimpy")
    dt, n = 0.05, 4000
    code = f"""
        import json
        from libcosimpy.CosimEnums import CosimVariableType
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy.CosimSlave import CosimLocalSlave

        log_output_level(CosimLogLevel.ERROR)
        ex = CosimExecution.from_step_size({int(round(dt * 1e9))})
        i = ex.add_local_slave(CosimLocalSlave(fmu_path={str(native_fmu())!r}, instance_name="wing"))
        refs = {{v.name.decode(): v.reference for v in ex.slave_variables(i)}}
        obs = CosimObserver.create_time_series()
        ex.add_observer(obs)
        for name in {list(NAMES)!r}:
            obs.start_time_series(i, refs[name], CosimVariableType.REAL)
        assert ex.step({n})
        out = {{}}
        for name in {list(NAMES)!r}:
            _, steps, values = obs.time_series_real_samples(i, refs[name], from_step=0, sample_count={n + 1})
            out[name] = [list(steps), list(values)]
        print("RESULT" + json.dumps(out))
    """
    proc = _run([sys.executable, "-c", textwrap.dedent(code)])
    assert proc.returncode == 0, proc.stdout + proc.stderr
    line = next(x for x in proc.stdout.splitlines() if x.startswith("RESULT"))
    cosim = json.loads(line[len("RESULT") :])
    ours = _python_fmu_run(fmu_dir, md, dt, n)
    for j, name in enumerate(NAMES):
        steps, values = cosim[name]
        assert len(values) >= n - 1
        got = ours[np.array(steps, dtype=int), j]
        assert np.abs(np.array(values) - got).max() <= TOL[name], name


def test_fmpy_command_line_runs_the_native_fmu(fmu_dir, md, tmp_path):
    out = tmp_path / "native.csv"
    cmd = fmpy_simulate_command(native_fmu(), 200, 0.05, {"alpha0": 0.04, "speed_ratio": 0.8}, NAMES, out)
    proc = _run(cmd)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    with out.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) >= 4000
    ours = _python_fmu_run(fmu_dir, md, 0.05, 4000, start={"alpha0": 0.04, "speed_ratio": 0.8})
    for j, name in enumerate(NAMES):
        got = np.array([float(r[name]) for r in rows[:4001]])
        assert np.abs(got - ours[:, j]).max() <= TOL[name], name
