"""``airfoil-rom sweep flutter|lco|orbit``: a quantity over a grid of the model's options.

A command module of the CLI (:mod:`airfoil_rom.cli`): ``NAME``, :func:`register` adds the
``sweep`` command to the CLI's subparsers, :func:`run` runs it and returns the exit code. Every
model option of the single-point commands (generated from the parameter table,
:mod:`airfoil_rom.cli.options`) takes a grid here - ``start:stop:count``, a comma list or one
value (``auto`` where the option has an automatic value); the grid is their product and every
option not given keeps its default. The work is :func:`airfoil_rom.sweep`.
"""

from __future__ import annotations

import argparse
import json
import sys
import textwrap

from ..sweeps import MAX_POINTS, QUANTITIES, Axis, parse_values, sweep
from . import options as opt
from .errors import EXIT_OK

__all__ = ["NAME", "register", "run"]

NAME = "sweep"
EXIT_INTERRUPTED = 130

DESCRIPTION = f"""\
A quantity at every point of a grid of the model's options, on this process, a local process pool
or a Dask cluster, with results that do not depend on which. Each option takes start:stop:count
(count points, both ends included), a comma list (0.25,0.5,1) or one value; the grid is the product
of the options given, the last option varying fastest; every other option keeps its default.

Rows go to the --out CSV as points finish, the units to a JSON of the same name, and the plot that
fits to a PNG of the same name (lco: the bifurcation diagram for one axis, maps for two; flutter:
the boundary; orbit: the branch). A stopped sweep continues where it stopped when run again with the
same --out; the finished file is the same as that of one uninterrupted run. Bad grids are refused
before any computing; a grid of more than {MAX_POINTS} points needs --yes.

examples:
  airfoil-rom sweep lco --speed-ratio 0.05:0.8:400 --tau-end 3000 --transient 2000 --dt-out 0.5 \\
      --out fig8.csv --workers 2
  airfoil-rom sweep lco --speed-ratio 0.2:0.8:31 --freeplay-deg 0.25:1:16 --out map.csv --scheduler local
  airfoil-rom sweep flutter --mu 20:200:10 --omega-ratio 0.1:0.8:8 --out boundary.csv
  airfoil-rom sweep orbit --speed-ratio 0.3:0.8:11 --out orbits.csv --scheduler tcp://head:8786
"""

QUANTITY_HELP = {
    "flutter": "linear flutter speed and frequency per point: ROM root locus, V-g and p-k with exact "
    "C(k), V-g with Jones' C(k) (as airfoil-rom flutter)",
    "lco": "time simulation per point (as airfoil-rom simulate): pitch and plunge extremes, dominant "
    "frequency, local maxima and the motion's class",
    "orbit": "periodic orbit per point by shooting from the settled motion (as airfoil-rom lco): period, "
    "extremes, Floquet stability",
}


class _GridOption(argparse.Action):
    """Stores the option's text and records the order in which grid options were given."""

    def __call__(self, parser, namespace, values, option_string=None):
        setattr(namespace, self.dest, values)
        order = [d for d in getattr(namespace, "grid_order", []) if d != self.dest]
        namespace.grid_order = [*order, self.dest]


def _grid_option(group, dest: str) -> None:
    o = opt.MODEL_OPTIONS[dest]
    text = o.parameter.description + (f", in {o.unit}" if o.unit else "")
    if o.automatic:
        text += f"; {opt.AUTO}: {o.parameter.automatic.split(': ', 1)[1]}"
    group.add_argument(
        o.flag,
        dest=dest,
        metavar="GRID",
        default=None,
        action=_GridOption,
        help=text.replace("%", "%%") + f" (default: {o.default()})",
    )


def _group(p, title: str, dests) -> None:
    g = p.add_argument_group(title)
    for dest in dests:
        _grid_option(g, dest)


def _speed(p, ratio_default: float) -> None:
    g = p.add_argument_group("speed (one of)").add_mutually_exclusive_group()
    g.add_argument(
        "--speed-ratio",
        metavar="GRID",
        action=_GridOption,
        help=f"U/U_L, U_L the linear flutter speed of the point's ROM root locus "
        f"(default: {ratio_default:g})",
    )
    g.add_argument(
        "--speed",
        metavar="GRID",
        action=_GridOption,
        help="reduced velocity U = U_inf/(b omega_alpha) instead (default: none)",
    )


def _common(p) -> None:
    g = p.add_argument_group("output and where it runs")
    g.add_argument("--out", required=True, metavar="CSV", help="the rows (required; continued if it exists)")
    g.add_argument("--workers", type=int, default=1, help="local worker processes (default: %(default)s)")
    g.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="'local': a Dask LocalCluster of --workers processes on loopback; tcp://host:port: an "
        "existing Dask cluster, whose workers need airfoil-rom installed (default: the process pool)",
    )
    g.add_argument(
        "--yes", action="store_true", help=f"allow a grid of more than {MAX_POINTS} points (default: refused)"
    )
    g.add_argument(
        "--no-plot",
        dest="plot",
        action="store_false",
        help="do not draw the plot (default: a PNG beside --out)",
    )
    g.add_argument(
        "--no-progress",
        dest="progress",
        action="store_false",
        help="no progress bar (default: a tqdm bar on stderr)",
    )
    g.add_argument(
        "--json", action="store_true", help="print one JSON object instead of text (default: text)"
    )


def _model(p, *, motion: bool) -> None:
    _group(p, "section", opt.SECTION)
    if motion:
        _group(p, "pitch non-linearity", opt.NONLINEAR)
    _group(p, "lattice", opt.LATTICE)
    g = p.add_argument_group("reduced-order model")
    _grid_option(g, "modes")
    g.add_argument(
        "--no-static-correction",
        dest="static_correction",
        action="store_false",
        help="omit the static correction of the truncated modes, Eq. (29) (default: included)",
    )


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``sweep`` (with ``flutter``, ``lco``, ``orbit``) to the CLI's subparsers."""
    # only name, help and description: the CLI's subparsers add their own formatter and settings
    p = subparsers.add_parser(
        NAME,
        help="a quantity (flutter, lco, orbit) over a grid of options, resumable, on a pool or a Dask "
        "cluster",
        description="A quantity (flutter, lco, orbit) at every point of a grid of the model's options; "
        "see airfoil-rom sweep QUANTITY --help for the options, the grid syntax and examples.",
    )
    p.set_defaults(run=run)
    sub = p.add_subparsers(
        dest="quantity",
        required=True,
        metavar="QUANTITY",
        title="quantities",
        parser_class=type(p),
        help="what is computed at each point: " + ", ".join(QUANTITIES) + " (required)",
    )
    for name in QUANTITIES:
        q = sub.add_parser(
            name,
            allow_abbrev=False,  # --speed must never be read as --speed-ratio
            help=QUANTITY_HELP[name],
            description=textwrap.fill(QUANTITY_HELP[name], 100) + "\n\n" + DESCRIPTION,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        _model(q, motion=name != "flutter")
        if name == "lco":
            _speed(q, 0.3)
            _group(q, "initial state", opt.INITIAL_STATE)
            _group(q, "integrator", (opt.OPTION_OF["max_step"].dest,))
            g = q.add_argument_group("run")
            g.add_argument(
                "--tau-end", type=float, default=2000.0, help="end time tau (default: %(default)s)"
            )
            g.add_argument("--transient", type=float, help="analyse after this tau (default: tau_end/2)")
            g.add_argument(
                "--dt-out", type=float, default=0.1, help="output step in tau (default: %(default)s)"
            )
            g.add_argument(
                "--lyapunov-tau",
                type=float,
                default=1500.0,
                help="tau of the Lyapunov estimate of a motion that is not periodic; 0: none, the class then "
                "comes from the spectrum (default: %(default)s)",
            )
            g.add_argument(
                "--fmu", metavar="FMU", help="run the points through this FMU (default: the library)"
            )
        if name == "orbit":
            _speed(q, 0.3)
            _group(q, "initial state", (opt.OPTION_OF["alpha0"].dest,))
            g = q.add_argument_group("run")
            g.add_argument(
                "--t-settle",
                type=float,
                default=1500.0,
                help="tau settled before shooting (default: %(default)s)",
            )
        _common(q)
    return p


def _values(o, text: str) -> tuple:
    """The axis values of a model option's text, ``auto`` (an automatic option) as its sentinel."""
    if o.automatic and ":" not in text:
        tokens = [o.parameter.default if t.strip().lower() == opt.AUTO else t for t in text.split(",")]
        text = ",".join(str(t) for t in tokens)
    return parse_values(text, o.flag)


def _axes(args) -> list[Axis]:
    """The grid's axes from the options given, in the order given (the last varying fastest)."""
    axes = []
    for dest, o in opt.MODEL_OPTIONS.items():
        text = getattr(args, dest, None)
        if text is None:
            continue
        unit = o.unit or ("" if o.parameter.unit in (None, "1") else o.parameter.unit)
        integer = o.parameter.kind == "integer"
        axes.append(Axis(dest, _values(o, text), o.parameter.name, o.factor, unit, integer, o.flag))
    for dest, name, flag in (("speed_ratio", "speed_ratio", "--speed-ratio"), ("speed", "U", "--speed")):
        text = getattr(args, dest, None)
        if text is not None:
            unit = "U/U_L" if name == "speed_ratio" else "U_inf/(b omega_alpha)"
            axes.append(Axis(name, parse_values(text, flag), name, 1.0, unit, False, flag))
    order = {d: k for k, d in enumerate(getattr(args, "grid_order", []))}
    axes.sort(key=lambda a: order.get("speed" if a.name == "U" else a.name, len(order)))
    if getattr(args, "static_correction", True) is False:
        axes.append(
            Axis("static_correction", (0,), "static_correction", integer=True, label="--no-static-correction")
        )
    return axes


def _settings(args) -> dict:
    if args.quantity == "lco":
        return {
            "tau_end": args.tau_end,
            "transient": args.transient,
            "dt_out": args.dt_out,
            "lyapunov_tau": args.lyapunov_tau,
        }
    if args.quantity == "orbit":
        return {"t_settle": args.t_settle}
    return {}


def run(args) -> int:
    """Run ``airfoil-rom sweep`` from parsed options; returns the exit code."""
    from ..sweeps import Grid

    grid = Grid(tuple(_axes(args)))
    try:
        res = sweep(
            args.quantity,
            grid,
            workers=args.workers,
            scheduler=args.scheduler,
            out=args.out,
            fmu=getattr(args, "fmu", None),
            progress=args.progress,
            yes=args.yes,
            plot=args.plot,
            **_settings(args),
        )
    except KeyboardInterrupt:
        print(
            f"airfoil-rom: error: interrupted; the finished points are in {args.out}: run the same command "
            "again to continue",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    missing = sum(1 for r in res.rows if r.get("message"))
    out = {
        "quantity": args.quantity,
        "points": len(res.rows),
        "grid": {a.name: len(a.values) for a in grid.axes},
        "out": str(res.path),
        "units": str(res.path.with_suffix(".json")),
        "plot": None if res.plot is None else str(res.plot),
        "points_with_a_message": missing,
    }
    if args.json:
        print(json.dumps(out))
    else:
        dims = " x ".join(f"{a.name} {len(a.values)}" for a in grid.varying) or "one point"
        print(
            f"{args.quantity} sweep: {len(res.rows)} points ({dims}) in {res.path}; units in {out['units']}"
        )
        if res.plot:
            print(f"plot: {res.plot}")
        elif args.plot:
            print("plot: none (a plot needs one or two options with more than one value)")
        if missing:
            print(f"{missing} point(s) have no result: see their message column")
    return EXIT_OK
