"""What reaches the importer's logger: warnings and errors whatever loggingOn (FMI 2.0 section
2.1.5 makes loggingOn switch debug logging), information only with logging on and its category
enabled ("logAll" enables all), each text escaped once as FMI 2.0's printf-like message format,
and the library's Python ``logging`` records (the lattice cache's among them) in the FMU's log
instead of the host's stderr. Listed in ``docs/reliability.md``.
"""

from __future__ import annotations

import ctypes
import json
import os
import subprocess
import sys
import textwrap

import pytest
from robustness_helpers import DT, ROOT, needs_fmu

pytest.importorskip("fmpy")
from fmu_instance import FMI_ERROR, FMI_OK, FMI_WARNING, Instance  # noqa: E402


def _by_status(inst, status) -> str:
    return inst.log(status)


@needs_fmu
def test_warnings_and_errors_reach_the_logger_with_logging_off_information_does_not(fmu_dir, md):
    inst = Instance(fmu_dir, md, name="quiet", logging=False)
    assert inst.messages == []  # initialised: an information message, not delivered
    inst.raw("fmi2DoStep", 123.0, DT, 1)  # a warning: the communication point is not the FMU's time
    inst.raw("fmi2DoStep", DT, -1.0, 1)  # an error
    inst.close()
    assert "continuing from the FMU's state" in _by_status(inst, FMI_WARNING)
    assert "must be positive and finite" in _by_status(inst, FMI_ERROR)
    assert _by_status(inst, FMI_OK) == ""


def _categories(inst, *names) -> int:
    array = (ctypes.c_char_p * max(1, len(names)))(*(n.encode() for n in names))
    return inst.raw("fmi2SetDebugLogging", 1, len(names), array)


@needs_fmu
@pytest.mark.parametrize(
    ("categories", "information"),
    [((), True), (("logAll",), True), (("logInfo",), True), (("logStatusError",), False)],
    ids=["none-given", "logAll", "logInfo", "logStatusError"],
)
def test_the_categories_choose_the_information_warnings_always_come(fmu_dir, md, categories, information):
    inst = Instance(fmu_dir, md, name="categories", setup=False, logging=False)
    assert _categories(inst, *categories) == FMI_OK
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.fmu.exitInitializationMode()  # logs "initialised in ..." (logInfo)
    inst.raw("fmi2DoStep", 5.0, DT, 1)  # a warning
    inst.close()
    assert ("initialised in" in _by_status(inst, FMI_OK)) == information
    assert "continuing from the FMU's state" in _by_status(inst, FMI_WARNING)


@needs_fmu
def test_a_percent_sign_is_escaped_once_for_the_printf_like_message(fmu_dir, md):
    """The front hands every text over as the format argument with '%' doubled once: a logger
    that formats (FMI 2.0's convention) prints '100%', and no text arrives as '%%%%'."""
    inst = Instance(fmu_dir, md, name="percent")
    assert _categories(inst, "100%") == FMI_ERROR
    inst.close()
    (raw,) = [m for s, m in inst.raw_messages if s == FMI_ERROR]
    assert "'100%%' is not a log category" in raw and "%%%%" not in raw  # the format
    (shown,) = [m for s, m in inst.messages if s == FMI_ERROR]
    assert "'100%' is not a log category" in shown  # as printf prints it


CACHE = textwrap.dedent(
    """
    import json, os, sys
    from fmpy import extract, read_model_description
    sys.path.insert(0, sys.argv[3])
    from fmu_instance import Instance
    import airfoil_rom as ar

    fmu, cache = sys.argv[1], sys.argv[2]
    lattice = {"n_chord": 12, "n_wake": 60, "n_modes": 12}
    ar.lattice_basis(ar.LatticeParams(n_chord=12, n_wake=60))  # the entry, in this cache
    for name in os.listdir(cache):  # damaged on disk
        path = os.path.join(cache, name)
        if os.path.isfile(path):
            with open(path, "wb") as f:
                f.write(os.urandom(4096))
    d = extract(fmu, os.path.join(cache, "..", "fmu"))
    inst = Instance(d, read_model_description(fmu), name="cache", logging=False, start_values=lattice)
    inst.run(0.05, 2)
    inst.close()
    print("RESULT" + json.dumps(inst.messages))
    """
)


@needs_fmu
def test_the_library_log_records_go_to_the_fmus_log_not_to_stderr(fmu_path, tmp_path):
    """A damaged lattice cache entry: the cache warns and rebuilds; in an FMU call the warning
    reaches the importer's logger (with logging off, a '%' in the folder name escaped once) and
    nothing is printed to the host's stderr."""
    cache = tmp_path / "cache 100%"
    cache.mkdir()
    env = dict(os.environ, AIRFOIL_ROM_CACHE=str(cache))
    proc = subprocess.run(
        [sys.executable, "-c", CACHE, str(fmu_path), str(cache), str(ROOT / "tests")],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    messages = json.loads(next(x for x in proc.stdout.splitlines() if x.startswith("RESULT"))[6:])
    warnings = [m for s, m in messages if s == FMI_WARNING]
    assert any("cache" in m and "rebuild" in m and "cache 100%" in m for m in warnings), messages
    assert "cache" not in proc.stderr, proc.stderr[-2000:]
