"""The host process is left as it was: the FMU's bundled code (the airfoil_rom package, pythonfmu,
the slave scripts) is imported under private names, sys.path is not changed while an instance
lives, no public module name points into the FMU, and the host's own packages import as before,
also after the FMU's folder is gone. And a host without scipy learns which module is missing
with logging off. Each case in a fresh Python process (a subprocess): what a host has imported
before matters here. Listed in ``docs/reliability.md``.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest
from robustness_helpers import ROOT, needs_fmu

pytest.importorskip("fmpy")

HOST = textwrap.dedent(
    """
    import json, shutil, sys, tempfile
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    fmu, how = sys.argv[1], sys.argv[2]
    path_before, modules_before = list(sys.path), set(sys.modules)
    d = str(extract(fmu, tempfile.mkdtemp()))
    md = read_model_description(fmu)
    out = {}
    instances = []
    for k in range(2):  # two instances, the second while the first is alive
        f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=f"i{k}")
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        f.exitInitializationMode()
        f.doStep(0.0, 0.05)
        instances.append(f)
    out["path_while_alive"] = sys.path == path_before
    inside = {k: getattr(m, "__file__", None) or "" for k, m in sys.modules.items()}
    inside = [k for k, f in inside.items() if f.startswith(d)]
    out["from_the_fmu"] = sorted(inside)
    out["public"] = sorted(k for k in inside if not k.split(".")[0].startswith("_"))
    bundled = ("airfoil_rom", "pythonfmu", "aeroelastic_airfoil_fmu", "pitch_controller_fmu", "fmi_layer",
               "fmi_states", "fmi_description", "fmi_calls")
    out["new_public"] = sorted(k for k in set(sys.modules) - modules_before if k.split(".")[0] in bundled)
    for f in instances:
        f.terminate()
        f.freeInstance()
    shutil.rmtree(d)
    out["path_after"] = sys.path == path_before
    import airfoil_rom, pythonfmu.csvbuilder  # the host's own, though the FMU bundles both
    out["host_packages"] = [airfoil_rom.__file__.startswith(d), pythonfmu.csvbuilder.__file__.startswith(d)]
    print("RESULT" + json.dumps(out))
    """
)


def _run(code: str, *args) -> dict:
    proc = subprocess.run(
        [sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True, timeout=300, cwd=ROOT
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    line = next(x for x in proc.stdout.splitlines() if x.startswith("RESULT"))
    return json.loads(line[len("RESULT") :])


@needs_fmu
@pytest.mark.parametrize("which", ["airfoil", "controller"])
def test_the_fmus_code_has_private_names_and_sys_path_is_left_alone(which, fmu_path, controller_fmu_path):
    out = _run(HOST, fmu_path if which == "airfoil" else controller_fmu_path, "fmpy")
    assert out["path_while_alive"] and out["path_after"], "sys.path changed"
    assert out["from_the_fmu"], "nothing imported from the FMU: the check would be empty"
    assert out["public"] == [], f"public module names point into the FMU: {out['public']}"
    assert out["new_public"] == [], f"the FMU imported public modules: {out['new_public']}"
    assert out["host_packages"] == [False, False], "the host's airfoil_rom or pythonfmu is the FMU's copy"


SIMULATE = textwrap.dedent(
    """
    import json, sys
    from fmpy import simulate_fmu
    path_before = list(sys.path)
    simulate_fmu(sys.argv[1], stop_time=1.0, output_interval=0.05)  # extracts, runs, deletes its folder
    import pythonfmu.csvbuilder
    print("RESULT" + json.dumps({"path": sys.path == path_before, "pythonfmu": pythonfmu.__file__}))
    """
)


@needs_fmu
def test_after_simulate_fmu_deleted_its_folder_the_hosts_pythonfmu_imports(fmu_path):
    out = _run(SIMULATE, fmu_path)
    assert out["path"] and "site-packages" in out["pythonfmu"], out


NO_SCIPY = textwrap.dedent(
    """
    import json, sys, tempfile
    sys.modules["scipy"] = None  # a host environment without scipy
    import fmpy
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
    md = read_model_description(sys.argv[1])
    d = extract(sys.argv[1], tempfile.mkdtemp())
    messages = []
    cb = fmi2CallbackFunctions()
    def log(env, name, status, category, message):
        messages.append([status, message.decode()])
    cb.logger = fmi2CallbackLoggerTYPE(log)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    ident = md.coSimulation.modelIdentifier
    f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=ident, instanceName="x")
    try:
        f.instantiate(callbacks=cb, loggingOn=False)
        ok = True
    except Exception:
        ok = False
    print("RESULT" + json.dumps({"instantiated": ok, "messages": messages}))
    """
)


@needs_fmu
def test_without_scipy_the_message_names_the_missing_module_with_logging_off(fmu_path):
    out = _run(NO_SCIPY, fmu_path)
    assert not out["instantiated"]
    text = "\n".join(m for s, m in out["messages"] if s >= 3)
    assert "No module named 'scipy" in text and "numpy and scipy" in text, out["messages"]
