"""Property-based tests over the valid parameter space (hypothesis, derandomized), and the
low-speed and freeplay-boundary cases they found. Listed in ``docs/reliability.md``.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from robustness_helpers import (
    SMALL,
    assert_fresh_instance_works,
    needs_fmu,
    status_of,
)

import airfoil_rom as ar

fmpy = pytest.importorskip("fmpy")
from fmu_instance import FMI_OK, OUTPUTS, Instance  # noqa: E402

#: flutter_speed's scan starts here (its default U_min); passed explicitly below
U_SCAN = 0.5

PROPERTY = settings(
    deadline=None,
    derandomize=True,  # reproducible examples: the same cases in CI and on a desk
    database=None,
    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow],
)


def _small_modes() -> list[int]:
    return ar.lattice_basis(SMALL).valid_mode_counts(24)


@st.composite
def sections(draw) -> ar.SectionParams:
    r_alpha = draw(st.floats(0.2, 1.0))
    return ar.SectionParams(
        mu=draw(st.floats(5.0, 500.0)),
        a=draw(st.floats(-0.9, 0.9)),
        x_alpha=draw(st.floats(-0.95, 0.95)) * r_alpha,
        r_alpha=r_alpha,
        omega_ratio=draw(st.floats(0.05, 1.5)),
    )


stiffnesses = st.builds(ar.PitchStiffness, alpha_s=st.floats(0.0, 0.05), eta_k=st.floats(0.0, 100.0))
small_roms = st.builds(
    ar.RomParams,
    n_modes=st.deferred(lambda: st.sampled_from(_small_modes())),
    static_correction=st.booleans(),
)


def flutter_or_reject(section, lattice, rom) -> float:
    try:
        return ar.flutter_speed(section=section, lattice=lattice, rom=rom, U_min=U_SCAN).speed
    except RuntimeError:  # no crossing in [U_SCAN, 20], or unstable already at U_SCAN
        assume(False)


@settings(PROPERTY, max_examples=300)
@given(section=sections(), stiffness=stiffnesses, rom=small_roms, U=st.floats(0.05, 50.0))
def test_property_rom_builds(section, stiffness, rom, U):
    system = ar.aeroelastic_system(U, section=section, stiffness=stiffness, lattice=SMALL, rom=rom)
    assert system.n == rom.n_modes + 4
    for name in ("A_bar", "B_bar", "A0", "e", "B_in", "B_g"):
        assert np.all(np.isfinite(getattr(system, name))), name
    assert np.all(np.isfinite(system.eigenvalues()))


@pytest.mark.slow  # a minute or more on 2 cores: make test-slow, .ci/run
@settings(PROPERTY, max_examples=400)
@given(section=sections(), rom=small_roms, frac=st.floats(0.0, 0.999))
def test_property_stable_below_the_computed_flutter_speed(section, rom, frac):
    """For U in [U_SCAN, U_L) every eigenvalue has Re < 0; just above U_L one has Re > 0."""
    UL = flutter_or_reject(section, SMALL, rom)
    U = U_SCAN + frac * (UL - U_SCAN)
    lam = ar.aeroelastic_system(U, section=section, lattice=SMALL, rom=rom).eigenvalues()
    assert lam.real.max() < 0, (U, UL, lam.real.max())
    above = ar.aeroelastic_system(UL * (1 + 1e-4), section=section, lattice=SMALL, rom=rom).eigenvalues()
    assert above.real.max() > 0


@pytest.mark.slow  # seconds to a minute on 2 cores: make test-slow, .ci/run
@settings(PROPERTY, max_examples=250)
@given(
    section=sections(),
    stiffness=stiffnesses,
    rom=small_roms,
    frac=st.floats(0.05, 0.95),
    alpha0=st.floats(-0.1, 0.1),
)
def test_property_short_nonlinear_run_is_finite(section, stiffness, rom, frac, alpha0):
    assume(stiffness.alpha_s == 0 or abs(alpha0) != stiffness.alpha_s)  # see BOUNDARY_STARTS
    UL = flutter_or_reject(section, SMALL, rom)
    system = ar.aeroelastic_system(frac * UL, section=section, stiffness=stiffness, lattice=SMALL, rom=rom)
    res = ar.simulate(system, system.initial_state(alpha0=alpha0), t_end=20.0, dt_out=0.5)
    assert np.all(np.isfinite(res.y)) and np.all(np.isfinite(res.loads()["cl"]))
    assert np.abs(res.alpha).max() < ar.ALPHA_LIMIT


@pytest.mark.slow  # a minute or more on 2 cores: make test-slow, .ci/run
@needs_fmu
@settings(PROPERTY, max_examples=120)
@given(section=sections(), stiffness=stiffnesses, frac=st.floats(0.05, 0.95), alpha0=st.floats(-0.1, 0.1))
def test_property_fmu_initialises_and_runs_over_the_valid_space(
    fmu_dir, md, section, stiffness, frac, alpha0
):
    """Random valid sections and springs on the default lattice, below U_L, through FMI."""
    assume(stiffness.alpha_s == 0 or abs(alpha0) != stiffness.alpha_s)  # see BOUNDARY_STARTS
    UL = flutter_or_reject(section, None, None)
    values = {
        "mu": section.mu,
        "a": section.a,
        "x_alpha": section.x_alpha,
        "r_alpha": section.r_alpha,
        "omega_ratio": section.omega_ratio,
        "alpha_s": stiffness.alpha_s,
        "eta_k": stiffness.eta_k,
        "U": frac * UL,
        "alpha0": alpha0,
    }
    inst = Instance(fmu_dir, md, name="prop", start_values=values)
    try:
        out = inst.run(0.2, 50)
    finally:
        inst.close()
    assert inst.errors() == "", (values, inst.errors())
    assert np.all(np.isfinite(out))


#: a section whose default-lattice ROM (R = 4) is unstable at U ~ 0.01-0.25, below flutter_speed's
#: scan start U_min = 0.5; flutter_speed reports U_L ~ 1.784 (the full, unreduced model of this
#: section is unstable at U = 0.01 as well)
LOW_SPEED_CASE = ar.SectionParams(mu=38.0, a=0.5, x_alpha=0.0, r_alpha=0.5, omega_ratio=0.67)


def test_stable_everywhere_below_the_reported_flutter_speed():
    rom = ar.RomParams(n_modes=4)
    # unstable at U = 0.1-0.2 and stable again by 0.5: flutter_speed (scanning from U_min = 0.05)
    # reports the low-speed instability instead of a later crossing
    with pytest.raises(RuntimeError, match="already unstable at U_min = 0.05"):
        ar.flutter_speed(section=LOW_SPEED_CASE, rom=rom)
    UL = ar.flutter_speed().speed
    worst = max(ar.aeroelastic_system(U).eigenvalues().real.max() for U in np.linspace(0.05, 0.99 * UL, 60))
    assert worst < 0


#: (mu, a, x_alpha, r_alpha, omega_ratio, alpha_s, eta_k, U) on the SMALL lattice with R = 10, found
#: by random search: started at rest exactly on the freeplay boundary (alpha0 = +-alpha_s), the
#: integrator flips between the two regions ~1e-15 tau apart (rounding of the eigen-coordinates puts
#: alpha on alternate sides of alpha_s) and gives up, or divides by zero in the Hermite root finder
#: (now airfoil_rom.hermite.hermite_root). About 0.5 % of random valid cases started on the boundary
#: failed this way.
BOUNDARY_STARTS = [
    (402.00810610865545, 0.6798444599691603, 0.03903983950685142, 0.9306838892248364,
     1.3776713808960621, 0.002332611897694359, 0.0, 0.5505389333903672),
    (304.6196758719644, 0.8831414743985967, 0.34776594038398934, 0.42927593637232314,
     0.1114072521325, 0.0260592034412611, 3.0, 2.2559876539040147),
    (137.31885611459694, -0.812776743222119, 0.10578438475498655, 0.6807644040709135,
     1.1156469798071664, 0.005446096918787991, 0.0, 1.5606105974668625),
    (368.6646988724603, 0.8870359756443963, -0.29603445946457807, 0.3907046562356876,
     0.5122726748912096, 0.04347100721442841, 3.0, 2.6800842316790816),
    (345.66541230381125, -0.24001386544350334, 0.08731991940714161, 0.24283301952225234,
     1.2322169478110996, 0.02863340869022777, 0.0, 1.3590312840365122),
    (6.410292289450828, -0.4565215095631049, -0.4252926468373064, 0.6723547046906875,
     0.27688126008810987, 0.006635410025362665, 0.0, 1.759805224309275),
    (356.4647565649667, 0.06625370384280405, -0.5953428726700164, 0.7360870722911221,
     0.9858423332598298, 0.042351687877246996, 0.0, 0.556907580535076),
    (268.3619944940078, -0.1352349472817701, -0.19736688157968846, 0.8596915613771261,
     0.8089946837147808, 0.011683088211899124, 0.0, 0.5430723596697911),
    (336.1362884271132, -0.08998056433325163, -0.16795043029883355, 0.9313586167203234,
     1.2266665785487922, 0.03861827165205131, 3.0, 0.6545150350780535),
]  # fmt: skip
BOUNDARY_NAMES = ("mu", "a", "x_alpha", "r_alpha", "omega_ratio", "alpha_s", "eta_k", "U")
SMALL_FMU = {"n_chord": 10, "n_wake": 50, "relaxation": 0.99, "n_modes": 10}


def test_start_on_the_freeplay_boundary_integrates():
    rom = ar.RomParams(n_modes=10)
    for c in BOUNDARY_STARTS:
        section, stiffness = ar.SectionParams(*c[:5]), ar.PitchStiffness(*c[5:7])
        system = ar.aeroelastic_system(c[7], section=section, stiffness=stiffness, lattice=SMALL, rom=rom)
        a, b = (ar.simulate(system, system.initial_state(alpha0=a0), 1.0, 0.2) for a0 in (c[5], -c[5]))
        assert a.n_events == b.n_events and np.array_equal(a.y, -b.y)  # mirrored exactly


@needs_fmu
@pytest.mark.parametrize("k", [0, 1, 6], ids=["chatter-a", "chatter-b", "zero-division"])
def test_start_on_the_freeplay_boundary_runs_in_the_fmu(k, fmu_dir, md, reference_run):
    """A start exactly on alpha = alpha_s runs in the FMU as in the library
    (test_start_on_the_freeplay_boundary_integrates): fmi2OK, the states equal ``simulate`` of the
    same case on the same output grid (bit identical, as test_fmu.py finds for any constant step)."""
    values = dict(zip(BOUNDARY_NAMES, BOUNDARY_STARTS[k], strict=True), **SMALL_FMU)
    values["alpha0"] = values["alpha_s"]
    inst = Instance(fmu_dir, md, name="boundary", start_values=values)
    status = status_of(lambda: inst.run(0.2, 5))
    out = inst.get(*OUTPUTS)
    assert status == FMI_OK, inst.errors()
    assert np.all(np.isfinite(out))
    inst.close()
    c = BOUNDARY_STARTS[k]
    system = ar.aeroelastic_system(
        c[7],
        section=ar.SectionParams(*c[:5]),
        stiffness=ar.PitchStiffness(*c[5:7]),
        lattice=SMALL,
        rom=ar.RomParams(n_modes=10),
    )
    res = ar.simulate(system, system.initial_state(alpha0=c[5]), 1.0, 0.2)
    assert np.array_equal(out[:4], res.y[-1, system.i_h :])
    assert_fresh_instance_works(fmu_dir, md, reference_run)
