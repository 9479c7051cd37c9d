"""Single-threaded BLAS around the model's linear algebra, for bit-reproducible results.

OpenBLAS (and MKL) split large enough products over threads, and the partial
sums then add up in a different order: with 2 threads instead of 1 the
assembled system differs in the last bits, and a non-linear (chaotic) run
amplifies that. Inside :func:`single_threaded` the BLAS pools are limited to one
thread (threadpoolctl), so the same inputs give bit-identical outputs whatever
the host's thread settings. The matrices here are small (at most a few hundred
rows), so nothing is lost. Without threadpoolctl the context does nothing and
results are reproducible only for a fixed thread setting.
"""

from __future__ import annotations

import contextlib
import functools

try:
    from threadpoolctl import ThreadpoolController

    _CONTROLLER = ThreadpoolController()
except Exception:  # pragma: no cover - optional dependency missing or broken
    _CONTROLLER = None

__all__ = ["single_threaded", "single_threaded_blas"]


def single_threaded():
    """Context manager limiting BLAS to one thread (a no-op without threadpoolctl)."""
    if _CONTROLLER is None:
        return contextlib.nullcontext()
    return _CONTROLLER.limit(limits=1, user_api="blas")


def single_threaded_blas(fn):
    """Decorator: run ``fn`` inside :func:`single_threaded`."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with single_threaded():
            return fn(*args, **kwargs)

    return wrapper
