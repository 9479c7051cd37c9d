"""The FMI calls of a slave as they run: which slave's call is running (per thread), and the
library's Python ``logging`` records during it, routed into that slave's log.

Loaded by ``fmi_layer`` (never by its plain name); imports nothing of pythonfmu.
"""

from __future__ import annotations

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
