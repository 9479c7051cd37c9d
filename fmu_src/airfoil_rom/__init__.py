"""airfoil_rom: the reduced-order vortex-lattice aeroelastic model of Zhao & Hu (2004).

A typical section in plunge and pitch with a combined freeplay + cubic pitch
spring, coupled to a 2-D unsteady vortex lattice cast in continuous time and
reduced to R aerodynamic eigenmodes with a static correction.

Reference: Y.H. Zhao, H.Y. Hu, Aeroelastic analysis of a non-linear airfoil
based on unsteady vortex lattice model, J. Sound Vib. 276 (2004) 491-510.

Quick start::

    import numpy as np, airfoil_rom as ar
    UL = ar.flutter_speed().speed                   # ~6.286 (paper: 6.29)
    system = ar.aeroelastic_system(0.3 * UL)        # paper section, R = 20
    y0 = system.initial_state(alpha0=np.radians(3))
    res = ar.simulate(system, y0, t_end=1000.0)
    ar.response_summary(res.t, res.h, res.alpha, res.hdot, res.alphadot)
"""

from __future__ import annotations

from .aeroelastic import AeroelasticSystem, aeroelastic_system
from .branch_switching import switch_branch
from .classical_flutter import flutter_summary
from .continuation import Branch, SystemFamily, band_onset_ratio, continue_branch
from .coupling import downwash_matrices, load_vectors
from .dynamics import MotionClass, classify_motion, largest_lyapunov, periodicity, poincare_section
from .flutter import FlutterPoint, RootLocus, flutter_speed, root_locus
from .flutter_equation import NoFlutterCrossing
from .integrator import (
    ALPHA_LIMIT,
    DEFAULT_STEP,
    H_LIMIT,
    DivergenceError,
    IntegratorState,
    PiecewiseIntegrator,
)
from .lattice_basis import (
    LatticeBasis,
    continuous_eigenvalues,
    export_basis,
    lattice_basis,
)
from .lift_response import flap_transfer, lift_errors, lift_transfer, load_transfer
from .parameters import FlapParams, LatticeParams, ModelParams, PitchStiffness, RomParams, SectionParams
from .periodic_orbits import PeriodicOrbit, PiecewiseFlow, ShootingError, find_periodic_orbit
from .pk_method import pk_flutter
from .reduction import AeroModel, full_aero_model, reduced_aero_model, static_correction
from .response import dominant_frequency, local_extrema, response_summary
from .simulation import SimulationResult, simulate, simulate_chunks, simulate_solve_ivp
from .structure import (
    cubic_moment,
    freeplay_moment,
    linear_stiffness_matrix,
    mass_matrix,
    pitch_moment,
)
from .sweeps import sweep
from .vg_method import vg_flutter

__version__ = "0.1.0"


__all__ = [
    "ALPHA_LIMIT",
    "AeroModel",
    "AeroelasticSystem",
    "DEFAULT_STEP",
    "DivergenceError",
    "FlutterPoint",
    "NoFlutterCrossing",
    "MotionClass",
    "classify_motion",
    "largest_lyapunov",
    "periodicity",
    "poincare_section",
    "H_LIMIT",
    "IntegratorState",
    "LatticeBasis",
    "LatticeParams",
    "FlapParams",
    "ModelParams",
    "PiecewiseIntegrator",
    "PitchStiffness",
    "RomParams",
    "RootLocus",
    "SectionParams",
    "SimulationResult",
    "aeroelastic_system",
    "continuous_eigenvalues",
    "cubic_moment",
    "dominant_frequency",
    "downwash_matrices",
    "export_basis",
    "flutter_speed",
    "flutter_summary",
    "freeplay_moment",
    "full_aero_model",
    "lattice_basis",
    "lift_errors",
    "lift_transfer",
    "load_transfer",
    "flap_transfer",
    "linear_stiffness_matrix",
    "load_vectors",
    "local_extrema",
    "mass_matrix",
    "pitch_moment",
    "pk_flutter",
    "reduced_aero_model",
    "response_summary",
    "root_locus",
    "simulate",
    "simulate_solve_ivp",
    "simulate_chunks",
    "sweep",
    "static_correction",
    "vg_flutter",
    "Branch",
    "SystemFamily",
    "band_onset_ratio",
    "continue_branch",
    "switch_branch",
    "PeriodicOrbit",
    "PiecewiseFlow",
    "ShootingError",
    "find_periodic_orbit",
]
