"""The row of one point of a sweep: the quantity's computation (:mod:`.quantities`, or through an
FMU, :mod:`.fmu_point`), with a numerical failure the point functions do not expect turned into
the point's row with its message."""

from __future__ import annotations

import numpy as np

from .._blas import single_threaded
from .fmu_point import lco_through_fmu
from .quantities import PointJob, flutter_row, lco_row, missing_row, orbit_row

__all__ = ["compute"]


def compute(job: PointJob) -> tuple:
    """The row of one point (the quantity's columns, in order).

    A numerical failure the point functions do not expect (a singular matrix, an overflow) is
    the point's row with its message, so that one odd point does not stop a long sweep; any
    other exception is a bug and propagates.
    """
    with single_threaded():
        try:
            if job.quantity == "flutter":
                return flutter_row(job)
            if job.quantity == "orbit":
                return orbit_row(job)
            if job.fmu is not None:
                return lco_through_fmu(job)
            return lco_row(job)
        except (ValueError, RuntimeError, ArithmeticError, np.linalg.LinAlgError) as exc:
            return missing_row(job.quantity, f"failed: {type(exc).__name__}: {exc}", **_failed_kind(job))


def _failed_kind(job: PointJob) -> dict:
    return {"kind": ""} if job.quantity == "lco" else {}
