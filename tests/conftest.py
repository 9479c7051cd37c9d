"""Test configuration: a private lattice cache per test session unless one is given."""

import os
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

if "AIRFOIL_ROM_CACHE" not in os.environ:
    os.environ["AIRFOIL_ROM_CACHE"] = tempfile.mkdtemp(prefix="airfoil-rom-test-cache-")

import airfoil_rom as ar  # noqa: E402


#: Linear flutter speed of the paper's case from the R = 20 root locus (computed, not assumed).
@pytest.fixture(scope="session")
def U_L() -> float:
    return ar.flutter_speed().speed


@pytest.fixture(scope="session")
def lco_system(U_L):
    """The paper's non-linear case at U/U_L = 0.3 (alpha_s = 0.5 deg, eta_k = 3, R = 20)."""
    return ar.aeroelastic_system(0.3 * U_L)


@pytest.fixture(scope="session")
def alpha0() -> float:
    return float(np.radians(3.0))


ROOT = Path(__file__).resolve().parents[1]

#: Fixtures that build or load an FMU: a test using one gets the ``fmu`` marker
#: (``pytest -m "not fmu"`` runs the library tests alone).
FMU_FIXTURES = {"fmu_path", "fmu_dir", "md", "controller_fmu_path", "c_airfoil", "c_controller"}


def pytest_collection_modifyitems(config, items):
    for item in items:
        if FMU_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.fmu)


@pytest.fixture(autouse=True, scope="module")
def _restore_sys_path():
    """pythonfmu prepends each FMU instance's resources folder to sys.path; undo that after each module."""
    saved = list(sys.path)
    yield
    sys.path[:] = saved


@pytest.fixture(scope="session")
def fmu_path(tmp_path_factory) -> Path:
    """The FMU, built once per test session (``build_fmu.build``) into a temporary folder."""
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    import build_fmu

    path = build_fmu.build(tmp_path_factory.mktemp("fmu"), verbose=False)
    os.environ["AIRFOIL_FMU"] = str(path)  # the scenario drivers (and their worker processes) use it
    return path


@pytest.fixture(scope="session")
def fmu_dir(fmu_path, tmp_path_factory) -> Path:
    """The FMU extracted once (fmpy.extract), for FMU2Slave instances."""
    from fmpy import extract

    return Path(extract(str(fmu_path), str(tmp_path_factory.mktemp("fmu_extracted"))))


@pytest.fixture(scope="session")
def md(fmu_path):
    """The FMU's model description (fmpy.read_model_description)."""
    from fmpy import read_model_description

    return read_model_description(str(fmu_path))


@pytest.fixture(scope="session")
def start(md) -> dict:
    """The FMU's start values, from its model description."""
    out = {}
    for v in md.modelVariables:
        if v.start is not None:
            out[v.name] = {"Real": float, "Integer": int, "Boolean": lambda s: s in (True, "true", "1")}[
                v.type
            ](v.start)
    return out


@pytest.fixture(scope="session")
def controller_fmu_path(tmp_path_factory) -> Path:
    """PitchController.fmu, built once per test session (``build_fmu.build_controller``)."""
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    import build_fmu

    return build_fmu.build_controller(tmp_path_factory.mktemp("controller_fmu"), verbose=False)


@pytest.fixture(scope="session")
def reference_run(fmu_dir, md) -> np.ndarray:
    """20 steps (of DT) of the default instance: what a fresh instance must reproduce bit for bit."""
    from fmu_instance import Instance
    from robustness_helpers import DT

    inst = Instance(fmu_dir, md, name="reference")
    out = inst.run(DT, 20)
    inst.close()
    return out


# -- the C host (tests/c_host, tests/c_host_support.py), shared by tests/test_c_host_*.py ----------


@pytest.fixture(scope="session")
def c_host_compiled(tmp_path_factory):
    """(path, compiler run) of the C host, compiled once per session."""
    import c_host_support

    out = tmp_path_factory.mktemp("c_host") / "fmi_host"
    return out, c_host_support.compile_host(out)


@pytest.fixture(scope="session")
def c_host(c_host_compiled) -> Path:
    out, proc = c_host_compiled
    if proc.returncode != 0:
        pytest.fail(f"the C host does not compile:\n{proc.stderr}")
    return out


@pytest.fixture(scope="session")
def c_host_helper():
    """``build_fmu.py --host-env``: (exit code, output, the variables it assigns)."""
    import c_host_support

    return c_host_support.helper_env()


@pytest.fixture(scope="session")
def c_host_env(c_host_helper) -> dict:
    """The environment of a C host: this one without PYTHON*, with the three host variables."""
    import c_host_support

    rc, _, found = c_host_helper
    names = c_host_support.ENV_NAMES
    host_vars = {n: found[n] for n in names} if rc == 0 and all(n in found for n in names) else None
    host_vars = host_vars or c_host_support.computed_env()
    base = {k: v for k, v in os.environ.items() if k not in names and not k.startswith("PYTHON")}
    return {**base, **host_vars}


@pytest.fixture(scope="session")
def c_airfoil(fmu_dir, md):
    import c_host_support

    return c_host_support.fmu_of(fmu_dir, md)


@pytest.fixture(scope="session")
def controller_dir(controller_fmu_path, tmp_path_factory) -> Path:
    """PitchController.fmu extracted once (fmpy.extract)."""
    from fmpy import extract

    return Path(extract(str(controller_fmu_path), str(tmp_path_factory.mktemp("controller_extracted"))))


@pytest.fixture(scope="session")
def controller_md(controller_fmu_path):
    from fmpy import read_model_description

    return read_model_description(str(controller_fmu_path))


@pytest.fixture(scope="session")
def c_controller(controller_dir, controller_md):
    import c_host_support

    return c_host_support.fmu_of(controller_dir, controller_md)


@pytest.fixture(scope="session")
def U_L_built(fmu_dir) -> float:
    """The linear flutter speed the build computed (resources/airfoil_fmu_data/build.json)."""
    import json

    info = json.loads(next((Path(fmu_dir) / "resources").glob("*/build.json")).read_text())
    return float(info["U_flutter"])
