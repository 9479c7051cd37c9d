"""Lattice convergence: U_L and the lift error against Theodorsen as the lattice changes.

Three one-parameter studies around the paper's lattice (M = 40, 200 wake elements = 5 chords,
w = 0.996, paper shedding):

* wake length from 2 to 20 chords at M = 40, w = 0.996;
* chord elements M from 20 to 160 at a 5-chord wake, w rescaled to w**(40/M) so that the
  decay per unit wake length stays that of the paper's lattice (w acts once per element);
* the relaxation w from 0.9 to 0.999 at M = 40, 200 wake elements.

For each lattice: the ROM's linear flutter speed (root locus, R = the smallest valid mode
count >= 20, with the static correction), the exact-C(k) p-k value as the reference line,
and the lift errors for pitch about a = -0.5 at k = 0.5 and 1 of the discrete lattice and of
the ROM (without the static correction, as in the paper's Section 5). No time simulation:
eigenvalues and frequency responses of the library's linear models (like Fig. 6).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import airfoil_rom as ar
from airfoil_rom import pk_method, theodorsen
from airfoil_rom.sweeps import parallel_map

from .common import out_dir, plt, write_csv, write_json

K_VALUES = (0.5, 1.0)
PAPER = {"n_chord": 40, "wake_chords": 5.0, "relaxation": 0.996}

STUDIES = {
    "quick": {
        "wake_chords": (2.0, 3.0, 5.0, 10.0, 20.0),
        "n_chord": (20, 40, 80, 160),
        "relaxation": (0.9, 0.98, 0.995, 0.996, 0.999),
    },
    "full": {
        "wake_chords": (2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 7.5, 10.0, 12.5, 15.0, 20.0),
        "n_chord": (20, 30, 40, 60, 80, 120, 160),
        "relaxation": (0.9, 0.95, 0.98, 0.99, 0.995, 0.996, 0.997, 0.998, 0.999),
    },
    "tiny": {"wake_chords": (2.0, 5.0), "n_chord": (20, 40), "relaxation": (0.95, 0.996)},
}


def lattice_of(study: str, value) -> ar.LatticeParams:
    """The lattice of one point of a study (the paper's lattice with one parameter changed)."""
    if study == "wake_chords":
        return ar.LatticeParams.from_wake_length(
            PAPER["n_chord"], 2.0 * value, PAPER["relaxation"], rescale_relaxation=False
        )
    if study == "n_chord":
        return ar.LatticeParams.from_wake_length(int(value), 2.0 * PAPER["wake_chords"], PAPER["relaxation"])
    if study == "relaxation":
        return ar.LatticeParams(n_chord=PAPER["n_chord"], n_wake=200, relaxation=float(value))
    raise ValueError(f"unknown study {study!r}")


def mode_count(basis: ar.LatticeBasis, R: int = 20) -> int:
    """The smallest mode count >= R that does not split a complex pair."""
    return min(r for r in basis.valid_mode_counts(R + 2) if r >= R)


def point(item) -> dict:
    """U_L and lift errors of one lattice (runs in a worker process)."""
    study, value = item
    lat = lattice_of(study, value)
    basis = ar.lattice_basis(lat)
    R = mode_count(basis)
    fp = ar.flutter_speed(lattice=lat, rom=ar.RomParams(n_modes=R))
    row = {
        "study": study,
        "value": value,
        "n_chord": lat.n_chord,
        "n_wake": lat.n_wake,
        "relaxation": lat.relaxation,
        "wake_chords": lat.wake_length / 2.0,
        "nyquist_modes": basis.n_nyquist,
        "R": R,
        "U_L": fp.speed,
        "frequency": fp.frequency,
    }
    for k in K_VALUES:
        ref = theodorsen.lift_coefficient_pitch(k, -0.5)
        for model in ("discrete", "rom"):
            C = ar.lift_transfer(
                k, "pitch", -0.5, model, lattice=lat, rom=ar.RomParams(n_modes=R, static_correction=False)
            )
            err = ar.lift_errors(C, ref)
            row[f"{model}_amp_err_k{k:g}"] = err["amplitude_error"]
            row[f"{model}_phase_err_deg_k{k:g}"] = err["phase_error_deg"]
    return row


def guidance(rows: list[dict], U_pk: float) -> list[str]:
    """Plain statements of what lattice gives what accuracy, read off the rows."""
    lines = []
    wake = sorted((r for r in rows if r["study"] == "wake_chords"), key=lambda r: r["value"])
    for tol in (0.01, 0.005):
        ok = [r["value"] for r in wake if abs(r["U_L"] / U_pk - 1) <= tol]
        if ok:
            lines.append(
                f"U_L within {100 * tol:g} % of exact p-k: wake of {min(ok):g} chords or more at M = 40, w = 0.996 "
                f"(of the wakes computed: {', '.join(f'{v:g}' for v in ok)})"
            )
        else:
            lines.append(
                f"U_L within {100 * tol:g} % of exact p-k: no wake length computed reaches it at M = 40, w = 0.996"
            )
    if len(wake) >= 2:
        short, long_ = wake[0], wake[-1]
        lines.append(
            f"the ROM's lift error at k = 1 (R = {short['R']}-{long_['R']}, no static correction) grows with the "
            f"wake: {100 * short['rom_amp_err_k1']:+.1f} % at {short['value']:g} chords, "
            f"{100 * long_['rom_amp_err_k1']:+.1f} % at {long_['value']:g} chords; a longer wake puts more slow modes "
            "below a given frequency, so R must grow with the wake length to keep the same band"
        )
    mrows = sorted((r for r in rows if r["study"] == "n_chord"), key=lambda r: r["value"])
    for tol in (0.01, 0.005):
        ok = [r["value"] for r in mrows if abs(r["discrete_amp_err_k1"]) <= tol]
        if ok:
            lines.append(
                f"discrete lift amplitude at k = 1 within {100 * tol:g} %: M >= {min(ok)} (5-chord wake)"
            )
    return lines


def run(
    out="out/convergence", mode: str = "quick", workers: int = 2, scheduler=None, progress: bool = True
) -> dict:
    out = out_dir(out)
    studies = STUDIES[mode]
    items = [(s, v) for s, values in studies.items() for v in values]
    rows = parallel_map(
        point, items, workers=workers, scheduler=scheduler, desc="lattice convergence", progress=progress
    )
    U_pk = pk_method.pk_flutter()["speed"]
    write_csv(out / "convergence.csv", {key: [r[key] for r in rows] for key in rows[0]})
    result = {"pk_exact_U_L": U_pk, "rows": rows, "guidance": guidance(rows, U_pk), "mode": mode}
    write_json(out / "convergence.json", result)
    return result


def plot(result: dict, out="out/convergence") -> list[str]:
    """U_L and the lift errors against each lattice parameter."""
    out = Path(out)
    rows, studies = result["rows"], STUDIES[result["mode"]]
    U_pk = result["pk_exact_U_L"]
    labels = {
        "wake_chords": "wake length [chords] (M = 40, w = 0.996)",
        "n_chord": "chord elements M (5-chord wake, w = 0.996^(40/M))",
        "relaxation": "relaxation w (M = 40, 200 wake elements)",
    }
    fig, ax = plt.subplots(2, 3, figsize=(14, 7.5))
    for j, study in enumerate(studies):
        rs = sorted((r for r in rows if r["study"] == study), key=lambda r: r["value"])
        x = [r["value"] for r in rs]
        ax[0, j].plot(x, [r["U_L"] for r in rs], "o-", label="ROM root locus (R >= 20, static corr.)")
        ax[0, j].axhline(U_pk, color="k", ls="--", lw=1, label=f"exact p-k {U_pk:.4f}")
        ax[0, j].axhline(6.29, color="tab:gray", ls=":", lw=1, label="paper 6.29")
        ax[0, j].set_ylabel("U_L = U_inf/(b omega_alpha) [-]")
        ax[0, j].set_title(f"flutter speed vs {study.replace('_', ' ')}")
        for k, mk in zip(K_VALUES, ("o", "s"), strict=True):
            ax[1, j].plot(
                x,
                [100 * r[f"discrete_amp_err_k{k:g}"] for r in rs],
                mk + "-",
                label=f"discrete, k = {k:g}",
            )
            ax[1, j].plot(
                x,
                [100 * r[f"rom_amp_err_k{k:g}"] for r in rs],
                mk + "--",
                mfc="none",
                label=f"ROM (no static corr.), k = {k:g}",
            )
        ax[1, j].axhline(0, color="k", lw=0.5)
        ax[1, j].set_ylabel("lift amplitude error vs Theodorsen [%]")
        ax[1, j].set_title("pitch about a = -0.5")
        for a_ in ax[:, j]:
            a_.set_xlabel(labels[study])
            a_.legend(fontsize=7)
    fig.suptitle("Lattice convergence of the Zhao & Hu vortex-lattice ROM (paper section, mu = 100)")
    fig.tight_layout()
    fig.savefig(out / "convergence.png", dpi=120)
    plt.close(fig)
    return ["convergence.png"]


def report_lines(cv: dict) -> list[str]:
    """The lattice-convergence section of the report; the paper's lattice is the relaxation
    study's w = 0.996 row (M = 40, 200 wake elements: the lattice of Fig. 6)."""
    U_pk = cv["pk_exact_U_L"]
    L = [
        "## Lattice convergence (beyond the paper)",
        "",
        "The paper uses one lattice (M = 40, 5-chord wake, w = 0.996). Lattices with a negative-real "
        "discrete eigenvalue (most others) have no real logarithm (Eq. 21); their Nyquist mode gets the "
        "real eigenvalue that keeps its DC response (docs/lattice.md). U_L: ROM root locus, R >= 20 "
        "with the static correction; lift errors: pitch about a = -0.5 against Theodorsen.",
        "",
        "| study | M | n_wake | w | wake [chords] | Nyquist modes | U_L | vs exact p-k | discrete lift error k = 0.5 / 1 | ROM (no static corr.) k = 0.5 / 1 |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r_ in cv["rows"]:
        L.append(
            f"| {r_['study']} | {r_['n_chord']} | {r_['n_wake']} | {r_['relaxation']:.5f} | {r_['wake_chords']:g} | "
            f"{r_['nyquist_modes']} | {r_['U_L']:.5f} | {100 * (r_['U_L'] / U_pk - 1):+.2f} % | "
            f"{100 * r_['discrete_amp_err_k0.5']:+.2f} / {100 * r_['discrete_amp_err_k1']:+.2f} % | "
            f"{100 * r_['rom_amp_err_k0.5']:+.2f} / {100 * r_['rom_amp_err_k1']:+.2f} % |"
        )
    L += ["", f"Exact p-k (Theodorsen C(k)): U_L = {U_pk:.5f}.", ""]
    L += [f"- {g}" for g in cv["guidance"]]
    L += ["", "![](convergence/convergence.png)", ""]
    paper = next(r for r in cv["rows"] if (r["n_chord"], r["n_wake"], r["relaxation"]) == (40, 200, 0.996))
    L.append(
        "Verdict: beyond the paper (no paper numbers to compare); the paper's lattice gives U_L "
        f"{100 * (paper['U_L'] / U_pk - 1):+.2f} % from the exact p-k value."
    )
    L.append("")
    return L


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="out/convergence", help="output folder (default: out/convergence)")
    p.add_argument(
        "--mode", choices=sorted(STUDIES), default="quick", help="how many lattices (default: quick)"
    )
    p.add_argument("--workers", type=int, default=2, help="worker processes (default: 2)")
    args = p.parse_args(argv)
    r = run(args.out, args.mode, args.workers)
    plot(r, args.out)
    print(f"exact p-k U_L = {r['pk_exact_U_L']:.6f}")
    for row in r["rows"]:
        print(
            f"{row['study']:>12} {row['value']:>7g}: M = {row['n_chord']:>3}, n_wake = {row['n_wake']:>4}, "
            f"w = {row['relaxation']:.5f}, U_L = {row['U_L']:.5f}, discrete lift error k=1 "
            f"{100 * row['discrete_amp_err_k1']:+.2f} %"
        )
    for line in r["guidance"]:
        print(line)


if __name__ == "__main__":
    main()
