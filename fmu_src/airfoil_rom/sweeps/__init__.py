"""Sweeps at any scale: a quantity over a parameter grid, on a process pool or a Dask cluster.

``airfoil_rom.sweep(quantity, grid, workers=..., scheduler=..., out=...)`` (:func:`.driver.sweep`):

* :mod:`.grid` - axes (``start:stop:count``, comma lists) and their product;
* :mod:`.quantities` - what a point computes: ``flutter``, ``lco``, ``orbit`` (:mod:`.fmu_point`:
  an lco point through an FMU; :mod:`.point`: the row of a point, either way);
* :mod:`.executor` - this process, a process pool, a Dask LocalCluster or cluster;
* :mod:`.store` - the resumable CSV and its side-car JSON of units;
* :mod:`.plots` - the plot that fits.

The paper's studies (``scenarios/``) run their points on the same executor
(:func:`parallel_map`).
"""

from .driver import MAX_POINTS, SweepResult, sweep
from .executor import iter_results, parallel_map
from .grid import Axis, Grid, GridError, parse_values
from .quantities import QUANTITIES

__all__ = [
    "MAX_POINTS",
    "QUANTITIES",
    "Axis",
    "Grid",
    "GridError",
    "SweepResult",
    "iter_results",
    "parallel_map",
    "parse_values",
    "sweep",
]
