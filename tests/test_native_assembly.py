"""The native FMU's assembly, basis file and U_L (fmu_src/native) against the Python library.

The C units are built and called through ctypes (tests/native_lib.py). The lattice basis reaches
them as the binary file airfoil_rom.native_basis writes; the references are
airfoil_rom.aeroelastic_system (every array of the coupled system and its load rows),
airfoil_rom.flutter_speed (U_L) and the library's error messages, for configurations off the
paper's case: two other sections, R = 10 and 30, the static correction off, damping, the flap
(hinge 0.6, 0.5 and one moved to a panel edge), the convected gust, and three other lattices.

Tolerance of the arrays. Both implementations round differently (BLAS blocking and FMA against
plain C loops; a regrouped static correction); the arrays come from products of the basis arrays
and one LU inverse of A_bar. The first-order bound on either's error, normwise relative to the
array's largest entry, is n eps cond_S(A_bar), with cond_S = || |A_bar^-1| |A_bar| ||_inf the
Skeel condition number (row-scaling invariant, 1e3-1e4 for these systems; Higham, Accuracy and
Stability of Numerical Algorithms, 2nd ed., Sec. 7.2 and 14.3): about 1e-11. The measured
differences are 1e-16-1e-13 (docs/native.md). U_L is compared to 1e-9: Brent stops within
xtol = 1e-10 of the root in both, the same algorithm on growth rates equal to rounding.
"""

from __future__ import annotations

import ctypes
import functools
import math
import struct
import zlib

import numpy as np
import pytest
from native_lib import (
    NAT_EBASIS,
    NAT_EINVAL,
    NAT_ENOFLUTTER,
    NAT_OK,
    CSystem,
    NativeBasis,
    NativeError,
    assemble,
    c_config,
    flap_geometry,
    flutter_speed,
    native_lib,
    system_arrays,
)

from airfoil_rom import aeroelastic_system
from airfoil_rom import flutter_speed as library_flutter_speed
from airfoil_rom.flap import flap_geometry as library_flap_geometry
from airfoil_rom.native_basis import HEADER_SIZE, native_basis_arrays, native_basis_bytes, write_native_basis
from airfoil_rom.parameters import FlapParams, LatticeParams, PitchStiffness, RomParams, SectionParams

EPS = np.finfo(float).eps
PAPER = LatticeParams()
SMALL = LatticeParams(n_chord=20, n_wake=100)
HALL = LatticeParams(n_chord=10, n_wake=60, shedding="hall")
SECTION2 = SectionParams(mu=20.0, a=-0.3, x_alpha=0.1, r_alpha=0.6, omega_ratio=0.5)
LOW_MU = SectionParams(mu=5.0, a=-0.4, x_alpha=0.2, r_alpha=0.5, omega_ratio=0.3)
DAMPED = SectionParams(zeta_h=0.02, zeta_alpha=0.05)

#: id -> (lattice, section, rom, flap, gust_convected, speeds U)
CONFIGS = {
    "paper": (PAPER, None, None, None, False, (2.0, 6.0)),
    "section mu 20 a -0.3": (PAPER, SECTION2, None, None, False, (1.5,)),
    "low mu 5": (PAPER, LOW_MU, None, None, False, (1.0,)),
    "R=10": (PAPER, None, RomParams(10), None, False, (3.0,)),
    "R=30": (PAPER, None, RomParams(30), None, False, (3.0,)),
    "static correction off": (PAPER, None, RomParams(20, False), None, False, (3.0,)),
    "damping": (PAPER, DAMPED, None, None, False, (4.0,)),
    "flap hinge 0.6": (PAPER, None, None, FlapParams(), False, (3.0,)),
    "flap hinge 0.5 omega 30": (
        PAPER,
        None,
        None,
        FlapParams(hinge=0.5, omega=30.0, zeta=0.7),
        False,
        (2.0,),
    ),
    "convected gust": (PAPER, None, None, None, True, (0.5, 5.0)),
    "convected gust, flap moved to an edge": (
        PAPER,
        SECTION2,
        None,
        FlapParams(hinge=0.63, zeta=1.4),
        True,
        (2.0,),
    ),
    "lattice M=20 n_wake=100": (SMALL, None, None, FlapParams(hinge=0.5), True, (3.0,)),
    "Hall shedding M=10": (HALL, None, RomParams(12), None, True, (2.0,)),
    "R = n_wake (no static correction)": (HALL, DAMPED, RomParams(60), None, False, (1.0,)),
}
#: the AeroelasticSystem attributes compared, then the load rows and the convected gust's arrays
SYSTEM_ATTRIBUTES = ("A_bar", "B_bar", "A0", "A_lin", "e", "B_in", "B_g", "T_g", "B_ghat", "Ga_g")
ARRAYS = SYSTEM_ATTRIBUTES + ("Ly", "Lyd", "Lg")
CONVECTED = ("B_G", "T_G", "B_Ghat", "Ga_G", "Lg_G")


@functools.cache
def basis_bytes(lattice: LatticeParams) -> bytes:
    return native_basis_bytes(lattice)


@functools.cache
def basis(lattice: LatticeParams) -> NativeBasis:
    return NativeBasis(basis_bytes(lattice))


def _cases():
    return [pytest.param(key, U, id=f"{key}, U={U:g}") for key, cfg in CONFIGS.items() for U in cfg[-1]]


def _library(key: str, U: float):
    lattice, section, rom, flap, conv, _ = CONFIGS[key]
    return aeroelastic_system(U, section, PitchStiffness(), lattice, rom, flap=flap, gust_convected=conv)


def _native(key: str, U: float) -> dict:
    lattice, section, rom, flap, conv, _ = CONFIGS[key]
    return assemble(basis(lattice), U, section, rom, flap, conv)


def _reference(py) -> dict:
    Ly, Lyd, Lg = py.load_rows
    ref = {name: getattr(py, name) for name in SYSTEM_ATTRIBUTES}
    ref.update(Ly=Ly, Lyd=Lyd, Lg=Lg, Lgd=py.gust_rate_row)  # Lgd: the gust rate's row (docs/gust.md)
    if py.gust_convected:
        ref.update({name: getattr(py, name) for name in CONVECTED[:-1]}, Lg_G=py.gust_load_rows)
        ref["Lgd_G"] = py.gust_rate_rows
    return ref


@pytest.mark.parametrize("key, U", _cases())
def test_every_array_of_the_system_matches_the_library(key, U):
    py = _library(key, U)
    c = _native(key, U)
    skeel = np.abs(np.abs(np.linalg.inv(py.A_bar)) @ np.abs(py.A_bar)).sum(axis=1).max()
    tol = py.n * EPS * skeel
    errors = {}
    for name, ref in _reference(py).items():
        ref = np.asarray(ref, dtype=float)
        assert c[name].shape == ref.shape, name
        errors[name] = np.abs(c[name] - ref).max() / np.abs(ref).max()
    worst = max(errors, key=errors.get)
    assert errors[worst] <= tol, f"{worst}: {errors[worst]:.3g} > n eps cond_S = {tol:.3g}; all: {errors}"


@pytest.mark.parametrize("key, U", _cases())
def test_state_indices_geometry_and_delays_are_the_librarys(key, U):
    """Integers and single IEEE operations of the same inputs: equal exactly."""
    py = _library(key, U)
    c = _native(key, U)
    assert (c["n"], c["n_aero"], c["n_dof"], c["n_in"]) == (py.n, py.n_aero, py.n_dof, py.B_in.shape[1])
    for name in ("i_h", "i_alpha", "i_hdot", "i_alphadot", "i_beta", "i_betadot"):
        assert c[name] == (-1 if getattr(py, name) is None else getattr(py, name)), name
    assert c["hinge"] == py.hinge
    assert c["inv_inertia"] == pytest.approx(1.0 / (math.pi * py.section.mu * py.section.r_alpha**2), rel=EPS)
    if py.gust_convected:
        assert np.array_equal(c["x_colloc"], py.x_colloc)
        assert np.array_equal(c["delays"], py.gust_delays)


def test_reassembly_at_another_speed_equals_a_fresh_assembly():
    """Consistency check (the same code twice): the second U reuses the first system's memory."""
    lib = native_lib()
    b = basis(PAPER)
    s = CSystem()
    msg = ctypes.create_string_buffer(256)
    for U in (2.0, 5.5):
        cfg = c_config(U, SECTION2, None, FlapParams(), True)
        assert (
            lib.nat_system_assemble(
                ctypes.addressof(s), ctypes.addressof(b.c), ctypes.addressof(cfg), msg, 256
            )
            == 0
        )
        if U == 2.0:
            block = s.block_
    assert s.block_ == block
    again = system_arrays(s)
    lib.nat_system_free(ctypes.addressof(s))
    fresh = assemble(b, 5.5, SECTION2, None, FlapParams(), True)
    for name in ARRAYS + CONVECTED:
        assert np.array_equal(again[name], fresh[name]), name


def _flutter_cases():
    seen = {}
    for key, (lattice, section, rom, *_rest) in CONFIGS.items():
        seen.setdefault((lattice, section, rom), key)
    return [pytest.param(*k, id=v) for k, v in seen.items()]


@pytest.mark.parametrize("lattice, section, rom", _flutter_cases())
def test_flutter_speed_matches_the_library(lattice, section, rom):
    ref = library_flutter_speed(section=section, lattice=lattice, rom=rom)
    rc, msg, pt = flutter_speed(basis(lattice), section, rom)
    assert rc == NAT_OK, msg
    assert abs(pt.speed - ref.speed) <= 1e-9, (pt.speed, ref.speed)
    assert abs(pt.frequency - ref.frequency) <= 1e-9
    assert (pt.bracket_lo, pt.bracket_hi) == pytest.approx(ref.bracket, rel=EPS, abs=0)


@pytest.mark.parametrize(
    "section, options",
    [
        pytest.param(SectionParams(x_alpha=0.0), {}, id="no crossing (x_alpha = 0)"),
        pytest.param(None, {"U_min": 7.0}, id="unstable at U_min = 7"),
        pytest.param(None, {"U_max": 3.0}, id="no crossing below U = 3"),
    ],
)
def test_no_flutter_speed_gives_nan_and_the_librarys_reason(section, options):
    with pytest.raises(RuntimeError) as info:
        library_flutter_speed(section=section, **options)
    rc, msg, pt = flutter_speed(basis(PAPER), section, None, **options)
    assert rc == NAT_ENOFLUTTER
    assert msg == str(info.value)
    assert math.isnan(pt.speed) and math.isnan(pt.frequency)


@pytest.mark.parametrize("options", [{"U_min": 0.0}, {"U_max": 0.01}, {"U_min": math.nan}])
def test_invalid_flutter_options_get_the_librarys_messages(options):
    with pytest.raises(ValueError) as info:
        library_flutter_speed(**options)
    rc, msg, _ = flutter_speed(basis(PAPER), None, None, **options)
    assert (rc, msg) == (NAT_EINVAL, str(info.value))


#: (library call raising ValueError, the raw C configuration: lattice, U and field overrides)
BAD_CONFIGS = [
    ("U = 0", lambda: aeroelastic_system(0.0), dict(U=0.0)),
    ("U = 1001", lambda: aeroelastic_system(1001.0), dict(U=1001.0)),
    ("U = inf", lambda: aeroelastic_system(math.inf), dict(U=math.inf)),
    ("R = 21 splits a pair", lambda: aeroelastic_system(1.0, rom=RomParams(21)), dict(n_modes=21)),
    ("R = 201 > n_wake", lambda: aeroelastic_system(1.0, rom=RomParams(201)), dict(n_modes=201)),
    ("R = -1", lambda: RomParams(-1), dict(n_modes=-1)),  # 0 is the automatic R
    ("R = 4001", lambda: RomParams(4001), dict(n_modes=4001)),
    ("mu = 0", lambda: SectionParams(mu=0.0), dict(mu=0.0)),
    ("mu = nan", lambda: SectionParams(mu=math.nan), dict(mu=math.nan)),
    ("mu = -inf", lambda: SectionParams(mu=-math.inf), dict(mu=-math.inf)),
    ("zeta_h = 1.5", lambda: SectionParams(zeta_h=1.5), dict(zeta_h=1.5)),
    ("zeta_alpha = -0.1", lambda: SectionParams(zeta_alpha=-0.1), dict(zeta_alpha=-0.1)),
    ("a = 1", lambda: SectionParams(a=1.0), dict(a=1.0)),
    ("x_alpha = 0.6 > r_alpha", lambda: SectionParams(x_alpha=0.6), dict(x_alpha=0.6)),
    ("r_alpha = 0", lambda: SectionParams(r_alpha=0.0), dict(r_alpha=0.0)),
    ("omega_ratio = -1", lambda: SectionParams(omega_ratio=-1.0), dict(omega_ratio=-1.0)),
    ("flap hinge 1", lambda: FlapParams(hinge=1.0), dict(flap=(1.0, 20.0, 0.7))),
    (
        "flap hinge 0.99",
        lambda: aeroelastic_system(1.0, flap=FlapParams(hinge=0.99)),
        dict(flap=(0.99, 20.0, 0.7)),
    ),
    ("flap omega 0", lambda: FlapParams(omega=0.0), dict(flap=(0.6, 0.0, 0.7))),
    ("flap omega 2e4", lambda: FlapParams(omega=2e4), dict(flap=(0.6, 2e4, 0.7))),
    ("flap zeta 11", lambda: FlapParams(zeta=11.0), dict(flap=(0.6, 20.0, 11.0))),
    ("flap zeta critical", lambda: FlapParams(zeta=1.0 + 1e-7), dict(flap=(0.6, 20.0, 1.0 + 1e-7))),
]


@pytest.mark.parametrize("library_call, fields", [pytest.param(f, d, id=i) for i, f, d in BAD_CONFIGS])
def test_invalid_configurations_get_the_librarys_messages(library_call, fields):
    with pytest.raises(ValueError) as info:
        library_call()
    fields = dict(fields)
    cfg = c_config(fields.pop("U", 1.0))
    cfg.rom.n_modes = fields.pop("n_modes", 20)
    if "flap" in fields:
        cfg.flap.enabled, (cfg.flap.hinge, cfg.flap.omega, cfg.flap.zeta) = 1, fields.pop("flap")
    for name, value in fields.items():
        setattr(cfg.section, name, value)
    msg = ctypes.create_string_buffer(1024)
    b = basis(PAPER)
    rc = native_lib().nat_config_check(ctypes.addressof(b.c), ctypes.addressof(cfg), msg, 1024)
    assert (rc, msg.value.decode()) == (NAT_EINVAL, str(info.value))
    s = CSystem()
    rc = native_lib().nat_system_assemble(
        ctypes.addressof(s), ctypes.addressof(b.c), ctypes.addressof(cfg), msg, 1024
    )
    assert rc == NAT_EINVAL and s.n == 0 and s.block_ is None


@pytest.mark.parametrize(
    "n_chord, hinge", [(40, 0.6), (40, 0.63), (40, -0.95), (8, 0.125), (8, 0.375), (20, 0.5)]
)
def test_hinge_moves_to_the_librarys_panel_edge(n_chord, hinge):
    """flap_geometry's rounding, ties to even (0.125 and 0.375 on M = 8 are exact ties)."""
    g = library_flap_geometry(LatticeParams(n_chord=n_chord, n_wake=2 * n_chord), hinge)
    assert flap_geometry(n_chord, hinge) == (g.hinge, g.first_panel)


# ---- the basis file ------------------------------------------------------------------------------


def test_basis_file_round_trip_is_exact():
    arrays = native_basis_arrays(SMALL)
    with NativeBasis(basis_bytes(SMALL)) as b:
        assert (b.c.n_chord, b.c.n_wake, b.c.relaxation, b.c.shedding) == (20, 100, SMALL.relaxation, 0)
        for name, a in arrays.items():
            assert np.array_equal(b.array(name), a), name


def test_basis_file_loads_from_a_path(tmp_path):
    path = write_native_basis(tmp_path / "lattice.afb", HALL)
    with NativeBasis.load(path) as b:
        assert (b.c.n_chord, b.c.n_wake, b.c.shedding) == (10, 60, 1)
        assert np.array_equal(b.array("Bq"), native_basis_arrays(HALL)["Bq"])
    with pytest.raises(NativeError, match="cannot open") as info:
        NativeBasis.load(tmp_path / "missing.afb")
    assert info.value.code == NAT_EBASIS
    huge = tmp_path / "huge.afb"
    with huge.open("wb") as f:  # sparse: nothing is written
        f.truncate(200_000_000)
    with pytest.raises(NativeError, match="more than the largest lattice's basis"):
        NativeBasis.load(huge)


def test_crc32_is_zlibs():
    data = np.random.default_rng(3).bytes(10_000)
    assert native_lib().nat_crc32(data, len(data)) == zlib.crc32(data)
    assert native_lib().nat_crc32(b"", 0) == 0


def _resealed(body: bytes) -> bytes:
    """A forged file: the content changed and the CRC recomputed over it."""
    return body + struct.pack("<I", zlib.crc32(body))


def _damaged_files() -> list:
    good = basis_bytes(HALL)
    body = bytearray(good[:-4])
    nw, m = HALL.n_wake, HALL.n_chord
    off_flags = HEADER_SIZE + 8 * (2 * m * m + 2 * nw * m + 2 * nw)
    off_lam_off = HEADER_SIZE + 8 * (2 * m * m + 2 * nw * m + nw)

    def forged(offset: int, data: bytes) -> bytes:
        b = bytearray(body)
        b[offset : offset + len(data)] = data
        return _resealed(bytes(b))

    flip = bytearray(good)
    flip[HEADER_SIZE + 1000] ^= 0x10
    first_pair = int(np.flatnonzero(native_basis_arrays(HALL)["second_of_pair"])[0])
    return [
        pytest.param(b"", "too short", id="empty"),
        pytest.param(b"X" + good[1:], "bad magic", id="bad magic"),
        pytest.param(forged(8, struct.pack("<I", 2)), "format version 2", id="version 2"),
        pytest.param(good[:-1], "truncated or padded", id="truncated by one byte"),
        pytest.param(good + b"\0", "truncated or padded", id="one byte appended"),
        pytest.param(bytes(flip), "checksum mismatch", id="one bit flipped"),
        pytest.param(forged(16, struct.pack("<I", 1000)), "outside the library's ranges", id="n_chord 1000"),
        pytest.param(forged(20, struct.pack("<I", 61)), "payload size does not match", id="n_wake changed"),
        pytest.param(forged(24, struct.pack("<d", 1.0)), "relaxation = 1", id="relaxation 1"),
        pytest.param(forged(32, struct.pack("<I", 7)), "shedding code 7", id="shedding code 7"),
        pytest.param(forged(HEADER_SIZE + 80, struct.pack("<d", math.nan)), "non-finite", id="NaN in P"),
        pytest.param(forged(off_flags, b"\x02"), "inconsistent pair flag at mode 0", id="pair flag 2"),
        pytest.param(
            forged(off_flags + first_pair + 1, b"\x01"), "inconsistent pair flag", id="two seconds in a row"
        ),
        pytest.param(
            forged(off_lam_off + 8 * (first_pair - 1), struct.pack("<d", 0.0)),
            "does not match the pair flags",
            id="Lam without its pair",
        ),
    ]


@pytest.mark.parametrize("data, reason", _damaged_files())
def test_damaged_or_forged_basis_file_is_refused_with_its_reason(data, reason):
    with pytest.raises(NativeError, match=reason) as info:
        NativeBasis(data)
    assert info.value.code == NAT_EBASIS
    assert info.value.args[0].startswith("lattice basis: ")
