"""The gust-rate load rows (airfoil_rom.aeroelastic): derivation checks and the ROM's gust transfer.

The loads of the physical state are [l, m, m_h] = y Ly + y' Lyd + g Lg + g' Lgd (+ the per-point
g_vec Lg_G + g_vec' Lgd_G of the convected gust), with y' = y_hat' + T_g g' + T_G g_vec'. In the
frequency domain (g' = i omega g) these time-domain rows must reproduce the ROM's gust transfer
functions of ``lift_response.load_transfer``, which is computed independently of the rows: from
the aerodynamic model alone (q solved per frequency, Gamma_w, Gamma_a, Eq. 37), not from A_bar,
T_g or the load rows. Without the static correction they agree to rounding; with it they differ by
exactly the term the time-domain model drops (the static correction's g'' in Gamma_a', as u''' for
the motion), written here from Ga_gd. The held section (mu = 1e12) removes the structure's response
(O(1/mu)).

The references (Theodorsen's C(k), Sears' S_LE) are the exact functions written in
tests/test_gust_loads_references.py.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_gust_loads_references import sears_le, theodorsen_C

import airfoil_rom as ar
from airfoil_rom.lift_response import load_transfer

#: |rows / load_transfer - 1| measured <= 1.1e-9 (rounding of the solves, O(1/mu) = 1e-12): bound
TO_ROUNDING = 1e-8


def _lattice_20():
    """A lattice off the paper's: M = 20, 100 wake elements (10 semichords), w = 0.996^2 (per element)."""
    return ar.LatticeParams.from_wake_length(20, 10.0, 0.996**2)


def held_system(U=1.0, a=-0.5, static=True, lattice=None, n_modes=20, mu=1e12):
    """A held section (mu large, linear spring) with the per-point gust matrices."""
    return ar.aeroelastic_system(
        U,
        section=ar.SectionParams(mu=mu, a=a),
        stiffness=ar.PitchStiffness.linear(),
        lattice=lattice,
        rom=ar.RomParams(n_modes, static),
        gust_convected=True,
    )


def rows_transfer(s, k: float, convected: bool) -> np.ndarray:
    """(c_l, c_m, c_h) per unit gust from the time-domain rows with g' = i omega g: physical state
    y = (i omega - A_lin)^-1 (B_g + i omega T_g) g (per point: B_G, T_G on g_vec = e^{-i omega d})."""
    U = s.U
    w = k * U  # k = omega b / U_inf, omega in units of omega_alpha: w = k U
    Ly, Lyd, Lg = s.load_rows
    if convected:
        gv = np.exp(-1j * w * s.gust_delays)
        y = np.linalg.solve(1j * w * np.eye(s.n) - s.A_lin, (s.B_G + 1j * w * s.T_G) @ gv)
        L = y @ Ly + 1j * w * (y @ Lyd) + gv @ s.gust_load_rows + 1j * w * gv @ s.gust_rate_rows
    else:
        y = np.linalg.solve(1j * w * np.eye(s.n) - s.A_lin, s.B_g + 1j * w * s.T_g)
        L = y @ Ly + 1j * w * (y @ Lyd) + Lg + 1j * w * s.gust_rate_row
    return L / np.array([U**2, 2 * U**2, 2 * U**2])


def _dropped_term(s, k: float, convected: bool) -> np.ndarray:
    """The static correction's Gamma_a' term -dx P Kw KsCc W'' that the time-domain model drops:
    (i omega)^2 FG2^T Ga_gd per unit g (per point: Ga_Gd g_vec), as (c_l, c_m, c_h)."""
    U, w = s.U, k * s.U
    FG2 = np.column_stack([s.F2, s.G2, s.H2])
    Ga = s.Ga_Gd @ np.exp(-1j * w * s.gust_delays) if convected else s.Ga_gd
    return (1j * w) ** 2 * (FG2.T @ Ga) / np.array([U**2, 2 * U**2, 2 * U**2])


CASES = [
    pytest.param(1.0, -0.5, None, 20, id="paper-lattice-U1"),
    pytest.param(2.5, -0.5, None, 20, id="paper-lattice-U2.5"),
    pytest.param(1.7, -0.2, "M20", 11, id="M20-lattice-a-0.2"),
]


@pytest.mark.parametrize(("U", "a", "lattice", "n_modes"), CASES)
@pytest.mark.parametrize("convected", [False, True], ids=["uniform", "convected"])
def test_time_domain_rows_reproduce_the_rom_gust_transfer_without_static_correction(
    U, a, lattice, n_modes, convected
):
    lat = _lattice_20() if lattice == "M20" else None
    s = held_system(U, a, static=False, lattice=lat, n_modes=n_modes)
    rom = ar.RomParams(n_modes, False)
    for k in (0.1, 0.5, 1.0):
        H = rows_transfer(s, k, convected)
        ref = load_transfer(k, "sears" if convected else "gust", a, "rom", lattice=lat, rom=rom)
        R = np.array([ref["cl"], ref["cm"], ref["ch"]])
        assert np.abs(H / R - 1).max() < TO_ROUNDING, (k, H, R)


@pytest.mark.parametrize(("U", "a", "lattice", "n_modes"), CASES)
@pytest.mark.parametrize("convected", [False, True], ids=["uniform", "convected"])
def test_with_static_correction_the_rows_drop_only_the_second_derivative_term(
    U, a, lattice, n_modes, convected
):
    lat = _lattice_20() if lattice == "M20" else None
    s = held_system(U, a, static=True, lattice=lat, n_modes=n_modes)
    rom = ar.RomParams(n_modes, True)
    for k in (0.1, 0.5, 1.0):
        H = rows_transfer(s, k, convected)
        ref = load_transfer(k, "sears" if convected else "gust", a, "rom", lattice=lat, rom=rom)
        R = np.array([ref["cl"], ref["cm"], ref["ch"]])
        drop = _dropped_term(s, k, convected)
        assert np.abs((H + drop) / R - 1).max() < TO_ROUNDING, k
        # and the dropped term is not negligible: measured 0.6-3.7 % of c_l at k = 0.5-1
        if k == 1.0:
            assert abs(drop[0] / R[0]) > 0.01


def test_per_point_rate_rows_sum_to_the_uniform_rate_row():
    """The uniform gust is g_vec = g 1_M: Ga_Gd 1 = Ga_gd and Lgd_G 1 = Lgd, to rounding."""
    s = held_system(2.0, static=True, mu=100.0)
    assert np.abs(s.Ga_Gd.sum(axis=1) - s.Ga_gd).max() <= 1e-13 * np.abs(s.Ga_gd).max()
    Lgd = s.gust_rate_row
    assert np.abs(s.gust_rate_rows.sum(axis=0) - Lgd).max() <= 1e-13 * np.abs(Lgd).max()
    off = held_system(2.0, static=False, mu=100.0)
    assert np.all(off.Ga_gd == 0.0) and np.all(off.Ga_Gd == 0.0)
    assert np.all(s.Ga_gd != 0.0)


def test_derivative_and_loads_take_the_gust_rate():
    """derivative(..., gust_rate) adds T_g g' (y' = y_hat' + T_g g'), derivative_points adds T_G g_vec',
    loads adds g' Lgd and g_vec' Lgd_G: the same arrays, added (bit for bit where the sums are the
    same operations)."""
    s = held_system(2.0, mu=100.0)
    rng = np.random.default_rng(3)
    y = rng.normal(size=s.n)
    gv, gvr = rng.normal(size=40), rng.normal(size=40)
    held = s.derivative(y, gust=0.3)
    assert np.array_equal(s.derivative(y, gust=0.3, gust_rate=0.7), held + s.T_g * 0.7)
    assert np.array_equal(s.derivative(y, gust=0.3, gust_rate=0.0), held)
    pts = s.derivative_points(y, gv)
    assert np.array_equal(s.derivative_points(y, gv, gvr), pts + s.T_G @ gvr)
    base = s.loads(y, held, 0.3)
    with_rate = s.loads(y, held, 0.3, 0.7)
    assert np.allclose(with_rate["l"] - base["l"], 0.7 * s.gust_rate_row[0], rtol=1e-12, atol=0)
    both = s.loads(y, held, 0.3, 0.7, gust_points=gv, gust_points_rate=gvr)
    expect = 0.7 * s.gust_rate_row + gv @ s.gust_load_rows + gvr @ s.gust_rate_rows
    for j, key in enumerate(("l", "m", "mh")):
        assert both[key] - base[key] == pytest.approx(expect[j], rel=1e-12, abs=1e-12 * np.abs(expect).max())
    # per sample (arrays): the rows broadcast over leading axes
    Y = np.stack([y, 2 * y])
    many = s.loads(Y, np.stack([held, 2 * held]), [0.3, 0.6], [0.7, 1.4])
    assert many["l"].shape == (2,) and many["l"][1] == pytest.approx(2 * with_rate["l"], rel=1e-12)


def test_per_point_loads_need_a_convected_system():
    s = ar.aeroelastic_system(2.0)
    with pytest.raises(ValueError, match="gust_convected=True"):
        s.loads(np.zeros(s.n), np.zeros(s.n), gust_points=np.zeros(40))
    with pytest.raises(ValueError, match="gust_convected=True"):
        _ = s.gust_rate_rows
    assert s.gust_rate_row.shape == (3,)


# --------------------------------------------------------------------------- against theory
#: the ROM's gust transfer at the defaults (R = 20, static correction on) from the time-domain rows,
#: against the exact functions: (k, amplitude error, phase error deg), measured, signed
ROM_UNIFORM = ((0.1, -0.0170, -1.04), (0.5, -0.0211, -2.16), (1.0, -0.0318, -3.39))
ROM_SEARS = ((0.1, -0.0170, -1.04), (0.5, -0.0236, -2.41), (1.0, -0.0648, -4.56))


@pytest.mark.parametrize("convected", [False, True], ids=["uniform", "convected"])
def test_rom_gust_lift_against_theodorsen_and_sears_at_the_defaults(convected):
    """The frequency response the FMU's samples can at best reach (the ROM's own error), from the
    time-domain rows: within 0.3 % / 0.2 deg of the measured values above (a pin of the ROM at the
    defaults, the table of docs/gust.md); within 3 % at k <= 0.5 (issue 19's Sears target)."""
    s = held_system(1.0, static=True)
    for k, amp, ph in ROM_SEARS if convected else ROM_UNIFORM:
        ref = 2 * np.pi * (sears_le(k) if convected else theodorsen_C(k) + 0.5j * k)
        e = ar.lift_errors(rows_transfer(s, k, convected)[0], ref)
        print(f"k={k}: {100 * e['amplitude_error']:+.2f} % {e['phase_error_deg']:+.2f} deg")
        assert abs(e["amplitude_error"] - amp) < 3e-3 and abs(e["phase_error_deg"] - ph) < 0.2
        assert k == 1.0 or (abs(e["amplitude_error"]) < 0.03 and abs(e["phase_error_deg"]) < 3)


#: issue 19's FMU table (lift / (2 pi w) and phase, sine sampled mid-step, dt = 0.05, held section
#: mu = 1e6, U = 1): (k, FMU amplitude, FMU phase deg, exact amplitude, exact phase deg)
ISSUE_SEARS = (
    (0.1, 0.831, -20.1, 0.837, -17.0),
    (0.5, 0.577, -51.5, 0.527, -33.4),
    (1.0, 0.481, -83.9, 0.390, -38.4),
)


def test_without_the_rate_terms_the_rows_give_the_issue_s_fmu_table():
    """The defect of issue 19 is the missing load of the gust's rate: the transfer of the held-input
    loads, loads(y, y'_held, g) with y'_held = y' - T_G g_vec' and no Lgd_G, i.e. H - i omega
    (Lyd^T T_G + Lgd_G) e^{-i omega d}, is the issue's FMU measurement (within its 3 digits and the
    fit of a sampled run: 0.5 %, 0.3 deg; measured -0.70 %, +9.55 %, +23.5 % and -3.22, -18.17,
    -45.65 deg against the issue's -0.72 %, +9.49 %, +23.3 % and -3.1, -18.1, -45.5) - and does not
    depend on the step, as the issue found."""
    s = held_system(1.0, static=True, mu=1e6)
    Ly, Lyd, _ = s.load_rows
    rate_rows = (Lyd.T @ s.T_G + s.gust_rate_rows.T)[0]
    for k, a_fmu, p_fmu, a_ex, p_ex in ISSUE_SEARS:
        gv = np.exp(-1j * k * s.gust_delays)
        held = rows_transfer(s, k, True)[0] - 1j * k * rate_rows @ gv
        e = ar.lift_errors(held, 2 * np.pi * sears_le(k))
        assert abs(e["amplitude_error"] - (a_fmu / a_ex - 1)) < 5e-3, (k, e)
        assert abs(e["phase_error_deg"] - (p_fmu - p_ex)) < 0.3, (k, e)
        # the issue's exact column is S_LE to its 3 digits (0.5265 is printed 0.527): 1e-3, 0.1 deg
        assert abs(np.angle(sears_le(k), deg=True) - p_ex) < 0.1 and abs(abs(sears_le(k)) - a_ex) < 1e-3


def test_quarter_chord_moment_of_the_gusts():
    """About the quarter chord (a = -0.5): the uniform gust's moment is the apparent-mass lift's,
    c_m = -(pi/4) i k (acting at mid-chord), the convected gust's is zero (Sears: its lift acts at the
    quarter chord at every k). ROM, measured: uniform 13.5 % and 15.6 % low at k = 0.5, 1 (the
    continuous models' moment error about the quarter chord, the same as for plunge,
    tests/test_moment_theodorsen.py: unreduced 13 %, 14.5 %; discrete lattice 3.6 %, 5.1 %), bound
    1.2 x; convected |c_m / c_l| 0.016 and 0.049 (against 0.103 and 0.19 for the uniform gust),
    bound 1.5 x."""
    s = held_system(1.0, static=True)
    for k, conv_bound, unif_bound in ((0.5, 0.024, 0.162), (1.0, 0.074, 0.187)):
        cl, cm, _ = rows_transfer(s, k, convected=True)
        assert abs(cm / cl) < conv_bound, (k, abs(cm / cl))
        cm_u = rows_transfer(s, k, convected=False)[1]
        assert abs(cm_u / (-0.25j * np.pi * k) - 1) < unif_bound, (k, cm_u)


def test_static_correction_acts_on_the_convected_gust():
    """Issue 19: the convected gust's lift was the same with the static correction on and off. With
    the rate rows it changes the lift as it does the motion's, through Ga_Gd g_vec': the transfer at
    k = 1 differs by 0.85 % (0.56 % in amplitude, 0.35 deg), measured; the frequency-domain ROM's
    Sears error changes by 1.8 % with it."""
    on, off = held_system(1.0, static=True), held_system(1.0, static=False)
    H_on, H_off = rows_transfer(on, 1.0, True)[0], rows_transfer(off, 1.0, True)[0]
    assert 0.003 < abs(H_on / H_off - 1) < 0.02


def test_held_rate_load_rows_are_the_rates_terms_of_the_held_derivative():
    """loads(y, y') with the physical y' = y'_held + T g' equals loads(y, y'_held) + g' r_g
    + g_vec' r_G (to rounding): the rows an integrator of y_hat (the kernel) adds for the slopes."""
    s = held_system(2.0, mu=100.0)
    rng = np.random.default_rng(5)
    y, gv, gvr = rng.normal(size=s.n), rng.normal(size=40), rng.normal(size=40)
    held = s.derivative_points(y, gv, gust=0.3)
    phys = s.derivative_points(y, gv, gvr, gust=0.3, gust_rate=0.7)
    full = s.loads(y, phys, 0.3, 0.7, gv, gvr)
    base = s.loads(y, held, 0.3, 0.0, gv)
    r_g, r_G = s.held_rate_load_rows
    expect = 0.7 * r_g + gvr @ r_G
    for j, key in enumerate(("l", "m", "mh")):
        assert full[key] - base[key] == pytest.approx(expect[j], rel=1e-10, abs=1e-12 * abs(full[key]))
    assert ar.aeroelastic_system(2.0).held_rate_load_rows[1] is None


# --------------------------------------------------------------------------- the linear export
@pytest.mark.parametrize("convected", [False, True], ids=["uniform", "convected"])
def test_linear_export_with_the_gust_rate_input_is_the_rows_transfer(convected):
    """``linear_state_space(..., gust_rate=True)``: with the input gust_rate = i omega g the export's
    (c_l, c_m, c_h) per unit gust is the rows' transfer (the same model; uniform: to 1e-9), the
    convected one within its Pade delays' error (measured 1.8e-2 at k = 1, the trailing edge's
    0.034 rad, tests/test_convected_gust_time.py; bound 2.8e-2); without the input the export is
    unchanged (the default)."""
    from airfoil_rom.statespace import linear_state_space

    U, sec = 1.0, ar.SectionParams(mu=1e12)
    ss = linear_state_space(U, section=sec, gust_convected=convected, gust_rate=True)
    base = linear_state_space(U, section=sec, gust_convected=convected)
    assert ss.input_names == base.input_names + ("gust_rate",) and np.array_equal(ss.A, base.A)
    assert np.all(ss.B[:, -1] == 0.0)
    s = held_system(U, static=True, mu=1e12)
    rows = [ss.output_names.index(k) for k in ("lift", "moment", "hinge_moment")]
    ig, ir = ss.input_names.index("gust"), ss.input_names.index("gust_rate")
    cases = ((0.1, 1e-6), (1.0, 2.8e-2)) if convected else ((0.1, 1e-9), (0.5, 1e-9), (1.0, 1e-9))
    for k, bound in cases:
        w = k * U
        x = np.linalg.solve(1j * w * np.eye(ss.A.shape[0]) - ss.A, ss.B[:, ig])
        H = (ss.C @ x + ss.D[:, ig] + 1j * w * ss.D[:, ir])[rows]
        ref = rows_transfer(s, k, convected)
        assert abs(H[0] / ref[0] - 1) < bound, (k, abs(H[0] / ref[0] - 1))
