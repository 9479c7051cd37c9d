"""Fig. 6: linear flutter, root locus of the ROM (R = 20) with V-g and p-k (exact C(k)); U_L.

No time simulation: eigenvalues of the linear system (library). Paper: V-g gives
U_L ~ 6.29, "in good agreement with that obtained from the root locus method".
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import airfoil_rom as ar
from airfoil_rom import classical_flutter, pk_method, vg_method

from .common import out_dir, plt, read_csv, write_csv, write_json
from .report import verdict

PAPER_UL = 6.29
# the paper prints U_L as 6.29: a value is reproduced within half a unit of its last digit
PAPER_UL_HALF_DIGIT = 0.005 / 6.29


def run(out="out/fig06", n_speeds: int = 80) -> dict:
    out = out_dir(out)
    fp = ar.flutter_speed()
    U = np.linspace(0.5, 8.0, n_speeds)
    ar.root_locus(U).save(out / "root_locus.csv")
    vg = vg_method.vg_curves()
    pk = pk_method.pk_curves(U=U)
    summ = classical_flutter.flutter_summary()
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
    write_csv(
        out / "pk.csv",
        {"U": U, **{f"{key}_{j}": pk[key][:, j] for j in range(2) for key in ("frequency", "damping")}},
    )
    result = {
        "rom": fp.to_dict(),
        **summ,
        "paper_U_L": PAPER_UL,
        "rom_vs_paper": fp.speed / PAPER_UL - 1,
        "lattice": "M = 40, 200 wake elements (5 chords), w = 0.996, paper shedding, R = 20 + static correction",
    }
    write_json(out / "fig06.json", result)
    return result


def plot(result: dict, out="out/fig06") -> list[str]:
    """Fig. 6 from the root locus, V-g and p-k files of :func:`run`."""
    out = Path(out)
    rl, vgc, pkc = (read_csv(out / f) for f in ("root_locus.csv", "vg.csv", "pk.csv"))
    U = rl["U"]
    n_br = sum(1 for k in rl if k.startswith("re_"))
    br = np.column_stack([rl[f"re_{j}"] + 1j * rl[f"im_{j}"] for j in range(n_br)])
    UL = result["rom"]["speed"]
    # colours: root locus branches C0/C1 (open circles), p-k branches C2/C4 (lines),
    # V-g black dots, U_L a grey dashed line (no colour shared with a curve)
    rl_col, pk_col = ("C0", "C1"), ("C2", "C4")
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.6))
    for j in range(br.shape[1]):
        lab = f"root locus, ROM R = 20 (from omega = {abs(br[0, j].imag):.2f})"
        kw = {"ms": 3, "mfc": "none", "color": rl_col[j % 2], "ls": "none", "label": lab}
        ax[0].plot(U, np.abs(br[:, j].imag), "o", **kw)
        ax[1].plot(U, br[:, j].real, "o", **kw)
    for j, (Uv, f, g) in enumerate(
        ((vgc["U"], vgc["freq_0"], vgc["g_0"]), (vgc["U_1"], vgc["freq_1"], vgc["g_1"]))
    ):
        m = (Uv > 0.5) & (Uv < 8.0)
        ax[0].plot(Uv[m], f[m], "k.", ms=2, label="V-g, exact C(k)" if j == 0 else None)
        # required structural damping g > 0 means unstable: Re(p) ~ g omega / 2 near g = 0
        ax[1].plot(
            Uv[m], 0.5 * g[m] * f[m], "k.", ms=2, label="V-g, exact C(k): g omega/2" if j == 0 else None
        )
        for a_, key in ((ax[0], "frequency"), (ax[1], "damping")):
            lab = f"p-k, exact C(k) (from omega = {pkc[f'frequency_{j}'][0]:.2f})"
            a_.plot(pkc["U"], pkc[f"{key}_{j}"], "-", lw=1, color=pk_col[j], label=lab)
    for a_ in ax:
        a_.axvline(UL, color="0.4", ls="--", lw=1, label=f"U_L = {UL:.4f} (ROM root locus)")
        a_.set_xlabel("U = U_inf / (b omega_alpha) [-]")
    ax[0].set_ylabel("omega / omega_alpha [-]")
    ax[1].set_ylabel("damping Re(lambda) / omega_alpha [-]")
    ax[1].axhline(0, color="k", lw=0.5)
    ax[0].set_title("(a) frequency")
    ax[1].set_title("(b) damping")
    ax[0].legend(fontsize=7, loc="center left")
    ax[1].legend(fontsize=7, loc="lower left")
    fig.suptitle(
        f"Linear flutter: U_L ROM {UL:.4f}, V-g/p-k exact C(k) {result['vg']['speed']:.4f}, "
        f"V-g Jones {result['vg_jones']['speed']:.4f} (paper 6.29)"
    )
    fig.tight_layout()
    fig.savefig(out / "fig06_flutter.png", dpi=120)
    plt.close(fig)
    return ["fig06_flutter.png"]


def _ul_verdict(u: float, extra: str = "") -> str:
    r = u / PAPER_UL - 1
    if abs(r) <= PAPER_UL_HALF_DIGIT:
        return verdict("reproduced", f"{100 * r:+.3f} % from 6.29, within its last printed digit{extra}")
    if abs(r) <= 0.01:
        return verdict("partly", f"{100 * r:+.2f} % from 6.29, beyond its last digit{extra}")
    return verdict("not reproduced", f"{100 * r:+.2f} % from 6.29{extra}")


def report_lines(f6: dict) -> list[str]:
    """The Fig. 6 section of the report."""
    jones = f6["vg_jones"]["speed"]
    return [
        "## Fig. 6: linear flutter",
        "",
        'Paper: U_L ~ 6.29 from V-g with Theodorsen\'s model, "in good agreement" with the root locus of the '
        "ROM (R = 20). The paper gives no frequency. A value is *reproduced* within half a unit of the last "
        "printed digit (6.29 +- 0.005, 0.08 %).",
        "",
        "| method | U_L | omega/omega_alpha | verdict |",
        "|---|---|---|---|",
        "| paper (V-g and root locus) | 6.29 | - | - |",
        f"| ROM root locus R = 20 | {f6['rom']['speed']:.6f} ({100 * f6['rom_vs_paper']:+.3f} % vs paper) | "
        f"{f6['rom']['frequency']:.4f} | {_ul_verdict(f6['rom']['speed'])} |",
        f"| V-g, exact C(k) | {f6['vg']['speed']:.6f} | {f6['vg']['frequency']:.4f} | "
        + _ul_verdict(
            f6["vg"]["speed"],
            ": Theodorsen's exact C(k) gives about 0.5 % less than the paper's 6.29; the classical 6.2851 "
            "(Lee, Price & Wong 1999) uses R. T. Jones' approximation (next rows)",
        )
        + " |",
        f"| p-k, exact C(k) | {f6['pk']['speed']:.6f} | {f6['pk']['frequency']:.4f} | "
        + _ul_verdict(f6["pk"]["speed"], ": equal to V-g with the same C(k), as it must be at g = 0")
        + " |",
        f"| V-g, Jones (Lee, Price & Wong: 6.2851) | {jones:.6f} | {f6['vg_jones']['frequency']:.4f} | "
        + _ul_verdict(jones, f"; {100 * (jones / 6.2851 - 1):+.4f} % from Lee, Price & Wong's 6.2851")
        + " |",
        "",
        "![](fig06/fig06_flutter.png)",
        "",
    ]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--out", default="out/fig06")
    a = p.parse_args(argv)
    r = run(a.out)
    plot(r, a.out)
    print(
        f"U_L: ROM {r['rom']['speed']:.6f}, V-g {r['vg']['speed']:.6f}, p-k {r['pk']['speed']:.6f}, "
        f"Jones {r['vg_jones']['speed']:.6f}"
    )


if __name__ == "__main__":
    main()
