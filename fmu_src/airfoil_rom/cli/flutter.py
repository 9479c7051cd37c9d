"""``airfoil-rom flutter``: the linear flutter speed by the ROM root locus, V-g and p-k."""

from __future__ import annotations

import numpy as np

from .. import pk_method, vg_method
from ..flutter import flutter_speed, root_locus
from ..parameters import ParameterRangeError, check_parameter, check_range
from . import model as cm
from . import options as opt
from .errors import EXIT_NO_RESULT, EXIT_OK, CliError, error_line
from .outputs import check_output, emit

NAME = "flutter"
METHODS = (
    ("rom", "ROM root locus"),
    ("vg", "V-g exact C(k)"),
    ("pk", "p-k exact C(k)"),
    ("vg_jones", "V-g Jones"),
)
UNITS = {"speed": "U_inf/(b omega_alpha)", "frequency": "omega/omega_alpha"}


def register(sub):
    p = sub.add_parser(
        NAME,
        help="linear flutter speed: ROM root locus, V-g and p-k with exact C(k), V-g with Jones' C(k)",
        description="Linear flutter speed U_L and frequency by the ROM root locus (Section 6.1, Fig. 6) "
        "and by the classical V-g and p-k methods. A method that finds no crossing prints null with the "
        "reason; the others still print (exit code 3).",
    )
    opt.add_options(p, "section", opt.SECTION)
    opt.add_lattice(p)
    opt.add_rom(p)
    g = p.add_argument_group("root locus file")
    g.add_argument(
        "--save-locus",
        metavar="CSV",
        help="write the root locus of the structural branches to this CSV (default: none)",
    )
    g.add_argument("--u-min", type=float, default=None, help="lowest U of --save-locus (default: 0.5)")
    g.add_argument("--u-max", type=float, default=None, help="highest U of --save-locus (default: 10)")
    g.add_argument(
        "--n-speeds", type=int, default=None, help="speeds of --save-locus, 2..10000 (default: 96)"
    )
    opt.add_json(p)
    return p


def _locus_speeds(args):
    """(U_min, U_max, n) of --save-locus, checked; None without it."""
    if not args.save_locus:
        if args.u_min is not None or args.u_max is not None or args.n_speeds is not None:
            raise CliError(
                "--u-min, --u-max and --n-speeds set the speeds of --save-locus; give --save-locus CSV"
            )
        return None
    u_min = 0.5 if args.u_min is None else args.u_min
    u_max = 10.0 if args.u_max is None else args.u_max
    n = 96 if args.n_speeds is None else args.n_speeds
    for flag, U in (("--u-min", u_min), ("--u-max", u_max)):
        try:
            check_parameter("U", U)  # the FMU's range of U
        except ParameterRangeError as exc:
            raise CliError(f"{flag} {U:g} is outside its valid range {cm.interval(exc)}") from None
    if not u_min < u_max:
        raise CliError(f"--u-min {u_min:g} must be below --u-max {u_max:g}")
    try:
        check_range("n_speeds", n, 2, 10000)
    except ParameterRangeError as exc:
        raise CliError(f"--n-speeds {n:g} is outside its valid range {cm.interval(exc)}") from None
    return u_min, u_max, n


def run(args) -> int:
    locus = _locus_speeds(args)
    path = check_output("--save-locus", args.save_locus) if locus else None
    m = cm.model(args)
    basis, rom = cm.prepare_basis(m, args)
    methods = {
        "rom": lambda: flutter_speed(m.section, m.lattice, rom),
        "vg": lambda: vg_method.vg_flutter(m.section, "exact"),
        "pk": lambda: pk_method.pk_flutter(m.section, "exact"),
        "vg_jones": lambda: vg_method.vg_flutter(m.section, "jones"),
    }
    out, reasons = {}, {}
    for key, _ in METHODS:
        try:
            res = methods[key]()
            out[key] = {"speed": float(_get(res, "speed")), "frequency": float(_get(res, "frequency"))}
        except (RuntimeError, ValueError) as exc:
            out[key], reasons[key] = None, str(exc)
    out["reasons"] = reasons
    out["lattice"] = cm.lattice_dict(m.lattice, rom, m.rom)
    out["units"] = UNITS
    if locus:
        u_min, u_max, n = locus
        root_locus(np.linspace(u_min, u_max, n), m.section, m.lattice, rom).save(path)
        out["root_locus_csv"] = str(path)
    emit(args, out, _text)
    if reasons:
        names = dict(METHODS)
        error_line("no result from " + "; ".join(f"{names[k]}: {r}" for k, r in reasons.items()))
        return EXIT_NO_RESULT
    return EXIT_OK


def _get(res, key):
    return res[key] if isinstance(res, dict) else getattr(res, key)


def _text(out: dict):
    for key, name in METHODS:
        r = out[key]
        if r is None:
            yield f"{name:15s}: none: {out['reasons'][key]}"
        else:
            yield f"{name:15s}: U_F = {r['speed']:.6f}, omega/omega_alpha = {r['frequency']:.6f}"
    yield f"lattice: {out['lattice']}"
    if "root_locus_csv" in out:
        yield f"root locus: {out['root_locus_csv']}"
