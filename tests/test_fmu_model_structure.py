"""The ModelStructure's dependency lists are the ones the FMU has, checked by perturbation.

The lists are generated from the parameter tables (``aeroelastic_airfoil_fmu.AeroelasticAirfoil.to_xml``,
``pitch_controller_fmu.PitchController.to_xml``). Here each parameter and input is changed on
its own, through the FMU, and every output and calculated parameter that then differs must list
it: InitialUnknowns after fmi2ExitInitializationMode, Outputs right after a change of an input
during the run. For U_L the list must be exact: every listed parameter changes U_L (the
structural damping ratios did, and were missing). An unlisted dependency would let a master
order or cache values wrongly; a superfluous one only costs it a little.
"""

from __future__ import annotations

import math

import pytest
from robustness_helpers import needs_fmu

pytest.importorskip("fmpy")
from fmu_instance import Instance  # noqa: E402

#: A valid change of each airfoil parameter and input (with the flap on where it acts only then)
AIRFOIL_CHANGES = {
    "mu": 110.0,
    "a": -0.45,
    "x_alpha": 0.2,
    "r_alpha": 0.55,
    "omega_ratio": 0.25,
    "alpha_s": 0.01,
    "eta_k": 4.0,
    "U": 2.0,
    "n_modes": 22,
    "static_correction": False,
    "n_chord": 20,
    "n_wake": 100,
    "relaxation": 0.998,
    "h0": 0.1,
    "alpha0": 0.06,
    "hdot0": 0.01,
    "alphadot0": 0.01,
    "max_step": 0.05,
    "speed_ratio": 0.3,
    "zeta_h": 0.1,
    "zeta_alpha": 0.1,
    "flap": True,
    "gust_convected": True,
    "force_ext": 0.01,
    "moment_ext": 0.01,
    "gust": 0.01,
}
FLAP_CHANGES = {"flap_hinge": 0.4, "flap_omega": 10.0, "flap_zeta": 0.5, "flap_cmd": 0.01}


def _dependencies(md) -> tuple[dict, dict]:
    """(initial unknown -> the names it depends on, output -> the names it depends on)."""
    initial = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
    outputs = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    return initial, outputs


def _initial(fmu_dir, md, values: dict) -> dict:
    """The initial unknowns after fmi2ExitInitializationMode with ``values`` set."""
    names = [u.variable.name for u in md.initialUnknowns]
    inst = Instance(fmu_dir, md, name="structure", start_values=values)
    out = dict(zip(names, inst.get(*names), strict=True))
    assert inst.errors() == "", inst.errors()
    inst.close()
    return out


#: Changes below this (absolute and relative) are rounding, not a dependency: the state goes
#: to the integrator's eigen-coordinates and back (y = V V^-1 y0), which moves an initial h = 0
#: by ~1e-17 differently for each eigenbasis; 1e-10 is far above that and far below any
#: physical dependency (a perturbation of a few percent changes the values by 1e-4 or more).
ROUNDING = 1e-10


def _same(a: float, b: float) -> bool:
    return abs(a - b) <= ROUNDING * max(1.0, abs(b)) or (math.isnan(a) and math.isnan(b))


@needs_fmu
@pytest.mark.parametrize("base", ["no-flap", "flap"])
def test_every_initial_unknown_that_a_parameter_or_input_changes_lists_it(fmu_dir, md, base):
    declared, _ = _dependencies(md)
    base_values = {} if base == "no-flap" else {"flap": True}
    changes = AIRFOIL_CHANGES if base == "no-flap" else FLAP_CHANGES
    reference = _initial(fmu_dir, md, base_values)
    missing = []
    for name, value in changes.items():
        changed = _initial(fmu_dir, md, dict(base_values, **{name: value}))
        for unknown, x in changed.items():
            if not _same(x, reference[unknown]) and name not in declared[unknown]:
                missing.append(f"{unknown} changes with {name} but does not list it")
    assert not missing, missing


@needs_fmu
def test_every_parameter_u_l_lists_changes_it(fmu_dir, md):
    declared, _ = _dependencies(md)
    assert {"zeta_h", "zeta_alpha"} <= declared["U_L"]
    reference = _initial(fmu_dir, md, {})["U_L"]
    changed = {n: _initial(fmu_dir, md, {n: AIRFOIL_CHANGES[n]})["U_L"] for n in declared["U_L"]}
    unchanged = [n for n, x in changed.items() if _same(x, reference)]
    assert not unchanged, f"U_L lists {unchanged} but does not change with them"


@needs_fmu
def test_every_output_that_an_input_changes_at_once_lists_it(fmu_dir, md):
    _, declared = _dependencies(md)
    inputs = {"force_ext": 0.01, "moment_ext": 0.01, "gust": 0.01, "flap_cmd": 0.01}
    outputs = list(declared)
    missing = []
    for name, value in inputs.items():
        inst = Instance(fmu_dir, md, name="outputs", start_values={"flap": True})
        inst.run(0.05, 5)
        before = inst.get(*outputs)
        inst.set(**{name: value})
        after = inst.get(*outputs)  # at the same instant: no step in between
        inst.close()
        missing += [
            f"{o} follows {name} at once but does not list it"
            for o, x, y in zip(outputs, before, after, strict=True)
            if not _same(y, x) and name not in declared[o]
        ]
        # the perturbation reaches some output; not the flap command (it drives the actuator) nor
        # the uniform gust set without a derivative: its first-order hold acts over the next step
        assert before != after or name in ("flap_cmd", "gust")
    assert not missing, missing


@needs_fmu
def test_the_controllers_outputs_list_the_gains_and_measurements_that_change_them(
    controller_fmu_path, tmp_path
):
    from fmpy import extract, read_model_description

    md = read_model_description(str(controller_fmu_path))
    d = extract(str(controller_fmu_path), str(tmp_path))
    initial, outputs = _dependencies(md)
    names = list(outputs)
    base = {"h": 0.1, "alpha": 0.05, "hdot": -0.02, "alphadot": 0.03}
    flap_gains = {"f_h": -1.0, "f_alpha": -2.0, "f_hdot": -0.5, "f_alphadot": -1.0}
    missing = []
    for v in md.modelVariables:
        if v.causality not in ("parameter", "input"):
            continue
        values = dict(base, **flap_gains)
        ref = Instance(d, md, name="ref", start_values=values)
        before = ref.get(*names)
        ref.close()
        values[v.name] = float(values.get(v.name, float(v.start))) * 1.5 + 0.01
        if v.name in ("limit", "flap_limit"):
            values[v.name] = 0.01  # a saturation that acts
        inst = Instance(d, md, name="perturbed", start_values=values)
        after = inst.get(*names)
        inst.close()
        for o, x, y in zip(names, before, after, strict=True):
            if not _same(y, x) and v.name not in initial[o]:
                missing.append(f"{o} changes with {v.name} but does not list it")
            if not _same(y, x) and v.causality == "input" and v.name not in outputs[o]:
                missing.append(f"{o} follows {v.name} but its Outputs entry does not list it")
    assert not missing, missing
