"""fmi2Instantiate in the plain C host (``tests/c_host``): every form of a local resource URI
works; a missing folder, a wrong GUID, model exchange and an unusable Python environment give
NULL with the reason logged, and the host survives.
"""

from __future__ import annotations

import re
import shutil
import sys

import numpy as np
import pytest
from c_host_support import ALPHA0, CC, DT, OK, Fmu, expect_null_instance, outputs_of, run_host

pytest.importorskip("fmpy")
from fmu_instance import Instance  # noqa: E402

pytestmark = [pytest.mark.skipif(CC is None, reason="no C compiler (cc) to build the C FMI host")]


# -- instantiation: resource URIs, GUID, interface type --------------------------------------

#: ways of writing the resources folder's URI (RFC 8089 file URIs) that must all work
URI_FORMS = {
    "plain": lambda d: "file://" + str(d / "resources"),
    "trailing-slash": lambda d: "file://" + str(d / "resources") + "/",
    "space-as-%20": lambda d: (d / "resources").as_uri(),  # d contains a space (see the test)
    "file-colon-single-slash": lambda d: "file:" + str(d / "resources"),
    "localhost-authority": lambda d: "file://localhost" + str(d / "resources"),
    "percent-encoded-letter": lambda d: "file://" + str(d / "%72esources"),
}


@pytest.fixture(scope="module")
def spaced_airfoil(c_airfoil, tmp_path_factory) -> Fmu:
    """The extracted airfoil FMU copied to a folder whose name has a space."""
    dest = tmp_path_factory.mktemp("uri") / "folder with space" / "AeroelasticAirfoil"
    shutil.copytree(c_airfoil.dir, dest)
    return Fmu(dest, c_airfoil.model_identifier, c_airfoil.guid, c_airfoil.vr, c_airfoil.types)


@pytest.fixture(scope="module")
def reference_20(fmu_dir, md) -> np.ndarray:
    inst = Instance(fmu_dir, md, name="fmpy-reference-20", start_values={"alpha0": ALPHA0})
    out = inst.run(DT, 20)
    inst.close()
    return out


@pytest.mark.parametrize("form", list(URI_FORMS))
def test_resource_uri_form_instantiates_and_runs(
    form, c_host, c_airfoil, spaced_airfoil, c_host_env, tmp_path, reference_20
):
    fmu = spaced_airfoil if form == "space-as-%20" else c_airfoil
    uri = URI_FORMS[form](fmu.dir)
    if form == "space-as-%20":
        assert "%20" in uri
    script = [fmu.load(0), *fmu.start(0, 0, "uri", {"alpha0": ALPHA0}, uri=uri)]
    script += [f"@run run 0 {DT!r} 20 {outputs_of(fmu)}", *fmu.stop(0)]
    r = run_host(c_host, script, c_host_env, tmp_path)
    assert r.returncode == 0, f"the host died with URI {uri}: {r.describe()}"
    assert r.insts.get(0) == "OK", f"fmi2Instantiate gave NULL for {uri}: {r.describe()}"
    assert r.completed and r.status["run"] == OK, r.describe()
    assert np.max(np.abs(r.table("run") - reference_20)) <= 1e-12


def test_a_resource_folder_that_does_not_exist_gives_null_and_a_logged_message(
    c_host, c_airfoil, c_host_env, tmp_path
):
    missing = tmp_path / "no-such-folder" / "resources"
    r = run_host(
        c_host,
        [c_airfoil.load(0), f'inst 0 0 nofolder cs {c_airfoil.guid} "{missing.as_uri()}" 1'],
        c_host_env,
        tmp_path,
    )
    expect_null_instance(r, "resources folder missing", r"resource|no-such-folder|not exist|not found")


@pytest.mark.parametrize("which", ["airfoil", "controller"])
def test_a_wrong_guid_gives_null_and_a_logged_reason(
    which, c_host, c_airfoil, c_controller, c_host_env, tmp_path
):
    fmu = c_airfoil if which == "airfoil" else c_controller
    wrong = "00000000-0000-0000-0000-000000000000"
    assert wrong != fmu.guid
    r = run_host(c_host, [fmu.load(0), f'inst 0 0 wrongguid cs {wrong} "{fmu.uri}" 1'], c_host_env, tmp_path)
    expect_null_instance(r, "wrong GUID", r"guid")


@pytest.mark.parametrize("which", ["airfoil", "controller"])
def test_model_exchange_gives_null_and_a_logged_reason(
    which, c_host, c_airfoil, c_controller, c_host_env, tmp_path
):
    """Both FMUs are co-simulation only: fmi2ModelExchange must be refused."""
    fmu = c_airfoil if which == "airfoil" else c_controller
    r = run_host(c_host, [fmu.load(0), f'inst 0 0 me me {fmu.guid} "{fmu.uri}" 1'], c_host_env, tmp_path)
    expect_null_instance(r, "fmi2ModelExchange", r"model ?exchange|co-?simulation")


# -- host environment errors ------------------------------------------------------------------


def test_pythonhome_pointing_at_a_venv_gives_null_and_says_why(c_host, c_airfoil, c_host_env, tmp_path):
    """A venv has no standard library: Python would die in init_fs_encoding."""
    bad = dict(c_host_env)
    assert sys.prefix != sys.base_prefix, "the tests run in a venv"
    bad["PYTHONHOME"] = sys.prefix
    r = run_host(
        c_host, [c_airfoil.load(0), f'inst 0 0 badenv cs {c_airfoil.guid} "{c_airfoil.uri}" 1'], bad, tmp_path
    )
    expect_null_instance(r, "PYTHONHOME is the venv", r"PYTHONHOME")


def test_pythonhome_unset_starts_the_preloaded_installation_and_warns(
    c_host, c_airfoil, c_host_env, tmp_path
):
    """With PYTHONHOME unset (once a silent NULL), the front starts Python from the installation
    of the preloaded libpython, which has the matching standard library, and says so through the
    importer's logger at fmi2Warning: the instance works, and the user learns what was assumed."""
    bad = dict(c_host_env)
    del bad["PYTHONHOME"]
    r = run_host(
        c_host, [c_airfoil.load(0), f'inst 0 0 nohome cs {c_airfoil.guid} "{c_airfoil.uri}" 1'], bad, tmp_path
    )
    assert r.returncode == 0 and r.completed, r.describe()
    assert r.insts.get(0) not in (None, "NULL"), r.describe()
    warned = "\n".join(m for _, s, _, m in r.logs if s >= 1)
    assert re.search(r"PYTHONHOME is not set", warned), r.describe()
