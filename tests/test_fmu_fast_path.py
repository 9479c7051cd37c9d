"""The front's doStep fast path (fmu_src/fmi_front/front_fast.c, docs/fmi_host.md) against the
slave's Python path: the same runs with ``AIRFOIL_FMU_FAST_PATH=0`` (read at fmi2Instantiate, every
step through Python) and with the fast path on must give the same outputs bit for bit.

This is a consistency check of two paths through the same kernel (the fast path calls the kernel's
``ak_advance`` and ``ak_outputs`` itself, the Python path through the session): np.array_equal, no
tolerance. That the fast path did take steps is checked from the front's own count
(fmi2Terminate's information message), so that equality cannot come from the path never being used.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated
from fmu_instance import FMI_DISCARD, FMI_ERROR, FMI_WARNING, Instance

ALL_OUTPUTS = ("h", "alpha", "hdot", "alphadot", "lift", "moment", "Qh", "Qa", "beta", "hinge_moment")
COUNT = re.compile(r"(\d+) of (\d+) steps were taken by the doStep fast path, and (\d+) sets")
TIMED = re.compile(r"initialised in [0-9.]+ ms")  # the one message with a time in it


def _open(monkeypatch, fmu_dir, md, fast: bool, **start_values) -> Instance:
    monkeypatch.setenv("AIRFOIL_FMU_FAST_PATH", "1" if fast else "0")
    inst = Instance(fmu_dir, md, start_values=start_values or None)
    inst.fmu.setDebugLogging(True, [])  # the front's count is an information message
    return inst


def _fast_count(inst: Instance) -> tuple[int, int, int]:
    """(steps by the fast path, steps, sets of inputs by the fast path) of the instance, from
    fmi2Terminate's message."""
    inst.fmu.terminate()
    found = [COUNT.search(m) for _, m in inst.messages]
    found = [f for f in found if f]
    assert found, inst.log()
    return tuple(int(found[-1].group(i)) for i in (1, 2, 3))


def _both(monkeypatch, fmu_dir, md, scenario, start_values=None):
    """(slow, fast) results of ``scenario(inst)`` and the fast path's count of the fast run."""
    out = []
    for fast in (False, True):
        inst = _open(monkeypatch, fmu_dir, md, fast, **(start_values or {}))
        result = scenario(inst)
        count = _fast_count(inst)
        inst.fmu.freeInstance()
        log = [(s, TIMED.sub("initialised", m)) for s, m in inst.messages if not COUNT.search(m)]
        out.append((result, count, log))
    (slow, slow_count, slow_log), (fast, fast_count, fast_log) = out
    assert slow_count[0] == slow_count[2] == 0
    assert slow_log == fast_log  # the same messages, apart from the count
    return slow, fast, fast_count


def _record(inst: Instance, dt: float, n: int, before_step=None) -> np.ndarray:
    vrs = inst.vr(*ALL_OUTPUTS)
    rows = np.empty((n, len(vrs)))
    for i in range(n):
        if before_step is not None:
            before_step(inst, i)
        inst.fmu.doStep(inst.t, dt)
        inst.t += dt
        rows[i] = inst.fmu.getReal(vrs)
    return rows


def test_a_long_run_is_the_python_path_bit_for_bit(monkeypatch, fmu_dir, md):
    """The paper case at the default U (0.3 U_L), 8000 steps of 0.05 (tau 0-400, with freeplay
    crossings every period): every output after every step equal."""
    slow, fast, (n_fast, n, n_sets) = _both(monkeypatch, fmu_dir, md, lambda inst: _record(inst, 0.05, 8000))
    assert np.array_equal(slow, fast)
    assert n_fast == n == 8000
    assert np.ptp(slow[:, 1]) > 0.01  # it moves (alpha, rad)


def test_inputs_set_every_step_flap_and_force(monkeypatch, fmu_dir, md):
    """A controller's pattern: flap_cmd (a sine) and force_ext set before every step, a gust
    change now and then (the uniform gust's first-order hold goes through Python), then held."""

    def drive(inst, i):
        t = inst.t
        inst.set(flap_cmd=0.02 * math.sin(0.7 * t), force_ext=1e-3 * math.cos(0.3 * t))
        if i % 250 == 0:
            inst.set(gust=0.01 * math.sin(0.01 * i))

    slow, fast, (n_fast, n, n_sets) = _both(
        monkeypatch, fmu_dir, md, lambda inst: _record(inst, 0.05, 3000, drive), {"flap": True}
    )
    assert np.array_equal(slow, fast)
    assert np.ptp(slow[:, ALL_OUTPUTS.index("beta")]) > 0.01
    # every step but those with the gust's hold moving (the step after a change, and the next,
    # which ends the hold's slope) by the fast path; the sets of flap_cmd and force_ext too
    # (one fmi2SetReal each), but after a gust change, while the hold moves
    assert n == 3000 and n_fast >= 3000 - 2 * 12
    assert n_sets >= 2 * (3000 - 2 * 12)


def test_input_derivatives_go_through_python(monkeypatch, fmu_dir, md):
    """Inputs with a slope (fmi2SetRealInputDerivatives) need the slave's ramp checks and read-back:
    those steps go through Python, and the held ones after them by the fast path again."""

    def scenario(inst):
        first = _record(inst, 0.05, 100)
        vr = inst.vr("moment_ext")
        inst.fmu.setRealInputDerivatives(vr, [1], [1e-4])
        ramp = _record(inst, 0.05, 100)
        inst.fmu.setRealInputDerivatives(vr, [1], [0.0])
        held = _record(inst, 0.05, 100)
        return np.vstack([first, ramp, held])

    slow, fast, (n_fast, n, n_sets) = _both(monkeypatch, fmu_dir, md, scenario)
    assert np.array_equal(slow, fast)
    assert n == 300 and n_fast == 200


def test_speed_ratio_changed_mid_run(monkeypatch, fmu_dir, md):
    def scenario(inst):
        a = _record(inst, 0.05, 1000)
        inst.set(speed_ratio=0.5)
        b = _record(inst, 0.05, 1000)
        inst.set(speed_ratio=0.2)
        return np.vstack([a, b, _record(inst, 0.05, 1000)])

    slow, fast, (n_fast, n, n_sets) = _both(monkeypatch, fmu_dir, md, scenario, {"speed_ratio": 0.3})
    assert np.array_equal(slow, fast)
    assert n_fast == n == 3000


def test_state_round_trip(monkeypatch, fmu_dir, md):
    """fmi2GetFMUstate after fast steps, more fast steps, fmi2SetFMUstate back and the same steps
    again (and a serialized copy into a new instance's run): the repeat equals the first pass."""

    def scenario(inst):
        _record(inst, 0.05, 500)
        inst.set(force_ext=2e-3)  # set by the fast path, read back by the slave for the state
        state, t = inst.fmu.getFMUstate(), inst.t
        blob = inst.fmu.serializeFMUstate(state)
        first = _record(inst, 0.05, 500)
        inst.fmu.setFMUstate(state)
        inst.t = t
        again = _record(inst, 0.05, 500)
        inst.fmu.freeFMUstate(state)
        copy = inst.fmu.deSerializeFMUstate(blob)
        inst.fmu.setFMUstate(copy)
        inst.fmu.freeFMUstate(copy)
        inst.t = t
        third = _record(inst, 0.05, 500)
        assert np.array_equal(first, again) and np.array_equal(first, third)
        return first

    slow, fast, (n_fast, n, n_sets) = _both(monkeypatch, fmu_dir, md, scenario)
    assert np.array_equal(slow, fast)
    assert n_fast == n == 2000 and n_sets == 1


def test_convected_gust(monkeypatch, fmu_dir, md):
    """The convected gust's delay line advances in the kernel: a sharp-edged gust set once, then
    held, crosses the chord on fast steps."""

    def scenario(inst):
        a = _record(inst, 0.05, 100)
        inst.set(gust=0.01)
        return np.vstack([a, _record(inst, 0.05, 900)])

    slow, fast, (n_fast, n, n_sets) = _both(monkeypatch, fmu_dir, md, scenario, {"gust_convected": True})
    assert np.array_equal(slow, fast)
    assert n_fast == n == 1000
    lift = slow[:, ALL_OUTPUTS.index("lift")]
    assert abs(lift[100] - lift[99]) > 1e-4  # the gust arrived


def test_divergent_run_ends_with_discard_at_the_same_time(monkeypatch, fmu_dir, md, U_L):
    """A divergent motion found on a fast step: fmi2Discard with the same message, the same
    fmi2LastSuccessfulTime and the same outputs (the last state inside the bounds) as the Python
    path; the instance is then in the failed phase either way."""

    def scenario(inst):
        rows = []
        with pytest.raises(FMICallException) as exc:
            while True:
                rows.append(_record(inst, 0.5, 1)[0])
        assert exc.value.status == FMI_DISCARD
        assert inst.fmu.getBooleanStatus(fmi2Terminated)
        last = inst.fmu.getRealStatus(fmi2LastSuccessfulTime)
        outputs = inst.fmu.getReal(inst.vr(*ALL_OUTPUTS))
        with pytest.raises(FMICallException):
            inst.fmu.doStep(inst.t + 0.5, 0.5)
        assert "divergent motion" in inst.log(FMI_DISCARD)
        return np.array(rows), last, np.array(outputs)

    start = {"U": 1.2 * U_L, "alpha_s": 0.0, "eta_k": 0.0}
    (rows_s, last_s, out_s), (rows_f, last_f, out_f), (n_fast, n, n_sets) = _both(
        monkeypatch, fmu_dir, md, scenario, start
    )
    assert np.array_equal(rows_s, rows_f) and last_s == last_f and np.array_equal(out_s, out_f)
    assert len(rows_s) > 10 and n_fast == len(rows_s)  # the failing step: counted, not fast


def test_steps_the_slave_must_see_still_reach_it(monkeypatch, fmu_dir, md):
    """With the fast path on: a doStep at another time than the FMU's is warned about (once), a
    step longer than the limit of internal steps is refused with fmi2Error, and the run goes on."""
    inst = _open(monkeypatch, fmu_dir, md, True)
    _record(inst, 0.05, 10)
    inst.fmu.doStep(inst.t + 1.0, 0.05)
    inst.t += 0.05
    assert "but the FMU is at tau" in inst.log(FMI_WARNING)
    with pytest.raises(FMICallException) as exc:
        inst.fmu.doStep(inst.t, 1e9)
    assert exc.value.status == FMI_ERROR and "internal steps" in inst.errors()
    _record(inst, 0.05, 10)
    n_fast, n, _ = _fast_count(inst)
    assert n == 22 and n_fast == 20
    inst.fmu.freeInstance()


@pytest.mark.parametrize(
    "changes", [{}, {"flap": True}, {"gust_convected": True}], ids=["paper", "flap", "convected"]
)
def test_the_kernels_output_map_is_the_formula_of_the_outputs(changes):
    """``ak_outputs`` (kernel/outputs.c, which both paths call) against the outputs' definitions
    written here from the kernel's state y and loads (l, m, m_h of Eq. 30): h, alpha, their rates,
    c_l = l/U^2, c_m = m/(2 U^2), Qh = -l/(pi mu r_alpha^2), Qa = m/(pi mu r_alpha^2), beta and
    c_h = m_h/(2 U^2), with inputs set and after steps. The operations are the same, so the
    values agree to rounding: 1e-15 relative to each output's scale admits a compiler's
    contraction into fused multiply-adds."""
    from airfoil_rom.cosim.session import CoSimSession
    from airfoil_rom.cosim.spec import parameter_defaults

    s = CoSimSession(dict(parameter_defaults(), alpha0=0.05, **changes))
    s.set_input("moment_ext", 2e-3)
    s.set_input("gust", 0.01)
    if changes.get("flap"):
        s.set_input("flap_cmd", 0.03)
    for step in range(40):
        s.advance(0.05 if step % 3 else 0.37)
        integ, system = s.integrator, s.system
        y, (l, m, mh) = integ.y, integ.loads()
        U, inv = system.U, 1.0 / (math.pi * system.section.mu * system.section.r_alpha**2)
        beta = 0.0 if system.flap is None else y[system.i_beta]
        expected = [y[system.i_h], y[system.i_alpha], y[system.i_hdot], y[system.i_alphadot],
                    l / U**2, m / (2 * U**2), -inv * l, inv * m, beta, mh / (2 * U**2)]  # fmt: skip
        got = np.array(s.output_values())
        scale = np.maximum(np.abs(expected), 1e-300)
        assert np.all(np.abs(got - expected) <= 1e-15 * scale), (step, got - expected)
        assert np.all(np.isfinite(got))


def test_input_sets_the_slave_must_see_still_reach_it(monkeypatch, fmu_dir, md):
    """With the fast path armed, a set the slave would refuse (out of range, flap_cmd without the
    flap) or that needs it (the gust, a parameter) goes to the slave: the same errors and values
    as with the fast path off; a value set by the fast path reads back, also through the slave
    (fmi2GetReal of a variable the channel does not serve)."""

    def scenario(inst):
        _record(inst, 0.05, 20)
        inst.set(moment_ext=1e-3)
        values = [inst.get("moment_ext")[0]]
        for bad in ({"moment_ext": 1e9}, {"flap_cmd": 0.1}):
            with pytest.raises(FMICallException):
                inst.set(**bad)
        inst.set(gust=0.02)
        values += inst.get("moment_ext", "flap_cmd", "gust", "U_L")
        rows = _record(inst, 0.05, 20)
        return np.concatenate([np.array(values), rows.ravel()]), inst.errors()

    (slow, slow_err), (fast, fast_err), (n_fast, n, n_sets) = _both(monkeypatch, fmu_dir, md, scenario)
    assert np.array_equal(slow, fast) and slow_err == fast_err
    assert "moment_ext" in slow_err and "flap_cmd" in slow_err
    assert n_sets == 1 and n == 40 and n_fast >= 38
