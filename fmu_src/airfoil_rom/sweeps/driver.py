"""The sweep: a quantity over a grid, checked before computing, resumable, on any executor.

:func:`sweep` checks the whole grid first (names, ranges, every point's parameters, the run
settings, what an FMU allows, the number of points), then computes the points not yet in
``out`` on this process, a process pool or a Dask cluster (:mod:`.executor`), writes each row
as it finishes (:mod:`.store`), shows a tqdm bar, and draws the plot that fits (:mod:`.plots`).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..cosim.spec import DEFAULT_SPEED_FRACTION
from ..response import SAMPLES_PER_PERIOD
from ..structure import shortest_period
from .executor import check_scheduler, iter_results
from .grid import Grid, GridError, check_axis_names
from .point import compute
from .quantities import (
    QUANTITIES,
    TABLE,
    Column,
    PointJob,
    model_values,
    settings_of,
)
from .store import SweepFile, check_output, format_row, jsonable, parse_rows

__all__ = ["MAX_POINTS", "SweepResult", "sweep", "prepare"]

#: A grid of more points than this is refused unless confirmed (``yes=True``, ``--yes``): at
#: 0.03-0.06 CPU s an lco point of the paper's diagram (README, "At scale") it is 5-10 minutes on
#: one core, and a mistyped count (0.1:0.8:14100) is caught before the hours it would take.
MAX_POINTS = 10_000
#: Largest tau_end of an lco point (as simulate's t_end).
TAU_END_MAX = 1e9
#: Largest number of samples after the transient that an lco point holds (as ``airfoil-rom
#: simulate``: 5 float64 arrays of 80 MB).
MAX_WINDOW_SAMPLES = 2_000_000
#: Largest Lyapunov record and settling time, tau.
TAU_AUX_MAX = 1e6
#: parameters that take whole numbers (Booleans as 0 and 1)
INTEGER = tuple(n for n, v in TABLE.items() if v.kind in ("integer", "boolean"))
#: the FMU parameter names of the speed, by how it is given
SPEED_PARAMETERS = ("speed_ratio", "U")


@dataclass
class SweepResult:
    """A finished (or resumed) sweep: its rows in grid order, and where they were written."""

    quantity: str
    grid: Grid
    columns: tuple[Column, ...]
    rows: list[dict]
    path: Path | None = None
    plot: Path | None = None

    def column(self, name: str) -> np.ndarray:
        """One column over the grid's points (an axis or an output)."""
        return np.array([r[name] for r in self.rows])


def _check_axes(quantity: str, grid: Grid) -> None:
    q = QUANTITIES[quantity]
    check_axis_names(grid, q.parameters, quantity)
    by = grid.by_parameter()
    if "speed_ratio" in by and "U" in by:
        raise GridError(f"{by['U'].label} and {by['speed_ratio'].label}: give the speed one way, not both")
    for a in grid.axes:
        for v in a.values:
            x = a.parameter_value(v)
            try:
                if a.parameter == "speed_ratio" and not x > 0:
                    raise ValueError("speed_ratio must be > 0 (U = speed_ratio U_L)")
                if a.parameter != "speed_ratio":
                    TABLE[a.parameter].check(x)
            except ValueError as exc:
                unit = f" {a.unit}" if a.unit else ""
                raise GridError(f"{a.label} {v:g}{unit}: {exc}") from None


def _check_lco_settings(st, sections) -> None:
    def bad(name, value, why):
        raise GridError(f"{name} {value:g}: {why}")

    if not 0 < st.tau_end <= TAU_END_MAX:
        bad("tau_end", st.tau_end, f"outside its valid range (0, {TAU_END_MAX:g}]")
    if not 0 < st.dt_out <= st.tau_end:
        bad("dt_out", st.dt_out, "outside its valid range (0, tau_end]")
    n_out = int(round(st.tau_end / st.dt_out))
    if abs(n_out * st.dt_out - st.tau_end) > 1e-9 * st.tau_end:
        bad("tau_end", st.tau_end, f"must be a whole multiple of dt_out {st.dt_out:g}")
    t0 = st.window_start()
    if not 0 <= t0 < st.tau_end:
        bad("transient", t0, "outside its valid range [0, tau_end)")
    n_window = n_out - math.ceil(t0 / st.dt_out - 1e-9) + 1
    if not 4 <= n_window <= MAX_WINDOW_SAMPLES:
        bad(
            "transient",
            t0,
            f"leaves {n_window} samples to analyse; 4 to {MAX_WINDOW_SAMPLES:.4g} are allowed",
        )
    if not 0 <= st.lyapunov_tau <= TAU_AUX_MAX:
        bad("lyapunov_tau", st.lyapunov_tau, f"outside its valid range [0, {TAU_AUX_MAX:g}]")
    for sec in sections:
        T = shortest_period(sec)
        if st.dt_out > T / SAMPLES_PER_PERIOD:
            bad(
                "dt_out",
                st.dt_out,
                f"above 1/{SAMPLES_PER_PERIOD} of the shortest structural period {T:.4g} of the section "
                f"{sec}: a coarser output misplaces the extremes",
            )


def prepare(quantity: str, grid: Grid, settings, fmu=None) -> list[PointJob]:
    """The points of the sweep, every check made (GridError, one line, naming what is wrong)."""
    if quantity not in QUANTITIES:
        raise GridError(f"unknown quantity {quantity!r}; one of {', '.join(QUANTITIES)}")
    q = QUANTITIES[quantity]
    _check_axes(quantity, grid)
    by = grid.by_parameter()
    if fmu is not None:
        if not q.fmu:
            raise GridError(f"the {quantity} sweep runs on the library only, not through an FMU")
        if not Path(fmu).is_file():
            raise GridError(f"fmu {fmu}: no such file")
        from .fmu_point import check_fmu_parameters

        axes = [(a.parameter, a.label, [a.parameter_value(v) for v in a.values]) for a in grid.axes]
        if "U" not in by and "speed_ratio" not in by:
            axes.append(("speed_ratio", "speed_ratio", [DEFAULT_SPEED_FRACTION]))
        check_fmu_parameters(fmu, axes)
    jobs, sections = [], {}
    for i, (vals, params) in enumerate(zip(grid.axis_values(), grid.parameters(), strict=True)):
        ratio = params.pop("speed_ratio", None if "U" in by else DEFAULT_SPEED_FRACTION)
        job = PointJob(quantity, tuple(params.items()), ratio, settings, None if fmu is None else str(fmu))
        try:
            spec = _validate_point(job)
        except ValueError as exc:
            where = ", ".join(f"{a.name} = {v:g}" for a, v in zip(grid.axes, vals, strict=True))
            raise GridError(f"point {i} ({where}): {exc}") from None
        sections[spec.section] = None
        jobs.append(job)
    if quantity == "lco":
        _check_lco_settings(settings, sections)
    if quantity == "orbit" and not 0 <= settings.t_settle <= TAU_AUX_MAX:
        raise GridError(f"t_settle {settings.t_settle:g}: outside its valid range [0, {TAU_AUX_MAX:g}]")
    return jobs


def _validate_point(job: PointJob):
    from ..cosim.spec import validate_parameters

    values = model_values(job)
    if "U" in dict(job.params):
        TABLE["U"].check(values["U"])
    return validate_parameters(values)


def _definition(quantity: str, grid: Grid, settings, fmu, header) -> dict:
    from .. import __version__

    fixed = {k: v for k, v in model_values(PointJob(quantity, (), None)).items() if k != "U"}
    for a in grid.axes:
        fixed.pop(a.parameter, None)
    q = QUANTITIES[quantity]
    units = {"point": "index of the point in the grid (last axis fastest)"}
    units.update(
        {a.name: a.unit or (TABLE[a.parameter].unit if a.parameter in TABLE else "") for a in grid.axes}
    )
    units.update({c.name: c.unit for c in q.columns})
    return jsonable(
        {
            "airfoil_rom_version": __version__,
            "quantity": quantity,
            "description": q.description,
            "grid": grid.to_dict(),
            "settings": asdict(settings),
            "fmu": None if fmu is None else str(Path(fmu).resolve()),
            "defaults": {k: fixed[k] for k in sorted(fixed) if k in q.parameters},
            "columns": header,
            "units": units,
        }
    )


def sweep(
    quantity: str,
    grid: Grid | Mapping,
    *,
    workers: int = 1,
    scheduler: str | None = None,
    out: str | Path | None = None,
    fmu: str | Path | None = None,
    progress: bool = True,
    yes: bool = False,
    plot: bool = True,
    **settings,
) -> SweepResult:
    """Compute ``quantity`` ("flutter", "lco" or "orbit") at every point of ``grid``.

    Parameters
    ----------
    grid : a :class:`Grid`, or {parameter: values} with values ``"start:stop:count"``,
        ``"a,b,c"``, a number or a sequence; parameters are the FMU's parameter names in the
        table's units (``alpha_s`` in rad) plus ``speed_ratio`` (U/U_L) or ``U``. Every other
        parameter keeps its default (speed_ratio 0.3 when neither is given).
    workers, scheduler : where the points run (:func:`.executor.iter_results`): this process,
        a pool of ``workers`` processes, ``"local"`` (a Dask LocalCluster), or a Dask
        scheduler's address. The rows are the same whichever is used.
    out : CSV to write (rows as points finish, a side-car JSON with the units); an existing
        one of the same sweep is continued. None: rows in memory only.
    fmu : an lco sweep through this FMU instead of the library.
    yes : allow more than :data:`MAX_POINTS` points.
    plot : draw the plot that fits (beside ``out``, ``.png``), if any.
    settings : the quantity's run settings (lco: tau_end, transient, dt_out, lyapunov_tau;
        orbit: t_settle).

    Raises GridError (ValueError) before any computing for a bad grid, setting or output.
    """
    if quantity not in QUANTITIES:
        raise GridError(f"unknown quantity {quantity!r}; one of {', '.join(QUANTITIES)}")
    q = QUANTITIES[quantity]
    if not isinstance(grid, Grid):
        grid = Grid.from_mapping(grid, integer=INTEGER)
    st = settings_of(quantity, settings)
    path = None if out is None else check_output(out)
    jobs = prepare(quantity, grid, st, fmu)
    if grid.size > MAX_POINTS and not yes:
        raise GridError(
            f"the grid has {grid.size} points, more than {MAX_POINTS}: confirm with --yes (yes=True)"
        )
    if workers < 1:
        raise GridError(f"workers {workers}: at least 1")
    check_scheduler(scheduler)
    header = ["point", *(a.name for a in grid.axes), *(c.name for c in q.columns)]
    axis_values = grid.axis_values()
    store = None if path is None else SweepFile(path, header, _definition(quantity, grid, st, fmu, header))
    done = set() if store is None else store.open(grid.size)
    lines = {}
    from tqdm.auto import tqdm

    pending = [i for i in range(grid.size) if i not in done]
    bar = tqdm(
        total=grid.size, initial=len(done), desc=f"{quantity} sweep", disable=not progress, file=sys.stderr
    )
    try:
        for i, row in iter_results(compute, jobs, workers=workers, scheduler=scheduler, indices=pending):
            if store is None:
                lines[i] = format_row(i, axis_values[i], row)
            else:
                store.append(i, axis_values[i], row)
            bar.update()
    finally:
        bar.close()
        if store is not None:
            store.close()
    text = (
        store.lines() if store is not None else [",".join(header) + "\n"] + [lines[i] for i in sorted(lines)]
    )
    kinds = {c.name: c.kind for c in q.columns}
    kinds.update({"point": "integer", **{a.name: "integer" if a.integer else "real" for a in grid.axes}})
    result = SweepResult(quantity, grid, q.columns, parse_rows(text, kinds), path)
    if plot and path is not None:
        from .plots import plot_sweep

        result.plot = plot_sweep(result, path.with_suffix(".png"))
    return result
