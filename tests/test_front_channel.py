"""The status front's shared channel: status without a Python call, outputs served from memory.

White-box: the Python slave instance behind an fmpy FMU2Slave is found through the
garbage collector (by instance name) and its ``get_real`` / ``get_integer`` are
wrapped with counters, so the tests see which calls reach Python. What they
assert is the contract of the channel: after a step the outputs are answered
from memory with exactly the values the slave computes, and any call that may
change them (inputs, U, state restore, reset) makes the next read go to the slave.
"""

from __future__ import annotations

import gc
import uuid

import numpy as np
import pytest
from fmu_instance import FMI_ERROR, OUTPUTS, Instance

pytestmark = pytest.mark.skipif("sys.platform != 'linux'", reason="the status front is built for Linux only")


def _slave(name: str, old=None):
    """The Python instance named ``name`` (after a reset: the one that is not ``old``)."""
    found = [
        o
        for o in gc.get_objects()
        if type(o).__name__ == "AeroelasticAirfoil"
        and getattr(o, "instance_name", None) == name
        and (o is not old or old is None)
    ]
    assert len(found) <= 1, f"{len(found)} slave instances named {name}"
    return found[0] if found else old


class Counted:
    """Count the calls of the slave's get_real and get_integer (instance attributes shadow them)."""

    def __init__(self, slave):
        self.slave, self.real, self.integer = slave, 0, 0
        cls = type(slave)

        def get_real(vrs):
            self.real += 1
            return cls.get_real(slave, vrs)

        def get_integer(vrs):
            self.integer += 1
            return cls.get_integer(slave, vrs)

        slave.get_real, slave.get_integer = get_real, get_integer


def _name() -> str:
    return f"channel-{uuid.uuid4().hex}"  # unique: pythonfmu leaks old instances


@pytest.fixture()
def counted(fmu_dir, md):
    name = _name()
    inst = Instance(fmu_dir, md, name=name)
    c = Counted(_slave(name))
    yield inst, c
    inst.close()


def test_the_front_binds_the_channel(counted):
    inst, c = counted
    assert c.slave._channel is not None
    inst.run(0.05, 20)
    assert c.integer == 0  # no status query into Python after any call


def test_outputs_after_a_step_come_from_memory_and_equal_the_slave(counted):
    inst, c = counted
    inst.fmu.doStep(0.0, 0.05)
    inst.t = 0.05
    served = inst.get(*OUTPUTS)
    assert c.real == 0
    assert inst.get("alpha", "lift") == [served[1], served[4]] and c.real == 0  # any subset, any order
    direct = type(c.slave).get_real(c.slave, inst.vr(*OUTPUTS))
    assert served == direct


def test_a_non_output_goes_to_the_slave(counted):
    inst, c = counted
    inst.fmu.doStep(0.0, 0.05)
    U, alpha = inst.get("U", "alpha")
    assert c.real == 1 and U == c.slave._session.U


@pytest.mark.parametrize(
    "change",
    ["input", "U", "restore", "reset"],
)
def test_a_change_makes_the_next_read_go_to_the_slave(counted, change):
    inst, c = counted
    inst.run(0.05, 10)
    state = inst.fmu.getFMUstate()
    inst.run(0.05, 10)
    before = inst.get(*OUTPUTS)
    n = c.real
    if change == "input":
        inst.set(moment_ext=1e-3)  # the loads feed through at once
    elif change == "U":
        inst.set(U=1.1 * c.slave._session.U)
    elif change == "restore":
        inst.fmu.setFMUstate(state)
    else:
        inst.fmu.reset()
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        inst.fmu.exitInitializationMode()
        c = Counted(_slave(c.slave.instance_name, old=c.slave))  # reset may make a new instance
        n = c.real
    after = inst.get(*OUTPUTS)
    assert c.real == n + 1, "read from memory after a change"
    assert after != before
    inst.fmu.doStep(0.0, 0.05)  # and the channel works again after the change
    inst.get(*OUTPUTS)
    assert c.real == n + 1
    if change == "reset":
        assert c.slave._channel is not None
    inst.fmu.freeFMUstate(state)


def test_a_failed_step_is_not_served_and_reports_its_error(fmu_dir, md, U_L):
    name = _name()
    inst = Instance(fmu_dir, md, name=name, start_values={"U": 1.5 * U_L, "eta_k": 0.0})
    c = Counted(_slave(name))
    status = 0
    for k in range(20000):
        status = inst.raw("fmi2DoStep", 0.5 * k, 0.5, 1)
        if status != 0:
            break
    assert status == FMI_ERROR and "divergent" in inst.errors()
    n = c.real
    alpha = inst.get("alpha")[0]
    assert c.real == n + 1 and abs(alpha) <= np.radians(60.0)  # the slave answers: the state at the bound
    assert c.integer == 0
    inst.close()


def test_without_the_front_the_slave_keeps_status_and_outputs_in_python(counted, fmu_dir):
    """The slave class driven directly (no front, no channel): the fallback paths give the same
    outputs as the FMU, and the status is taken through get_integer on STATUS_VR."""
    inst, c = counted
    cls = type(c.slave)
    module = __import__(cls.__module__)
    direct = cls(instance_name=_name(), resources=str(fmu_dir / "resources"))
    assert direct._channel is None
    direct.setup_experiment(0.0)
    direct.enter_initialization_mode()
    direct.exit_initialization_mode()
    vrs = inst.vr(*OUTPUTS)
    got = []
    for k in range(20):
        assert direct.do_step(0.05 * k, 0.05)
        got.append(direct.get_real(vrs))
    assert np.array_equal(np.array(got), inst.run(0.05, 20)[1:])
    assert direct.get_integer([module.STATUS_VR]) == [0]
    assert direct.do_step(1.0, -0.05) is False
    assert direct.get_integer([module.STATUS_VR]) == [FMI_ERROR]
    assert direct.get_integer([module.STATUS_VR]) == [0]  # taken
    assert "step size must be positive" in direct.get_string([module.MESSAGE_VR])[0]
