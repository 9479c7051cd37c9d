"""Fig. 6: linear flutter, root locus of the ROM (R = 20) with V-g and p-k (exact C(k)); U_L.

No time simulation: eigenvalues of the linear system (library). Paper: V-g gives
U_L ~ 6.29, "in good agreement with that obtained from the root locus method".
"""

from __future__ import annotations

import argparse

import numpy as np

import airfoil_rom as ar
from airfoil_rom import theodorsen

from .common import out_dir, plt, write_csv, write_json

PAPER_UL = 6.29


def run(out="out/fig06", n_speeds: int = 80, plot: bool = False) -> dict:
    out = out_dir(out)
    fp = ar.flutter_speed()
    U = np.linspace(0.5, 8.0, n_speeds)
    rl = ar.root_locus(U)
    rl.save(out / "root_locus.csv")
    br = rl.branches()
    vg = theodorsen.vg_curves()
    pk = theodorsen.pk_curves(U=U)
    summ = theodorsen.flutter_summary()
    write_csv(
        out / "vg.csv",
        {
            "U": vg["U"][:, 0],
            "freq_0": vg["frequency"][:, 0],
            "g_0": vg["damping"][:, 0],
            "U_1": vg["U"][:, 1],
            "freq_1": vg["frequency"][:, 1],
            "g_1": vg["damping"][:, 1],
        },
    )
    result = {
        "rom": fp.to_dict(),
        **summ,
        "paper_U_L": PAPER_UL,
        "rom_vs_paper": fp.speed / PAPER_UL - 1,
        "lattice": "M = 40, 200 wake elements (5 chords), w = 0.996, paper shedding, R = 20 + static correction",
    }
    write_json(out / "fig06.json", result)
    if plot:
        fig, ax = plt.subplots(1, 2, figsize=(10, 4.2))
        for j in range(br.shape[1]):
            ax[0].plot(
                U, np.abs(br[:, j].imag), "o", ms=3, mfc="none", label="root locus R=20" if j == 0 else None
            )
            ax[1].plot(U, br[:, j].real, "o", ms=3, mfc="none", label="root locus R=20" if j == 0 else None)
        for j in range(2):
            m = (vg["U"][:, j] > 0.5) & (vg["U"][:, j] < 8.0)
            ax[0].plot(
                vg["U"][m, j], vg["frequency"][m, j], "k.", ms=2, label="V-g (Theodorsen)" if j == 0 else None
            )
            # required structural damping g > 0 means unstable: Re(p) ~ g omega / 2 near g = 0
            ax[1].plot(
                vg["U"][m, j],
                0.5 * vg["damping"][m, j] * vg["frequency"][m, j],
                "k.",
                ms=2,
                label="V-g: g omega/2" if j == 0 else None,
            )
            ax[1].plot(U, pk["damping"][:, j], "-", lw=1, label="p-k Re(p)" if j == 0 else None)
        for a_ in ax:
            a_.axvline(fp.speed, color="r", lw=0.8)
            a_.set_xlabel("U")
        ax[0].set_ylabel("omega / omega_alpha")
        ax[1].set_ylabel("damping Re(lambda)")
        ax[1].axhline(0, color="k", lw=0.5)
        ax[0].legend(fontsize=8)
        ax[1].legend(fontsize=8)
        fig.suptitle(
            f"U_L: ROM {fp.speed:.4f}, V-g {summ['vg']['speed']:.4f}, Jones {summ['vg_jones']['speed']:.4f}"
        )
        fig.tight_layout()
        fig.savefig(out / "fig06_flutter.png", dpi=120)
        plt.close(fig)
        result["figures"] = ["fig06_flutter.png"]
    return result


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--out", default="out/fig06")
    a = p.parse_args(argv)
    r = run(a.out, plot=True)
    print(
        f"U_L: ROM {r['rom']['speed']:.6f}, V-g {r['vg']['speed']:.6f}, p-k {r['pk']['speed']:.6f}, "
        f"Jones {r['vg_jones']['speed']:.6f}"
    )


if __name__ == "__main__":
    main()
