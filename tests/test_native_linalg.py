"""The native FMU's linear algebra (fmu_src/native/linalg.c, eigen.c, eigvec.c, eigdecomp.c) against
numpy/LAPACK.

The C units are built and called through ctypes (tests/native_lib.py). The references are
numpy.linalg (LAPACK dgeev, dgesv, zgesv) on the same matrices: the model's own state matrices
(A0 and A_lin of airfoil_rom.aeroelastic_system, n = 14..64, with and without the flap, the
convected gust, structural damping, on two lattices) and hard cases (close, repeated and zero
eigenvalues, a defective block, scalings 1e-8..1e8).

Tolerances, from the backward stability of both implementations (each computes the exact
eigenvalues of A + E with ||E|| <~ n eps ||A||; Higham, Accuracy and Stability of Numerical
Algorithms, 2nd ed., and Golub & Van Loan 4th ed. Sec. 7.2.2):

* an eigenvalue to 2 n eps ||B||_2 kappa(lambda) + eps ||B||_2, with kappa(lambda) = ||x|| ||y|| /
  |y^H x| its condition number from the left and right eigenvectors (scipy.linalg.eig) and B the
  balanced matrix (scipy.linalg.matrix_balance): both solvers balance before the QR iteration;
* the residual ||A V - V D||_F / (||A||_F ||V||_F) to n eps, times cond(D) = max D / min D for the
  balancing D of the hard cases (backward stability holds for D^-1 A D; LAPACK's residual grows the
  same way);
* V^-1 V = I to n eps cond(V) (the error of an LU inverse, Higham Sec. 14.3);
* the 2-norm condition number to n eps cond(V) relative (it is computed from the inverse).
"""

from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pytest
import scipy.linalg as sla
from native_lib import (
    CFLAGS,
    NAT_EDEFECTIVE,
    NAT_EINVAL,
    NAT_ESINGULAR,
    UNIT_SOURCES,
    NativeError,
    cinverse,
    cond2,
    eig,
    eig_decompose,
    eig_real,
    eigvals,
    generated_include,
    inverse,
    native_objects,
)
from scipy.optimize import linear_sum_assignment

from airfoil_rom import aeroelastic_system
from airfoil_rom.parameters import FlapParams, LatticeParams, PitchStiffness, RomParams, SectionParams

EPS = np.finfo(float).eps
#: the library's refusal (airfoil_rom.integrator's eigenbasis of a region): cond(V) > 1e12
MAX_COND = 1e12
DEFECTIVE_MESSAGE = (
    r"the state matrix is too close to defective for the exponential integrator \(cond\(V\) = "
)

#: (label, U, aeroelastic_system keyword arguments); n = R + 4 (+ 2 with the flap)
MODEL_CASES = [
    ("paper R=10 (n=14)", 3.0, dict(rom=RomParams(10))),
    ("paper R=20 (n=24)", 6.0, {}),
    ("paper above U_L", 8.0, {}),
    ("flap R=20 (n=26)", 3.0, dict(flap=FlapParams(hinge=0.6, omega=20.0, zeta=0.7))),
    ("flap zeta>1 (n=26)", 3.0, dict(flap=FlapParams(hinge=0.5, omega=30.0, zeta=1.5))),
    ("convected gust", 2.0, dict(gust_convected=True)),
    ("damping", 4.0, dict(section=SectionParams(zeta_h=0.05, zeta_alpha=0.1))),
    (
        "section mu 20 a -0.3",
        2.0,
        dict(section=SectionParams(mu=20, a=-0.3, x_alpha=0.1, r_alpha=0.6, omega_ratio=0.5)),
    ),
    ("R=60 (n=64)", 5.0, dict(rom=RomParams(60))),
    ("flap R=58 (n=64)", 5.0, dict(rom=RomParams(58), flap=FlapParams())),
    ("lattice M=20 n_wake=100", 5.0, dict(lattice=LatticeParams(n_chord=20, n_wake=100))),
]


def _model_matrices() -> list:
    out = []
    for label, U, kw in MODEL_CASES:
        s = aeroelastic_system(U, stiffness=PitchStiffness(), **kw)
        out += [pytest.param(s.A0, id=f"{label} A0"), pytest.param(s.A_lin, id=f"{label} A_lin")]
    return out


def _matched(d_c: np.ndarray, d_np: np.ndarray) -> np.ndarray:
    """d_c reordered to numpy's order by an optimal assignment."""
    r, c = linear_sum_assignment(np.abs(d_np[:, None] - d_c[None, :]))
    out = np.empty(d_np.shape, complex)
    out[r] = d_c[c]
    return out


def _eigenvalue_tolerance(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """numpy's eigenvalues of A and each one's tolerance (module docstring)."""
    B, _ = sla.matrix_balance(A, permute=False)
    w, vl, vr = sla.eig(B, left=True, right=True)
    kappa = np.linalg.norm(vl, axis=0) * np.linalg.norm(vr, axis=0) / np.abs(np.sum(vl.conj() * vr, axis=0))
    normB = np.linalg.norm(B, 2)
    n = A.shape[0]
    return np.linalg.eigvals(A), 2 * n * EPS * normB * kappa + EPS * normB


def _check_decomposition(A: np.ndarray) -> float:
    """Every property of nat_eig_decompose's output for A; returns cond(V)."""
    n = A.shape[0]
    rc, msg, d, V, Vinv, cond = eig_decompose(A, MAX_COND)
    assert rc == 0, msg
    d_np, tol = _eigenvalue_tolerance(A)
    err = np.abs(_matched(d, d_np) - d_np)
    assert np.all(err <= tol), f"eigenvalue errors / tolerance: max {np.max(err / tol):.3g}"
    resid = np.linalg.norm(A @ V - V * d) / (np.linalg.norm(A) * np.linalg.norm(V))
    assert resid <= n * EPS, f"||A V - V D|| / (||A|| ||V||) = {resid:.3g} > n eps = {n * EPS:.3g}"
    inv_err = np.abs(Vinv @ V - np.eye(n)).max()
    assert inv_err <= n * EPS * cond, f"|V^-1 V - I| = {inv_err:.3g}, cond(V) = {cond:.3g}"
    cond_np = np.linalg.cond(V)
    assert abs(cond - cond_np) <= n * EPS * cond * cond_np, f"cond(V) {cond!r} against numpy's {cond_np!r}"
    assert np.allclose(np.linalg.norm(V, axis=0), 1.0, rtol=n * EPS, atol=0)
    return cond


@pytest.mark.parametrize("A", _model_matrices())
def test_eigen_decomposition_of_the_models_state_matrices_matches_numpy(A):
    cond = _check_decomposition(A)
    assert cond < MAX_COND


@pytest.mark.parametrize("A", _model_matrices())
def test_eigenvalues_come_in_exact_conjugate_pairs_and_real_modes_have_real_vectors(A):
    """The stepping kernel's half-coordinate folding relies on both, exactly (LAPACK gives them too)."""
    d, V = eig(A)
    real = d.imag == 0.0
    assert np.all(V[:, real].imag == 0.0)
    for j in np.flatnonzero(d.imag > 0):
        assert d[j + 1] == np.conj(d[j]) and np.array_equal(V[:, j + 1], np.conj(V[:, j]))
    assert np.count_nonzero(d.imag > 0) == np.count_nonzero(d.imag < 0)


@pytest.mark.parametrize("A", _model_matrices())
def test_eigenvalues_only_path_matches_numpy(A):
    d_np, tol = _eigenvalue_tolerance(A)
    err = np.abs(_matched(eigvals(A), d_np) - d_np)
    assert np.all(err <= tol), f"max error / tolerance {np.max(err / tol):.3g}"


def test_real_layout_columns_are_the_eigenvectors():
    """nat_eig's dgeev layout: column j (real) or columns j, j+1 (Re, Im of the +Im member)."""
    A = aeroelastic_system(5.0).A_lin
    wr, wi, v = eig_real(A)
    n = A.shape[0]
    for j in range(n):
        if wi[j] == 0.0:
            x, lam = v[:, j], wr[j]
        elif wi[j] > 0.0:
            x, lam = v[:, j] + 1j * v[:, j + 1], wr[j] + 1j * wi[j]
        else:
            continue
        r = np.linalg.norm(A @ x - lam * x) / (np.linalg.norm(A) * np.linalg.norm(x))
        assert r <= n * EPS


def _similar(diag_blocks: np.ndarray, seed: int, cond: float = 10.0) -> np.ndarray:
    """Q T Q^-1 for a random Q of condition about ``cond`` (its singular values logspaced)."""
    rng = np.random.default_rng(seed)
    n = diag_blocks.shape[0]
    U, _ = np.linalg.qr(rng.standard_normal((n, n)))
    W, _ = np.linalg.qr(rng.standard_normal((n, n)))
    Q = U @ np.diag(np.logspace(0, np.log10(cond), n)) @ W
    return Q @ diag_blocks @ np.linalg.inv(Q)


def _hard_cases():
    rng = np.random.default_rng(7)
    n = 20
    close = np.diag(np.r_[1.0, 1.0 + 1e-8, 1.0 + 2e-8, np.linspace(2.0, 5.0, n - 3)])
    repeated = np.diag(np.r_[np.full(4, 2.0), np.full(3, -1.0), np.linspace(3.0, 6.0, n - 7)])
    zero = np.diag(np.r_[0.0, 0.0, np.linspace(-3.0, 3.0, n - 2)])
    yield pytest.param(_similar(close, 1), id="close eigenvalues (1e-8 apart)")
    yield pytest.param(_similar(repeated, 2), id="repeated semisimple eigenvalues")
    yield pytest.param(_similar(zero, 3), id="double zero eigenvalue")
    rot = np.zeros((n, n))  # complex pairs with close frequencies
    for k in range(0, n, 2):
        w = 1.0 + 1e-7 * k
        rot[k : k + 2, k : k + 2] = [[-0.01, w], [-w, -0.01]]
    yield pytest.param(_similar(rot, 4, cond=1e3), id="close complex pairs")
    B = rng.standard_normal((n, n))
    D = np.diag(np.logspace(-8, 8, n))
    yield pytest.param(D @ B @ np.linalg.inv(D), id="graded scaling 1e-8..1e8")
    yield pytest.param(1e-8 * B, id="scaled by 1e-8")
    yield pytest.param(1e8 * B, id="scaled by 1e8")
    yield pytest.param(np.triu(rng.standard_normal((n, n))) + np.diag(np.arange(n)), id="triangular")
    reducible = rng.standard_normal((n, n)) * np.logspace(-4, 4, n)
    reducible[:, 2] = 0.0  # a zero column and an isolated row: balancing permutes them out
    reducible[5] = 0.0
    reducible[5, 5] = 3.0
    yield pytest.param(reducible, id="reducible, badly scaled columns")
    companion = np.zeros((n, n))  # roots 1..n: Wilkinson's polynomial, ill-conditioned eigenvalues
    companion[0] = -np.poly(np.arange(1.0, n + 1.0))[1:]
    companion[1:, :-1] = np.eye(n - 1)
    yield pytest.param(companion, id="companion matrix of (x-1)...(x-20)")
    yield pytest.param(np.zeros((3, 3)), id="zero matrix")
    yield pytest.param(np.array([[2.5]]), id="1 x 1")
    yield pytest.param(np.array([[0.0, 1.0], [-1.0, 0.0]]), id="2 x 2 rotation")


@pytest.mark.parametrize("A", list(_hard_cases()))
def test_hard_cases_match_numpy_within_the_perturbation_bound(A):
    rc, msg, d, V, Vinv, cond = eig_decompose(A, np.inf)
    assert rc == 0, msg
    d_np, tol = _eigenvalue_tolerance(A)
    err = np.abs(_matched(d, d_np) - d_np)
    assert np.all(err <= tol), f"max eigenvalue error / tolerance {np.max(err / tol):.3g}"
    n = A.shape[0]
    scale = max(np.linalg.norm(A), np.finfo(float).tiny)
    resid = np.linalg.norm(A @ V - V * d) / (scale * np.linalg.norm(V))
    # backward stable on the balanced matrix D^-1 A D: mapped back, the residual grows by up to cond(D)
    _, (D, _perm) = sla.matrix_balance(A, permute=True, separate=True)
    assert resid <= n * EPS * D.max() / D.min(), f"residual {resid:.3g}, cond(D) = {D.max() / D.min():.3g}"
    assert np.abs(Vinv @ V - np.eye(n)).max() <= n * EPS * cond


def test_graded_scaling_recovers_the_unscaled_spectrum():
    """D B D^-1 with D = diag(1e-8..1e8) has B's eigenvalues: balancing undoes the grading."""
    rng = np.random.default_rng(11)
    n = 16
    B = rng.standard_normal((n, n))
    D = np.diag(np.logspace(-8, 8, n))
    d_np, tol = _eigenvalue_tolerance(B)
    err = np.abs(_matched(eigvals(D @ B @ np.linalg.inv(D)), d_np) - d_np)
    assert np.all(err <= tol), f"max error / tolerance {np.max(err / tol):.3g}"


def _jordan_case(perturbation: float = 0.0) -> np.ndarray:
    """A 2 x 2 Jordan block (eigenvalue 0.5, its lower-left entry ``perturbation``) among six simple
    eigenvalues, permuted (an exact similarity) into an 8 x 8 matrix."""
    T = np.diag(np.linspace(-2.0, 2.0, 8))
    T[3, 3] = T[4, 4] = 0.5
    T[3, 4] = 1.0
    T[4, 3] = perturbation
    perm = np.random.default_rng(5).permutation(8)
    return T[np.ix_(perm, perm)]


def test_defective_block_is_refused_with_the_librarys_message():
    A = _jordan_case()
    rc, msg, d, V, Vinv, cond = eig_decompose(A, MAX_COND)
    assert rc == NAT_EDEFECTIVE
    assert re.match(DEFECTIVE_MESSAGE + r"\S+\)$", msg), msg
    assert cond > MAX_COND
    _, V_np = np.linalg.eig(A)
    assert np.linalg.cond(V_np) > MAX_COND  # the library refuses it too


def test_perturbed_defective_block_is_accepted_as_numpy_accepts_it():
    """The Jordan block perturbed by 1e-10 splits by 2e-5: cond(V) ~ 1e5, below the limit for both."""
    A = _jordan_case(1e-10)
    cond = _check_decomposition(A)
    assert 1e3 < cond < MAX_COND
    assert np.linalg.cond(np.linalg.eig(A)[1]) < MAX_COND


def test_non_finite_matrix_is_refused():
    A = np.eye(4)
    A[2, 1] = np.nan
    with pytest.raises(NativeError, match=r"non-finite entry at \(2, 1\)") as info:
        eigvals(A)
    assert info.value.code == NAT_EINVAL


@pytest.mark.parametrize("n", [1, 5, 24, 64])
def test_real_inverse_matches_numpy(n):
    rng = np.random.default_rng(n)
    A = rng.standard_normal((n, n)) if n != 24 else aeroelastic_system(3.0).A_bar
    X = inverse(A)
    cond = np.linalg.cond(A, 1)
    assert np.abs(X @ A - np.eye(n)).max() <= n * EPS * cond
    ref = np.linalg.inv(A)
    assert np.abs(X - ref).max() <= 2 * n * EPS * cond * np.abs(ref).max()


def test_singular_matrix_is_refused_with_numpys_reason():
    A = np.ones((3, 3))
    with pytest.raises(np.linalg.LinAlgError, match="Singular matrix"):
        np.linalg.inv(np.zeros((3, 3)))
    with pytest.raises(NativeError, match="Singular matrix") as info:
        inverse(np.zeros((3, 3)))
    assert info.value.code == NAT_ESINGULAR
    with pytest.raises(NativeError, match="Singular matrix"):
        inverse(A)


@pytest.mark.parametrize("n", [1, 7, 40])
def test_complex_inverse_matches_numpy(n):
    rng = np.random.default_rng(100 + n)
    A = rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n))
    X = cinverse(A)
    cond = np.linalg.cond(A, 1)
    assert np.abs(X @ A - np.eye(n)).max() <= n * EPS * cond
    assert np.abs(X - np.linalg.inv(A)).max() <= 2 * n * EPS * cond * np.abs(X).max()


@pytest.mark.parametrize("target", [1.0, 1e3, 1e8, 1e11])
def test_condition_number_is_the_two_norm_condition_number(target):
    """nat_cond2 against numpy.linalg.cond (the SVD's sigma_max / sigma_min), also near the 1e12 limit."""
    n = 12
    rng = np.random.default_rng(int(np.log10(target)))
    U, _ = np.linalg.qr(rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n)))
    W, _ = np.linalg.qr(rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n)))
    V = U @ np.diag(np.logspace(0, -np.log10(target), n)) @ W
    c = cond2(V, np.linalg.inv(V))
    assert abs(c - np.linalg.cond(V)) <= n * EPS * target * np.linalg.cond(V)


# ---- the build rules of the units (C99, warning-free, no globals) ----------------------------------


def _compile_objects(cc: str, folder) -> list:
    objects = []
    for src in UNIT_SOURCES:
        obj = folder / (src.stem + ".o")
        proc = subprocess.run(
            [cc, *CFLAGS, generated_include(), "-c", str(src), "-o", str(obj)],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert proc.returncode == 0, f"{cc} {src.name}:\n{proc.stderr}"
        objects.append(obj)
    return objects


def test_units_compile_warning_free_for_win64_with_mingw(tmp_path):
    cc = shutil.which("x86_64-w64-mingw32-gcc")
    if cc is None:
        pytest.skip("x86_64-w64-mingw32-gcc is not installed (Debian package gcc-mingw-w64-x86-64)")
    assert len(_compile_objects(cc, tmp_path)) >= 6


def test_units_keep_no_writable_global_or_static_data():
    """No globals: the objects define no data (nm's D/B/C/G/S symbols), only code and read-only constants."""
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("needs nm (binutils)")
    for obj in native_objects():
        out = subprocess.run([nm, str(obj)], capture_output=True, text=True, check=True).stdout
        data = [line for line in out.splitlines() if line.split()[-2:-1] and line.split()[-2] in "dDbBCgGsS"]
        assert not data, f"{obj.name} has writable data: {data}"
