"""Command-line interface: ``airfoil-rom flutter|lift|eigenvalues|simulate``.

Examples::

    airfoil-rom flutter --json
    airfoil-rom lift --motion pitch --k 1.0 --json
    airfoil-rom eigenvalues --json
    airfoil-rom simulate --speed-ratio 0.3 --alpha0-deg 3 --tau-end 2000 --json
    airfoil-rom simulate --speed 2.0 --freeplay-deg 0 --eta-k 0 --csv run.csv
    airfoil-rom statespace --speed 5.0 --out sys.mat

Defaults are the case of Zhao & Hu (2004): mu = 100, a = -0.5, x_alpha = 0.25,
r_alpha = 0.5, omega_h/omega_alpha = 0.2, alpha_s = 0.5 deg, eta_k = 3,
M = 40, 200 wake elements, w = 0.996, R = 20 with the static correction.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys

import numpy as np

from . import theodorsen
from .aeroelastic import aeroelastic_system
from .flutter import flutter_speed, root_locus
from .integrator import DEFAULT_STEP, DivergenceError, simulate
from .lift_response import lift_transfer
from .parameters import LatticeParams, PitchStiffness, RomParams, SectionParams
from .response import response_summary
from .vortex_lattice import lattice_basis

__all__ = ["main", "build_parser"]


def _add_model_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("section")
    g.add_argument("--mu", type=float, default=100.0, help="mass ratio m/(pi rho b^2) (default 100)")
    g.add_argument("--a", type=float, default=-0.5, help="elastic axis from mid-chord, semichords (-0.5)")
    g.add_argument("--x-alpha", type=float, default=0.25, help="mass centre behind elastic axis (0.25)")
    g.add_argument("--r-alpha", type=float, default=0.5, help="radius of gyration, semichords (0.5)")
    g.add_argument("--omega-ratio", type=float, default=0.2, help="omega_h/omega_alpha (0.2)")
    g = p.add_argument_group("pitch non-linearity")
    g.add_argument("--freeplay-deg", type=float, default=0.5, help="freeplay alpha_s in degrees (0.5)")
    g.add_argument("--eta-k", type=float, default=3.0, help="cubic stiffness ratio, rad^-2 (3)")
    g = p.add_argument_group("lattice")
    g.add_argument("--n-chord", type=int, default=40, help="chord elements M (40)")
    g.add_argument("--n-wake", type=int, default=200, help="wake elements (200)")
    g.add_argument("--relaxation", type=float, default=0.996, help="wake relaxation w, 0<w<1 (0.996)")
    g.add_argument("--shedding", choices=("paper", "hall"), default="paper", help="shedding form (paper)")
    g = p.add_argument_group("reduced-order model")
    g.add_argument("--modes", type=int, default=20, help="retained aerodynamic modes R (20)")
    g.add_argument("--no-static-correction", action="store_true", help="omit the static correction")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _model(args):
    sec = SectionParams(args.mu, args.a, args.x_alpha, args.r_alpha, args.omega_ratio)
    st = PitchStiffness(math.radians(args.freeplay_deg), args.eta_k)
    lat = LatticeParams(args.n_chord, args.n_wake, args.relaxation, args.shedding)
    rom = RomParams(args.modes, not args.no_static_correction)
    lattice_basis(lat).check_mode_count(rom.n_modes)
    return sec, st, lat, rom


def _lattice_dict(lat: LatticeParams, rom: RomParams) -> dict:
    return {
        "n_chord": lat.n_chord,
        "n_wake": lat.n_wake,
        "wake_length": lat.wake_length,
        "relaxation": lat.relaxation,
        "shedding": lat.shedding,
        "modes": rom.n_modes,
        "static_correction": rom.static_correction,
    }


def _cmd_flutter(args) -> dict:
    sec, _, lat, rom = _model(args)
    fp = flutter_speed(sec, lat, rom)
    out = {"rom": fp.to_dict(), **theodorsen.flutter_summary(sec), "lattice": _lattice_dict(lat, rom)}
    if args.save_locus:
        U = np.linspace(args.u_min, args.u_max, args.n_speeds)
        root_locus(U, sec, lat, rom).save(args.save_locus)
        out["root_locus_csv"] = args.save_locus
    return out


def _c_dict(C: complex) -> dict:
    return {
        "amplitude": float(abs(C)),
        "phase_deg": float(np.degrees(np.angle(C))),
        "real": float(C.real),
        "imag": float(C.imag),
    }


def _cmd_lift(args) -> dict:
    sec, _, lat, rom = _model(args)
    sc = not args.no_static_correction and args.with_static_correction
    rom_l = RomParams(rom.n_modes, sc)
    C_rom = lift_transfer(args.k, args.motion, sec.a, "rom", lat, rom_l, static_correction=sc)
    C_dis = lift_transfer(args.k, args.motion, sec.a, "discrete", lat)
    C_full = lift_transfer(args.k, args.motion, sec.a, "full", lat)
    if args.motion == "plunge":
        C_th = theodorsen.lift_coefficient_plunge(args.k)
    else:
        C_th = theodorsen.lift_coefficient_pitch(args.k, sec.a)
    return {
        "k": args.k,
        "motion": args.motion,
        "rom": _c_dict(complex(C_rom)),
        "discrete": _c_dict(complex(C_dis)),
        "full": _c_dict(complex(C_full)),
        "theodorsen": _c_dict(complex(C_th)),
        "lattice": _lattice_dict(lat, rom_l),
    }


def _pairs(z) -> list:
    return [[float(v.real), float(v.imag)] for v in z]


def _cmd_eigenvalues(args) -> dict:
    _, _, lat, rom = _model(args)
    b = lattice_basis(lat)
    return {
        "discrete": _pairs(b.discrete_eigs),
        "continuous": _pairs(b.eigs),
        "retained": _pairs(b.eigs[: rom.n_modes]),
        "note": "continuous eigenvalues of A_c^-1 B_c per convected element (U/dx = 1), "
        "ordered by distance from the origin",
        "logm_relative_residual": b.logm_error,
        "lattice": _lattice_dict(lat, rom),
    }


def _cmd_simulate(args) -> dict:
    sec, st, lat, rom = _model(args)
    UL = None
    if args.speed is not None:
        U = args.speed
    else:
        UL = flutter_speed(sec, lat, rom).speed
        U = args.speed_ratio * UL
    system = aeroelastic_system(U, sec, st, lat, rom)
    y0 = np.zeros(system.n)
    y0[system.i_h] = args.h0
    y0[system.i_alpha] = math.radians(args.alpha0_deg)
    out = {"U": U, "U_L": UL, "speed_ratio": (U / UL) if UL else None}
    try:
        res = simulate(system, y0, args.tau_end, dt_out=args.dt_out, h_max=args.max_step)
    except DivergenceError as exc:
        out.update({"diverged": True, "message": str(exc)})
        return out
    transient = args.transient if args.transient is not None else 0.5 * args.tau_end
    out.update(response_summary(res.t, res.h, res.alpha, res.hdot, res.alphadot, transient))
    out.update({"diverged": False, "n_events": res.n_events, "tau_end": args.tau_end})
    if args.csv:
        loads = res.loads()
        with open(args.csv, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["tau", "h", "alpha", "hdot", "alphadot", "cl", "cm"])
            for i in range(res.t.size):
                w.writerow(
                    [
                        res.t[i],
                        res.h[i],
                        res.alpha[i],
                        res.hdot[i],
                        res.alphadot[i],
                        loads["cl"][i],
                        loads["cm"][i],
                    ]
                )
        out["csv"] = args.csv
    return out


def _cmd_statespace(args) -> dict:
    from .statespace import linear_state_space, save_state_space

    sec, _, lat, rom = _model(args)
    U = args.speed if args.speed is not None else args.speed_ratio * flutter_speed(sec, lat, rom).speed
    ss = linear_state_space(U, sec, lat, rom)
    path = save_state_space(ss, args.out)
    return {
        "U": U,
        "out": str(path),
        "n_states": ss.A.shape[0],
        "inputs": list(ss.input_names),
        "outputs": list(ss.output_names),
        "max_real_pole": float(ss.poles().real.max()),
    }


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="airfoil-rom",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="command", required=True)

    f = sub.add_parser("flutter", help="linear flutter: ROM root locus, V-g, p-k, V-g with Jones")
    _add_model_options(f)
    f.add_argument("--save-locus", metavar="CSV", help="save the root locus of the structural branches")
    f.add_argument("--u-min", type=float, default=0.5)
    f.add_argument("--u-max", type=float, default=10.0)
    f.add_argument("--n-speeds", type=int, default=96)
    f.set_defaults(run=_cmd_flutter)

    li = sub.add_parser("lift", help="lift response to harmonic plunge or pitch vs Theodorsen")
    _add_model_options(li)
    li.add_argument("--motion", choices=("plunge", "pitch"), default="plunge")
    li.add_argument("--k", type=float, default=0.5, help="reduced frequency omega b / U_inf")
    li.add_argument(
        "--with-static-correction",
        action="store_true",
        help="include the static correction in the ROM (Section 5 neglects it)",
    )
    li.set_defaults(run=_cmd_lift)

    e = sub.add_parser("eigenvalues", help="discrete and continuous aerodynamic eigenvalues (Fig. 4)")
    _add_model_options(e)
    e.set_defaults(run=_cmd_eigenvalues)

    s = sub.add_parser("simulate", help="non-linear time response")
    _add_model_options(s)
    sp = s.add_mutually_exclusive_group()
    sp.add_argument("--speed-ratio", type=float, default=0.3, help="U/U_L (default 0.3)")
    sp.add_argument("--speed", type=float, default=None, help="reduced velocity U")
    s.add_argument("--alpha0-deg", type=float, default=3.0)
    s.add_argument("--h0", type=float, default=0.0)
    s.add_argument("--tau-end", type=float, default=2000.0)
    s.add_argument("--transient", type=float, default=None, help="analyse after this tau (T/2)")
    s.add_argument("--dt-out", type=float, default=0.1)
    s.add_argument("--max-step", type=float, default=DEFAULT_STEP)
    s.add_argument("--csv", metavar="FILE", help="write the time history")
    s.set_defaults(run=_cmd_simulate)
    ss = sub.add_parser("statespace", help="linearised state space (A, B, C, D) to .npz or .mat")
    _add_model_options(ss)
    g = ss.add_mutually_exclusive_group(required=True)
    g.add_argument("--speed", type=float, help="reduced velocity U")
    g.add_argument("--speed-ratio", type=float, help="U/U_L")
    ss.add_argument("--out", required=True, help="output file, .npz or .mat")
    ss.set_defaults(run=_cmd_statespace)
    return p


def _print_human(cmd: str, out: dict) -> None:
    if cmd == "flutter":
        print(
            f"ROM root locus : U_L = {out['rom']['speed']:.6f}, omega/omega_a = {out['rom']['frequency']:.6f}"
        )
        for key, name in (("vg", "V-g exact C(k)"), ("pk", "p-k exact C(k)"), ("vg_jones", "V-g Jones")):
            print(f"{name:15s}: U_F = {out[key]['speed']:.6f}, omega/omega_a = {out[key]['frequency']:.6f}")
        print(f"lattice: {out['lattice']}")
    elif cmd == "lift":
        print(f"C_L per unit {out['motion']} amplitude at k = {out['k']:g}")
        for key in ("theodorsen", "rom", "full", "discrete"):
            c = out[key]
            print(f"  {key:10s}: |C_L| = {c['amplitude']:.5f}, phase = {c['phase_deg']:+.3f} deg")
    elif cmd == "eigenvalues":
        d, c = np.array(out["discrete"]), np.array(out["continuous"])
        print(f"{len(d)} discrete eigenvalues, max |z| = {np.hypot(d[:, 0], d[:, 1]).max():.6f}")
        print(f"continuous (per element), max Re = {c[:, 0].max():.6g}, min Re = {c[:, 0].min():.6g}")
        print("closest to the origin:")
        for re, im in out["retained"]:
            print(f"  {re:+.6f} {im:+.6f}j")
    else:
        for k, v in out.items():
            print(f"{k}: {v}")


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        out = args.run(args)
    except ValueError as exc:
        print(f"airfoil-rom: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(out))
    else:
        _print_human(args.command, out)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
