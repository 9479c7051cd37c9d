"""The classical flutter methods side by side: V-g and p-k with the exact C and V-g with Jones' C.

The classical solvers of the typical section with Theodorsen's aerodynamics live in modules
named after what they hold:

* :mod:`airfoil_rom.flutter_equation` - the structural matrices and Theodorsen's generalised
  forces in the dimensionless form of the structural equation (Eq. 6 of Zhao & Hu 2004),
  and :class:`~airfoil_rom.flutter_equation.NoFlutterCrossing`;
* :mod:`airfoil_rom.branch_tracking` - the mode tracking both methods use;
* :mod:`airfoil_rom.vg_method` - the V-g method (Theodorsen 1935; Smilg & Wasserman 1942;
  Bisplinghoff, Ashley & Halfman 1955, Sec. 9-6);
* :mod:`airfoil_rom.pk_method` - the p-k method (Hassig 1971).

This module holds :func:`flutter_summary`, which runs the three methods on one section.
The analytic reference functions (C(k), Jones, Wagner, Appendix B) are in
:mod:`airfoil_rom.theodorsen`.
"""

from __future__ import annotations

from .parameters import SectionParams
from .pk_method import pk_flutter
from .theodorsen import _section
from .vg_method import vg_flutter

__all__ = ["flutter_summary"]


def flutter_summary(section: SectionParams | None = None) -> dict:
    """Flutter speed and frequency by V-g and p-k (exact C) and by V-g with Jones' C.

    Parameters
    ----------
    section : SectionParams, optional

    Returns
    -------
    dict
        ``{"vg": {"speed", "frequency"}, "pk": {...}, "vg_jones": {...}}``,
        speeds in U_inf/(omega_alpha b), frequencies in omega/omega_alpha.

    Raises
    ------
    NoFlutterCrossing
        From the first method that finds no crossing.
    """
    sec = _section(section)
    out = {}
    for key, res in (
        ("vg", vg_flutter(sec, "exact")),
        ("pk", pk_flutter(sec, "exact")),
        ("vg_jones", vg_flutter(sec, "jones")),
    ):
        out[key] = {"speed": res["speed"], "frequency": res["frequency"]}
    return out
