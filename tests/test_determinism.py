"""Determinism of the FMU: bit-identical runs across processes, across instances, and after
saving and restoring (and serialising) the FMU state. Listed in ``docs/reliability.md``.
"""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from robustness_helpers import (
    DT,
    INPUTS,
    child_lines,
    digest,
    needs_fmu,
    open_fmu,
    run_child,
)

fmpy = pytest.importorskip("fmpy")
from fmu_instance import OUTPUTS, Instance  # noqa: E402


def scenario(inst, n=1500) -> np.ndarray:
    """A busy run: inputs that change every step, variable steps, a change of U halfway."""
    vin, vout = inst.vr(*INPUTS), inst.vr(*OUTPUTS)
    U2 = 1.2 * inst.get("U")[0]
    rows = []
    for k in range(n):
        inst.fmu.setReal(
            vin, [1e-3 * math.sin(0.07 * k), 1e-3 * math.sin(0.05 * k), 1e-3 * math.cos(0.03 * k)]
        )
        if k == n // 2:
            inst.set(U=U2)
        dt = 0.08 if k % 3 == 0 else 0.05
        inst.fmu.doStep(inst.t, dt)
        inst.t += dt
        rows.append(inst.fmu.getReal(vout))
    return np.array(rows)


def child_scenario(fmu_path, n):
    """Child process: the scenario from a fresh instance; prints its digest."""
    with tempfile.TemporaryDirectory() as tmp:
        fdir, md = open_fmu(fmu_path, tmp)
        inst = Instance(fdir, md, name="child")
        out = scenario(inst, int(n))
        inst.close()
    print("DIGEST" + json.dumps(digest(out)))


def child_continue_state(fmu_path, blob_file, n):
    """Child process: de-serialise a state into a fresh instance and continue it."""
    with tempfile.TemporaryDirectory() as tmp:
        fdir, md = open_fmu(fmu_path, tmp)
        inst = Instance(fdir, md, name="child", initialize=False)
        inst.fmu.setFMUstate(inst.fmu.deSerializeFMUstate(Path(blob_file).read_bytes()))
        out = inst.run(DT, int(n))
        inst.close()
    print("DIGEST" + json.dumps(digest(out)))


@needs_fmu
@pytest.mark.slow
def test_bit_identical_across_processes(fmu_path, fmu_dir, md):
    n = 1500
    runs = [run_child(__name__, "child_scenario", fmu_path, n) for _ in range(2)]
    digests = []
    for proc in runs:
        assert proc.returncode == 0, proc.stderr[-3000:]
        digests += child_lines(proc, "DIGEST")
    inst = Instance(fmu_dir, md, name="here")
    here = digest(scenario(inst, n))
    inst.close()
    assert digests == [here, here]


@needs_fmu
def test_bit_identical_across_instances(fmu_dir, md):
    a, b = Instance(fmu_dir, md, name="a"), Instance(fmu_dir, md, name="b")
    vout = a.vr(*OUTPUTS)
    ya, yb = [], []
    for k in range(600):  # interleaved, with inputs on one of them only for a while
        if k == 300:
            b.set(moment_ext=1e-3)
        if k == 400:
            b.set(moment_ext=0.0)
        for inst, rows in ((a, ya), (b, yb)):
            inst.fmu.doStep(inst.t, DT)
            inst.t += DT
            rows.append(inst.fmu.getReal(vout))
    a.close()
    b.close()
    c = Instance(fmu_dir, md, name="c")  # after both are gone
    yc = c.run(DT, 600)[1:]
    c.close()
    assert np.array_equal(np.array(ya[:300]), np.array(yb[:300]))
    assert not np.array_equal(np.array(ya[300:]), np.array(yb[300:]))
    assert np.array_equal(np.array(ya), yc)


@pytest.mark.slow  # seconds to a minute on 2 cores: make test-slow, .ci/run
@needs_fmu
def test_state_save_restore_after_ten_thousand_steps(fmu_dir, md, fmu_path, tmp_path):
    inst = Instance(fmu_dir, md, name="long")
    vin = inst.vr(*INPUTS)
    for k in range(10_000):
        inst.fmu.setReal(
            vin, [1e-4 * math.sin(0.01 * k), 1e-4 * math.cos(0.02 * k), 1e-4 * math.sin(0.03 * k)]
        )
        inst.fmu.doStep(inst.t, DT)
        inst.t += DT
    t_snap = inst.t
    state = inst.fmu.getFMUstate()
    blob = inst.fmu.serializeFMUstate(state)
    assert inst.fmu.serializeFMUstate(state) == blob  # serialising is deterministic
    first = inst.run(DT, 1000)

    inst.set(U=1.1 * inst.get("U")[0], force_ext=1e-3)  # wander off, then come back
    inst.run(DT, 100)
    inst.fmu.setFMUstate(state)
    inst.t = t_snap
    assert np.array_equal(inst.run(DT, 1000), first)
    inst.fmu.freeFMUstate(state)
    inst.close()

    other = Instance(fmu_dir, md, name="other", start_values={"U": 1.0})
    other.run(DT, 10)  # an initialised instance with another (tunable) U takes the state over
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(blob))
    other.t = t_snap
    assert np.array_equal(other.run(DT, 1000), first)
    other.close()

    path = tmp_path / "state.bin"
    path.write_bytes(blob)
    proc = run_child(__name__, "child_continue_state", fmu_path, path, 1000)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert child_lines(proc, "DIGEST") == [digest(first)]
