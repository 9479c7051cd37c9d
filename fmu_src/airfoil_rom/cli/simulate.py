"""``airfoil-rom simulate``: the non-linear time response, its summary, and a streamed CSV."""

from __future__ import annotations

import contextlib
import csv
import json
import math
import time

import numpy as np

from ..aeroelastic import aeroelastic_system
from ..integrator import DivergenceError
from ..parameters import ParameterRangeError, check_range
from ..response import SAMPLES_PER_PERIOD, response_summary
from ..structure import shortest_period
from . import model as cm
from . import options as opt
from .errors import EXIT_DIVERGED, EXIT_OK, CliError, error_line, note, warn
from .outputs import STDOUT, check_output, emit, open_output
from .stepping import simulate_chunks

NAME = "simulate"
#: Largest number of output samples after --transient held in memory for the summary (5 arrays
#: of float64: 80 MB, and a zero-padded FFT of at most 2^24 points); the CSV is streamed and the
#: samples before --transient are not kept.
MAX_WINDOW_SAMPLES = 2_000_000
#: Largest --tau-end (the library's simulate accepts t_end up to this).
TAU_END_MAX = 1e9
#: Output rows per streamed piece of the history: 1024 rows of a 24-state system are 0.4 MB of
#: states and derivatives (two pieces are alive while the next one is computed).
CHUNK = 1024
#: seconds between progress lines
PROGRESS_INTERVAL = 10.0
CSV_HEADER = ("tau", "h_over_b", "alpha_rad", "hdot_over_b", "alphadot_rad", "cl", "cm")
#: the simulate default when no speed option (nor an --initial-state file) gives one
DEFAULT_SPEED_RATIO = 0.3
UNITS = {
    "U": "U_inf/(b omega_alpha)",
    "U_L": "U_inf/(b omega_alpha)",
    "alpha_min_deg": "deg",
    "alpha_max_deg": "deg",
    "h_min": "h/b",
    "h_max": "h/b",
    "dominant_frequency": "omega/omega_alpha",
    "tau": "omega_alpha t",
}


def register(sub):
    p = sub.add_parser(
        NAME,
        help="non-linear time response (freeplay + cubic pitch spring)",
        description="Non-linear time response from an initial pitch/plunge (or a state written by lco "
        "--state-out), with the extremes and the dominant pitch frequency after the transient; the time "
        "history can be streamed to a CSV file or to standard output. A divergent motion exits with code 4 "
        "and the CSV holds the history up to it.",
    )
    opt.add_options(p, "section", opt.SECTION)
    opt.add_options(p, "pitch non-linearity", opt.NONLINEAR)
    opt.add_lattice(p)
    opt.add_rom(p)
    opt.add_speed(
        p, False, None, default_text=f"{DEFAULT_SPEED_RATIO:g}, or the speed of the --initial-state file"
    )
    g = opt.add_options(p, "initial state", opt.INITIAL_STATE)
    g.add_argument(
        "--initial-state",
        metavar="JSON",
        help="start from the state in this file (written by lco --state-out), instead of the initial "
        "conditions above; its speed unless --speed or --speed-ratio is given (default: none)",
    )
    g = p.add_argument_group("time")
    g.add_argument(
        "--tau-end", type=float, default=2000.0, help="end time, tau = omega_alpha t (default: %(default)s)"
    )
    g.add_argument(
        "--transient",
        type=float,
        default=None,
        help="analyse the response after this tau (default: tau_end/2)",
    )
    g.add_argument(
        "--dt-out",
        type=float,
        default=0.1,
        help=f"output step in tau, at most 1/{SAMPLES_PER_PERIOD} of the shortest structural period "
        "(default: %(default)s)",
    )
    opt.add_options(p, "integrator", (opt.OPTION_OF["max_step"].dest,))
    g = p.add_argument_group("output")
    g.add_argument(
        "--csv",
        metavar="FILE",
        help="write the time history, - for standard output (the summary then goes to stderr): "
        + ", ".join(CSV_HEADER)
        + " (tau = omega_alpha t, h/b positive down, alpha in rad nose up, rates per unit tau, cl and cm "
        "about the elastic axis; default: none)",
    )
    opt.add_json(p)
    return p


def _checked(flag: str, value, lo, hi, lo_open=False, hi_open=False, why="") -> float:
    try:
        return check_range(flag, value, lo, hi, lo_open, hi_open)
    except ParameterRangeError as exc:
        raise CliError(f"{flag} {value:g} is outside its valid range {cm.interval(exc)}{why}") from None


def _time_grid(args, sec) -> tuple[float, float, int, int, float]:
    """(tau_end, dt_out, output steps, first index after the transient, transient), checked."""
    tau_end = _checked("--tau-end", args.tau_end, 0.0, TAU_END_MAX, lo_open=True)
    T = shortest_period(sec)
    dt = _checked(
        "--dt-out",
        args.dt_out,
        0.0,
        min(tau_end, T / SAMPLES_PER_PERIOD),
        lo_open=True,
        why=f" ({SAMPLES_PER_PERIOD} samples per shortest structural period 2 pi/omega = {T:.4g}, within "
        "--tau-end): a coarser output misplaces the extremes and aliases the frequency",
    )
    n_out = int(round(tau_end / dt))
    if abs(n_out * dt - tau_end) > 1e-9 * tau_end:
        raise CliError(f"--tau-end {tau_end:g} must be a whole multiple of --dt-out {dt:g}")
    transient = 0.5 * tau_end if args.transient is None else args.transient
    _checked("--transient", transient, 0.0, tau_end, hi_open=True)
    i_from = math.ceil(transient / dt - 1e-9)
    n_window = n_out - i_from + 1
    if n_window < 4:
        raise CliError(
            f"--transient {transient:g} leaves {n_window} output samples before --tau-end {tau_end:g}; "
            "the summary needs at least 4"
        )
    if n_window > MAX_WINDOW_SAMPLES:
        raise CliError(
            f"--tau-end {tau_end:g} with --transient {transient:g} and --dt-out {dt:g} holds {n_window:.4g} "
            f"output samples after the transient in memory for the summary; the limit is "
            f"{MAX_WINDOW_SAMPLES:.4g} (tau_end - transient <= {MAX_WINDOW_SAMPLES * dt:.4g} at this "
            "--dt-out): "
            "raise --transient or lower --tau-end (the CSV is streamed and not limited)"
        )
    return tau_end, dt, n_out, i_from, transient


def _state_file(args):
    """The orbit state of --initial-state (a dict), read and checked for its form."""
    try:
        with open(args.initial_state) as f:
            data = json.load(f)
        state = np.asarray(data["state"], dtype=float)
        U = float(data["U"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise CliError(
            f"--initial-state {args.initial_state}: not a state file of lco --state-out ({exc})"
        ) from None
    if state.ndim != 1 or not np.all(np.isfinite(state)):
        raise CliError(f"--initial-state {args.initial_state}: the state is not a vector of finite numbers")
    return data, state, U


def _initial_conditions(args) -> dict:
    """The structural initial conditions of the options, checked (table units: rad)."""
    return {opt.MODEL_OPTIONS[d].parameter.name: cm.option_value(args, d) for d in opt.INITIAL_STATE}


def _initial(args, system, data, state, m: cm.Model, conditions: dict) -> np.ndarray:
    """The initial state vector: from the file (its size and model checked), or the options."""
    if data is None:
        return system.initial_state(**conditions)
    if state.size != system.n:
        raise CliError(
            f"--initial-state {args.initial_state}: the state has {state.size} entries, this model "
            f"{system.n} "
            f"(its lattice and R: {data.get('lattice')}); give the same lattice and --modes"
        )
    differ = [k for k, v in _model_record(m, system.U).items() if data.get("model", {}).get(k) != v]
    if differ:
        warn(args, f"--initial-state {args.initial_state} was written for another {', '.join(differ)}")
    return state.copy()


def _model_record(m: cm.Model, U: float) -> dict:
    """What a state file records of its model (compared when it is read)."""
    return {
        "section": vars(m.section),
        "stiffness": vars(m.stiffness),
        "lattice": vars(m.lattice),
        "modes": m.rom.n_modes,
        "U": U,
    }


def run(args) -> int:
    csv_path = check_output("--csv", args.csv, stdout=True) if args.csv else None
    data = state = None
    if args.initial_state:
        given = [
            o.flag
            for o in map(opt.MODEL_OPTIONS.get, opt.INITIAL_STATE)
            if getattr(args, o.dest) != o.default()
        ]
        if given:
            raise CliError(f"{', '.join(given)} and --initial-state both set the initial state: give one")
        data, state, U_file = _state_file(args)
        if args.speed is None and args.speed_ratio is None:
            args.speed = U_file
    if args.speed is None and args.speed_ratio is None:
        args.speed_ratio = DEFAULT_SPEED_RATIO
    cm.check_speed_options(args)
    m = cm.model(args)
    conditions = _initial_conditions(args)
    max_step = cm.option_value(args, opt.OPTION_OF["max_step"].dest)
    tau_end, dt, n_out, i_from, transient = _time_grid(args, m.section)
    _, rom = cm.prepare_basis(m, args)
    sp = cm.speed(args, m, rom)
    system = aeroelastic_system(sp.U, m.section, m.stiffness, m.lattice, rom)
    y0 = _initial(args, system, data, state, cm.Model(m.section, m.stiffness, m.lattice, rom), conditions)
    out = sp.to_dict()
    window, error = _stream(system, y0, tau_end, dt, max_step, n_out, i_from, csv_path)
    to_stderr = csv_path == STDOUT
    if csv_path:
        out["csv"] = str(csv_path)
        out["csv_columns"] = list(CSV_HEADER)
    if error is not None:
        out.update({"diverged": True, "message": str(error), "tau_reached": window.tau_reached})
        emit(args, out, _text, to_stderr)
        where = f"; the CSV {csv_path} holds the history up to it" if csv_path else ""
        error_line(f"{error}{where}")
        return EXIT_DIVERGED
    W = window.W
    out.update(response_summary(window.t, W[0], W[1], W[2], W[3], transient))
    out.update(
        {
            "diverged": False,
            "n_events": window.n_events,
            "tau_end": tau_end,
            "lattice": cm.lattice_dict(m.lattice, rom, m.rom),
        }
    )
    out["units"] = UNITS
    emit(args, out, _text, to_stderr)
    return EXIT_OK


class _Window:
    """The samples from index ``i_from`` on, for the summary, and the progress of the run."""

    def __init__(self, system, n_out: int, i_from: int, dt: float, tau_end: float):
        self.iw = [system.i_h, system.i_alpha, system.i_hdot, system.i_alphadot]
        self.t = np.empty(n_out - i_from + 1)
        self.W = np.empty((4, self.t.size))
        self.i_from, self.dt, self.n_out, self.tau_end = i_from, dt, n_out, tau_end
        self.filled, self.n_events, self.tau_reached = 0, 0, 0.0
        self.t_start = self.t_last = time.monotonic()

    def add(self, piece, writer) -> None:
        """Keep the piece's window samples and write its CSV rows (nothing of it is kept)."""
        idx = np.rint(piece.t / self.dt).astype(np.int64)
        keep = idx >= self.i_from
        self.t[idx[keep] - self.i_from] = piece.t[keep]
        self.W[:, idx[keep] - self.i_from] = piece.y[keep][:, self.iw].T
        if writer is not None:
            loads = piece.loads()
            cols = (piece.t, *(piece.y[:, i] for i in self.iw), loads["cl"], loads["cm"])
            writer.writerows(zip(*(c.tolist() for c in cols), strict=True))
        self.n_events += piece.n_events
        self.filled, self.tau_reached = int(idx[-1]), float(piece.t[-1])
        now = time.monotonic()
        if now - self.t_last > PROGRESS_INTERVAL and self.filled:
            self.t_last = now
            left = (now - self.t_start) * (self.n_out - self.filled) / self.filled
            note(
                f"simulate: tau = {self.tau_reached:.6g} of {self.tau_end:.6g} "
                f"({100.0 * self.filled / self.n_out:.1f} %), about {left:.0f} s left"
            )


def _stream(system, y0, tau_end, dt, max_step, n_out, i_from, csv_path):
    """Run the simulation piece by piece: the CSV written as it comes, only the window kept.
    Returns (the window, the DivergenceError or None)."""
    window = _Window(system, n_out, i_from, dt, tau_end)
    error = None
    with open_output(csv_path) if csv_path else contextlib.nullcontext() as f:
        writer = csv.writer(f) if f is not None else None
        if writer:
            writer.writerow(CSV_HEADER)
        pieces = simulate_chunks(system, y0, tau_end, dt_out=dt, h_max=max_step, chunk=CHUNK)
        try:
            # (no piece is held while the next one is computed: bounded memory)
            while (piece := next(pieces, None)) is not None:
                window.add(piece, writer)
                del piece
        except DivergenceError as exc:
            error = exc
    return window, error


def _text(out: dict):
    units = out.get("units", {})
    for k, v in out.items():
        if k != "units":
            yield f"{k}{f' ({units[k]})' if k in units else ''}: {v}"
