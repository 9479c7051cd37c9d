"""Fig. 5: lift response to h = cos(k tau') and alpha = cos(k tau') at k = 0.5 and 1.0, ROM vs Theodorsen.

Plus the amplitude and phase error against k over 0.01-2 for the ROM (R = 20,
without the static correction as in Section 5), the full continuous model and
the discrete lattice. No time simulation: the harmonic responses are the
library's transfer functions (Eqs. 37-38) evaluated at s = ik.
Paper statement: "the unsteady lift response predicted by the model of vortex
lattice is almost the same as that predicted by Theodorsen's aerodynamics".
"""

from __future__ import annotations

import argparse

import numpy as np

import airfoil_rom as ar
from airfoil_rom import theodorsen

from .common import out_dir, plt, write_csv, write_json


def _ref(k, motion, a):
    if motion == "plunge":
        return theodorsen.lift_coefficient_plunge(k)
    if motion == "pitch":
        return theodorsen.lift_coefficient_pitch(k, a)
    return theodorsen.lift_coefficient_gust(k)


def run(out="out/fig05", n_k: int = 60, plot: bool = False, a: float = -0.5) -> dict:
    out = out_dir(out)
    cases = {}
    for k in (0.5, 1.0):
        for motion in ("plunge", "pitch"):
            ref = complex(_ref(k, motion, a))
            row = {"theodorsen": ref}
            for model in ("rom", "full", "discrete"):
                C = complex(ar.lift_transfer(k, motion, a, model))
                row[model] = C
                row[f"{model}_errors"] = ar.lift_errors(C, ref)
            cases[f"{motion}_k{k}"] = row
    ks = np.geomspace(0.01, 2.0, n_k)
    sweep = {"k": ks}
    for motion in ("plunge", "pitch"):
        ref = _ref(ks, motion, a)
        for model in ("rom", "full", "discrete"):
            C = ar.lift_transfer(ks, motion, a, model)
            sweep[f"{motion}_{model}_amplitude_error"] = np.abs(C) / np.abs(ref) - 1
            sweep[f"{motion}_{model}_phase_error_deg"] = np.degrees(np.angle(C / ref))
    write_csv(out / "lift_error_vs_k.csv", sweep)
    worst = {
        m: {
            "amplitude": float(max(abs(cases[c][f"{m}_errors"]["amplitude_error"]) for c in cases)),
            "phase_deg": float(max(abs(cases[c][f"{m}_errors"]["phase_error_deg"]) for c in cases)),
        }
        for m in ("rom", "full", "discrete")
    }
    # gust (issue 7): harmonic uniform gust against Theodorsen, step against Wagner
    from airfoil_rom.lift_response import gust_step_response

    gust = {}
    for k in (0.5, 1.0):
        ref = complex(theodorsen.lift_coefficient_gust(k))
        gust[f"k{k}"] = {
            m: ar.lift_errors(complex(ar.lift_transfer(k, "gust", a, m)), ref) for m in ("rom", "discrete")
        }
    tau_g = np.linspace(0.25, 40.0, 160)
    phi = theodorsen.wagner_function(tau_g, exact=True)
    step = {m: gust_step_response(tau_g, m) / (2 * np.pi) for m in ("rom", "discrete")}
    window = (tau_g >= 1.0) & (tau_g <= 20.0)
    gust["wagner_max_error_1_20"] = {m: float(np.abs(step[m] - phi)[window].max()) for m in step}
    write_csv(
        out / "gust_step.csv", {"tau": tau_g, "wagner": phi, **{f"{m}_over_2pi": v for m, v in step.items()}}
    )
    result = {
        "cases": cases,
        "worst_at_k_0.5_1.0": worst,
        "gust": gust,
        "paper": "ROM lift almost the same as Theodorsen",
    }
    write_json(out / "fig05.json", result)
    if plot:
        tau = np.linspace(0, 4 * np.pi / 0.5, 400)
        fig, axs = plt.subplots(2, 2, figsize=(10, 7))
        for ax, (key, title) in zip(
            axs.flat,
            [
                ("plunge_k0.5", "(a) h = cos k tau', k = 0.5"),
                ("pitch_k0.5", "(b) alpha = cos k tau', k = 0.5"),
                ("plunge_k1.0", "(c) h, k = 1.0"),
                ("pitch_k1.0", "(d) alpha, k = 1.0"),
            ],
            strict=True,
        ):
            k = 0.5 if "0.5" in key else 1.0
            e = np.exp(1j * k * tau)
            ax.plot(tau, (cases[key]["theodorsen"] * e).real, "k-", label="Theodorsen")
            ax.plot(tau[::8], (cases[key]["rom"] * e).real[::8], "o", ms=4, label="ROM R=20")
            ax.plot(tau, (cases[key]["discrete"] * e).real, "--", lw=1, label="discrete lattice")
            ax.set(title=title, xlabel="tau'", ylabel="C_L")
        axs[0, 0].legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "fig05_lift.png", dpi=120)
        plt.close(fig)
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        for motion, ls in (("plunge", "-"), ("pitch", "--")):
            for model in ("rom", "full", "discrete"):
                ax[0].semilogx(
                    ks, 100 * sweep[f"{motion}_{model}_amplitude_error"], ls, label=f"{motion} {model}"
                )
                ax[1].semilogx(ks, sweep[f"{motion}_{model}_phase_error_deg"], ls, label=f"{motion} {model}")
        ax[0].set(xlabel="k", ylabel="amplitude error [%]")
        ax[1].set(xlabel="k", ylabel="phase error [deg]")
        ax[0].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "fig05_errors.png", dpi=120)
        plt.close(fig)
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot(tau_g, phi, "k-", label="Wagner (exact)")
        ax.plot(tau_g, step["rom"], "--", label="ROM R=20")
        ax.plot(tau_g, step["discrete"], ":", label="discrete lattice")
        ax.set(xlabel="tau'", ylabel="C_L / (2 pi g)", title="uniform gust step: circulatory lift")
        ax.legend()
        fig.tight_layout()
        fig.savefig(out / "fig05_gust_wagner.png", dpi=120)
        plt.close(fig)
        result["figures"] = ["fig05_lift.png", "fig05_errors.png", "fig05_gust_wagner.png"]
    return result


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--out", default="out/fig05")
    a = p.parse_args(argv)
    r = run(a.out, plot=True)
    print("worst errors at k = 0.5, 1.0:", r["worst_at_k_0.5_1.0"])


if __name__ == "__main__":
    main()
