"""The FMI calls of a slave as they run: which slave's call is running (per thread), the
library's Python ``logging`` records during it, routed into that slave's log, and the arming of
the front's doStep fast path after it (fmu_src/fmi_front/front_fast.c).

Loaded by ``fmi_layer`` (never by its plain name); imports nothing of pythonfmu.
"""

from __future__ import annotations

import ctypes
import functools
import logging
import threading

#: fmi2Warning, the status of the message a warning record becomes
_WARNING = 1

CURRENT = threading.local()  # .slave: the slave whose FMI call is running in this thread


class _ToSlaveLog(logging.Handler):
    """Python ``logging`` records of the library, during an FMI call, into that slave's log."""

    def emit(self, record):
        slave = getattr(CURRENT, "slave", None)
        if slave is None:
            return
        try:
            text = record.getMessage()
        except Exception:
            text = str(record.msg)
        if record.levelno >= logging.WARNING:
            slave.log_text(f"{record.name}: {text}", _WARNING, "logStatusWarning")
        else:
            slave.info(f"{record.name}: {text}")


def route_library_logging(module) -> None:
    """Send the records of the logger of ``module``'s top-level package to the FMU's log during
    FMI calls. A privately named (bundled) package's records go there only, not to the host's
    handlers; the installed package's keep going to the host's as well."""
    name = module.__name__.split(".")[0]
    logger = logging.getLogger(name)
    if not any(isinstance(h, _ToSlaveLog) for h in logger.handlers):
        logger.addHandler(_ToSlaveLog())
    if name.startswith("_"):
        logger.propagate = False
        logger.setLevel(logging.INFO)


def entry(publish: str | None = "all"):
    """An FMI entry point of the slave: the slave is the current one for the library's log
    records; afterwards the channel gets the values that may have changed (``publish``)."""

    def wrap(method):
        @functools.wraps(method)
        def call(self, *args):
            previous = getattr(CURRENT, "slave", None)
            CURRENT.slave = self
            try:
                sync_fast_inputs(self)
                result = method(self, *args)
                if publish is not None and self._channel is not None:
                    self.publish(outputs_only=publish == "outputs")
                return result
            finally:
                CURRENT.slave = previous

        return call

    return wrap


def set_derivatives(slave, vrs, values, variable, input_causality) -> None:
    """fmi2SetRealInputDerivatives of order 1 (the front checked the value references, the order and
    the values): each derivative to the slave's ``input_rate_changed`` (``variable(vr)`` the Real
    variable), a refused one logged; then the outputs are published."""
    previous = getattr(CURRENT, "slave", None)
    CURRENT.slave = slave
    try:
        sync_fast_inputs(slave)
        for vr, value in zip(vrs, values, strict=True):
            var = variable(vr)
            if var.causality != input_causality:
                slave.fail(f"setRealInputDerivatives: {var.name} is not an input")
                continue
            try:
                slave.input_rate_changed(var.name, float(value))
            except ValueError as exc:
                slave.fail(f"invalid input derivative: {exc}")
    except Exception as exc:
        slave.fail(f"setRealInputDerivatives failed: {type(exc).__name__}: {exc}")
    finally:
        CURRENT.slave = previous
        if slave._channel is not None:
            slave.publish(outputs_only=True)


def fast_path_fields(n_outputs: int, n_inputs: int) -> list:
    """The fields of the front's channel (``fmi_layer.Channel``, front.h ``Channel``) that belong
    to its doStep fast path (fmu_src/fmi_front/front_fast.c, :func:`arm_fast_path`): the C entry
    points and the run's addresses, the step bounds, the output slots, the inputs the front may set
    itself, and the front's status and flag for the slave."""
    u64, i32, f64 = ctypes.c_uint64, ctypes.c_int32, ctypes.c_double
    addresses = ("kernel", "advance", "outputs", "time", "map", "info", "work")
    return [(f"fast_{name}", u64) for name in addresses] + [
        ("fast_max_step", f64),
        ("fast_step_limit", f64),
        ("fast_status", i32),
        ("fast_n_out", i32),
        ("fast_out_slot", i32 * n_outputs),
        ("fast_get_inputs", u64),
        ("fast_set_inputs", u64),
        ("fast_n_inputs", i32),
        ("fast_n_set", i32),
        ("fast_set_slot", i32 * n_inputs),
        ("fast_set_channel", i32 * n_inputs),
        ("fast_set_limit", f64 * n_inputs),
        ("fast_inputs_dirty", i32),
        ("fast_pad", i32),
    ]


class FastPathHooks:
    """The model's hooks of the front's doStep fast path (a base of ``fmi_layer.Slave``)."""

    def fast_path(self):
        """Hook: what the front's doStep fast path needs to take the next plain step without
        Python (a dict: the addresses ``kernel``, ``advance``, ``outputs``, ``time``,
        ``get_inputs``, ``set_inputs``, ``output_map``, ``info``, ``work``; ``max_step``,
        ``step_limit``, ``n_inputs`` and ``settable``, (vr, kernel channel, limit) of the inputs
        the front may set itself; the outputs go to ``output_vrs``), or None while a step needs
        the slave. Asked in the step phase only. By default None: every step goes to the slave."""
        return None

    def fast_inputs_changed(self) -> None:
        """Hook: the front's fast path set inputs in the model's kernel; read them back."""

    def finish_fast_step(self, status: int) -> None:
        """Hook: the front's fast path took a step that the kernel stopped with ``status``;
        raise what the slave's step would have raised there (without advancing again)."""
        raise RuntimeError(f"the fast path stopped with status {status}, but this slave has none")


def publish(slave, outputs_only: bool = False) -> None:
    """Put the values of ``slave`` that may have changed, and are cheap now, into its channel (the
    front clears the flags before any call that may change them): the outputs and
    fmi2LastSuccessfulTime, with ``outputs_only`` nothing else; then arm the doStep fast path."""
    ch = slave._channel
    outs = slave.current_outputs()
    if outs is not None:
        slave._value[slave._out_slots] = outs
        slave._valid[slave._out_slots] = 1
    t = slave.model_time()
    ch.last_time = slave.start_time if t is None else t
    arm_fast_path(slave, ch)
    if outputs_only:
        return
    ch.state_bytes_max = slave.state_bytes_max()
    skip = set(slave.output_vrs) if outs is not None else set()
    for vr, var in slave.vars.items():
        if vr in skip or not slave.cheap(var):
            continue
        try:
            slave._value[vr], slave._valid[vr] = var.getter(), 1
        except Exception:  # not published: a get asks the slave, which reports the error
            pass


def arm_fast_path(slave, ch) -> None:
    """After a call into ``slave``: arm the front's doStep fast path in the channel ``ch`` if the
    next step needs nothing of Python (the slave's ``fast_path()``, asked in the step phase only),
    else disarm it. The kernel's address, which arms it, goes in last."""
    fast = slave.fast_path() if slave.phase == "step" else None
    if fast is None:
        ch.fast_kernel = 0
        return
    ch.fast_advance, ch.fast_outputs, ch.fast_time = fast["advance"], fast["outputs"], fast["time"]
    ch.fast_map, ch.fast_info, ch.fast_work = fast["output_map"], fast["info"], fast["work"]
    ch.fast_max_step, ch.fast_step_limit = fast["max_step"], fast["step_limit"]
    slots = slave.output_vrs
    ch.fast_n_out = len(slots)
    ch.fast_out_slot[: len(slots)] = slots
    ch.fast_get_inputs, ch.fast_set_inputs = fast["get_inputs"], fast["set_inputs"]
    ch.fast_n_inputs = fast["n_inputs"]
    settable = fast["settable"][: len(ch.fast_set_slot)]
    for j, (vr, channel, limit) in enumerate(settable):
        ch.fast_set_slot[j], ch.fast_set_channel[j], ch.fast_set_limit[j] = vr, channel, limit
    ch.fast_n_set = len(settable)
    ch.fast_kernel = fast["kernel"]


def sync_fast_inputs(slave) -> None:
    """At the start of a call into ``slave``: if the front's fast path has set inputs in the
    kernel since its last call, the slave reads them back (its ``fast_inputs_changed()``)."""
    ch = slave._channel
    if ch is not None and ch.fast_inputs_dirty:
        ch.fast_inputs_dirty = 0
        slave.fast_inputs_changed()


def take_fast_status(ch) -> int:
    """The kernel's status of a step the front's fast path took and the kernel did not finish
    (0: none), cleared in the channel ``ch`` (None: no channel)."""
    if ch is None or not ch.fast_status:
        return 0
    status, ch.fast_status = ch.fast_status, 0
    return status
