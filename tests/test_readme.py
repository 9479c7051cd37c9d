"""The README as a user runs it: its code blocks run, print what it says, and its tables are the FMUs'."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys

import pytest
from conftest import ROOT

sys.path.insert(0, str(ROOT / "tools"))
import variable_table  # noqa: E402

README = (ROOT / "README.md").read_text()
BLOCKS = re.findall(r"```python\n(.*?)```", README, re.S)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory, fmu_path, controller_fmu_path):
    """A folder laid out as after ``make fmu``: dist/ holds the three FMUs."""
    from native_lib import native_fmu

    d = tmp_path_factory.mktemp("readme")
    (d / "dist").mkdir()
    shutil.copy(fmu_path, d / "dist" / "AeroelasticAirfoil.fmu")
    shutil.copy(native_fmu(), d / "dist" / "AeroelasticAirfoilNative.fmu")
    shutil.copy(controller_fmu_path, d / "dist" / "PitchController.fmu")
    return d


def _with(code: str, fmu: str) -> str:
    """A README block with the airfoil FMU ``fmu`` in the place of AeroelasticAirfoil.fmu."""
    assert code.count('"dist/AeroelasticAirfoil.fmu"') == 1
    return code.replace('"dist/AeroelasticAirfoil.fmu"', f'"dist/{fmu}"')


def _run(code: str, cwd) -> str:
    proc = subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


def test_the_readme_has_three_fmu_examples_and_a_library_snippet():
    assert len(BLOCKS) == 4
    assert "simulate_fmu" in BLOCKS[0] and "FMU2Slave" in BLOCKS[1] and "PitchController" in BLOCKS[2]
    assert "import airfoil_rom" in BLOCKS[3]
    assert "with `AeroelasticAirfoilNative.fmu` in its place the first two\nprint the same digits" in README


FMUS = ["AeroelasticAirfoil.fmu", "AeroelasticAirfoilNative.fmu"]


@pytest.mark.parametrize("fmu", FMUS)
def test_simulate_fmu_example_prints_the_lco_the_readme_states(workdir, fmu):
    out = _run(_with(BLOCKS[0], fmu), workdir)
    assert out.strip() == "LCO pitch between -0.7539 and 0.9180 deg"
    assert "prints `LCO pitch between -0.7539 and 0.9180 deg`" in README


@pytest.mark.parametrize("fmu", FMUS)
def test_fmu2slave_example_changes_the_speed_during_the_run(workdir, fmu):
    out = _run(_with(BLOCKS[1], fmu), workdir)
    lines = out.strip().splitlines()
    assert len(lines) == 2
    assert lines[0].endswith("peak |alpha| = 0.9180 deg") and lines[1].endswith("peak |alpha| = 2.2175 deg")


def test_coupled_example_suppresses_the_lco(workdir):
    out = _run(BLOCKS[2], workdir)
    m = re.fullmatch(r"tau = 2000: \|alpha\| = (\S+) deg \(controlled\)\n", out)
    assert m and float(m.group(1)) < 1e-12, out


def test_library_snippet_prints_u_l_and_the_lco(workdir):
    out = _run(BLOCKS[3], workdir)
    assert out.strip() == "U_L = 6.285934; LCO pitch -0.7539 to 0.9180 deg"


@pytest.mark.parametrize("which", ["airfoil", "controller"])
def test_the_variable_tables_are_the_built_fmus_model_descriptions(which, fmu_path, controller_fmu_path):
    path = fmu_path if which == "airfoil" else controller_fmu_path
    name, table = variable_table.variable_table(path)
    assert variable_table.block(README, name) == table, (
        "regenerate with: python tools/variable_table.py dist/AeroelasticAirfoil.fmu "
        "dist/PitchController.fmu --write README.md"
    )


def test_the_readme_names_no_issue_numbers():
    assert not re.search(r"\bissue\s*#?\d|#\d+\b", README, re.I)
