"""The FMU's linear flutter speed U_L and its speed_ratio (U = speed_ratio U_L when speed_ratio > 0).

U_L is found once per configuration (section, lattice, ROM) and process.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import fields

from ..lattice_basis import lattice_basis
from ..parameter_table import U_MAX
from ..parameters import LatticeParams, RomParams, SectionParams
from .spec import _TABLE, PARAMETERS, validate_parameters

#: (section, lattice, rom) -> (U_L, why there is none): the flutter speeds found in this process.
_FLUTTER: dict[tuple, tuple[float, str]] = {}


#: The parameters U_L depends on: those of the table that are fields of the section, the
#: lattice and the ROM (the configuration :func:`airfoil_rom.flutter_speed` is given).
_CONFIGURATION = {f.name for cls in (SectionParams, LatticeParams, RomParams) for f in fields(cls)}
FLUTTER_PARAMETERS = tuple(v.name for v in PARAMETERS if v.session and v.name in _CONFIGURATION)


def _configuration(values: Mapping) -> tuple:
    spec = validate_parameters(dict(values, U=1.0))  # U does not enter U_L
    return spec.section, spec.lattice, spec.rom


def linear_flutter_speed(values: Mapping, search_dirs: Iterable = ()) -> tuple[float, str]:
    """(U_L, "") of the section, lattice and ROM in ``values``, or (nan, the reason) if the ROM root
    locus has no flutter speed in U = [0.05, 20].

    U_L is :func:`airfoil_rom.flutter_speed` (the first crossing of the imaginary axis by
    an eigenvalue of the linear system, Eq. 31 with the linear pitch spring), found once per
    configuration and process (~0.03-0.1 s). ``values`` are the session's parameters; U is
    not used. ValueError, naming the parameter, for an invalid one (as :class:`CoSimSession`).
    """
    key = _configuration(values)
    if key not in _FLUTTER:
        from ..flutter import flutter_speed  # scipy.optimize: only when U_L is needed

        section, lattice, rom = key
        # the shipped basis, if any, into the library's memory, where flutter_speed finds it
        lattice_basis(lattice, search_dirs=tuple(str(d) for d in search_dirs)).check_mode_count(rom.n_modes)
        try:
            _FLUTTER[key] = (flutter_speed(section=section, lattice=lattice, rom=rom).speed, "")
        except RuntimeError as exc:
            _FLUTTER[key] = (math.nan, str(exc))
    return _FLUTTER[key]


def known_flutter_speed(values: Mapping) -> tuple[float, str] | None:
    """(U_L, why not) if it has been found for the configuration of ``values`` in this process,
    else None (also for values that are not valid parameters); computes nothing."""
    try:
        return _FLUTTER.get(_configuration(values))
    except ValueError:
        return None


def seed_flutter_speed(values: Mapping, speed: float) -> None:
    """Record U_L of the configuration of ``values`` found elsewhere (the build's, for the defaults)."""
    _FLUTTER.setdefault(_configuration(values), (float(speed), ""))


def resolve_speed(values: Mapping, speed_ratio: float, search_dirs: Iterable = ()) -> dict:
    """The session's parameters: ``values`` with U = speed_ratio U_L if speed_ratio > 0.

    speed_ratio > 0 wins over the U in ``values``; speed_ratio = 0 leaves U as given.
    ValueError naming speed_ratio if it is out of range, if the configuration has no
    flutter speed, or if speed_ratio U_L is outside U's valid range.
    """
    r = _TABLE["speed_ratio"].check(speed_ratio)
    if r == 0.0:
        return dict(values)
    U_L, why = linear_flutter_speed(values, search_dirs)
    if not math.isfinite(U_L):
        raise ValueError(
            f"speed_ratio = {r:g} needs the linear flutter speed U_L of this section, lattice and ROM, "
            f"but the root locus has none ({why}); set speed_ratio = 0 and give U directly"
        )
    U = r * U_L
    if U > U_MAX:
        raise ValueError(
            f"speed_ratio = {r:g} gives U = speed_ratio U_L = {U:g} (U_L = {U_L:.10g}), outside U's valid "
            f"range (0, {U_MAX:g}]; valid range of speed_ratio here [0, {U_MAX / U_L:.6g}]"
        )
    return dict(values, U=U)
