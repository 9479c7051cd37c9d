"""An AeroelasticAirfoil FMU instance through fmpy's FMU2Slave, its log captured (shared by FMU tests)."""

from __future__ import annotations

import numpy as np

import airfoil_rom as ar
from airfoil_rom.fmu_runner import FmuInstance

OUTPUTS = ("h", "alpha", "hdot", "alphadot", "lift", "moment", "Qh", "Qa")
FMI_OK, FMI_WARNING, FMI_DISCARD, FMI_ERROR = 0, 1, 2, 3


def reference_outputs(res) -> dict:
    """The FMU's outputs (OUTPUTS) of a library ``SimulationResult``, by output name."""
    loads = res.loads()
    return {
        "h": res.h,
        "alpha": res.alpha,
        "hdot": res.hdot,
        "alphadot": res.alphadot,
        "lift": loads["cl"],
        "moment": loads["cm"],
        "Qh": loads["Qh"],
        "Qa": loads["Qa"],
    }


def reference(start, t_end, dt, **changes):
    """The library's own integration of the FMU's case (start values with ``changes``)."""
    p = dict(start, **changes)
    sec = ar.SectionParams(
        mu=p["mu"], a=p["a"], x_alpha=p["x_alpha"], r_alpha=p["r_alpha"], omega_ratio=p["omega_ratio"]
    )
    st = ar.PitchStiffness(alpha_s=p["alpha_s"], eta_k=p["eta_k"])
    lat = ar.LatticeParams(n_chord=p["n_chord"], n_wake=p["n_wake"], relaxation=p["relaxation"])
    rom = ar.RomParams(n_modes=p["n_modes"], static_correction=p["static_correction"])
    system = ar.aeroelastic_system(p["U"], section=sec, stiffness=st, lattice=lat, rom=rom)
    y0 = system.initial_state(h0=p["h0"], alpha0=p["alpha0"], hdot0=p["hdot0"], alphadot0=p["alphadot0"])
    return ar.simulate(system, y0, t_end, dt, h_max=p["max_step"])


def pitch_extremes(t, alpha, alphadot):
    """(max, min) of alpha in degrees over the second half of the record."""
    s = ar.response_summary(t, np.zeros_like(t), alpha, np.zeros_like(t), alphadot)
    return np.array([s["alpha_max_deg"], s["alpha_min_deg"]])


class Instance(FmuInstance):
    """An FMU instance (:class:`airfoil_rom.fmu_runner.FmuInstance`) whose log messages are kept.

    ``messages`` holds (status, text) with FMI 2.0's printf escape '%%' read as one '%';
    ``raw_messages`` the texts as the logger received them. With ``setup`` the instance is in
    initialisation mode at ``start_time`` with ``start_values`` set, and with ``initialize``
    also out of it.
    """

    def __init__(
        self,
        fmu_dir,
        md,
        name="airfoil",
        start_values=None,
        logging=True,
        initialize=True,
        setup=True,
        start_time=0.0,
    ):
        self.messages: list[tuple[int, str]] = []
        self.raw_messages: list[tuple[int, str]] = []  # as the logger received them
        super().__init__(
            unzipdir=fmu_dir,
            model_description=md,
            instance_name=name,
            on_message=self._message,
            logging_on=logging,
        )
        self.t = start_time
        if setup:
            self.setup(start_time)
            if start_values:
                self.set(**start_values)
            if initialize:
                self.fmu.exitInitializationMode()

    def _message(self, status: int, text: str) -> None:
        # FMI 2.0's message is a printf format (no arguments here): '%%' is one '%'
        self.raw_messages.append((status, text))
        self.messages.append((status, text.replace("%%", "%")))

    def vr(self, *names) -> list[int]:
        return [self.vars[n].valueReference for n in names]

    def get(self, *names) -> list[float]:
        return self.fmu.getReal(self.vr(*names))

    def run(self, dt, n, names=OUTPUTS) -> np.ndarray:
        """n steps of dt; rows: the outputs after each step (the first row: before)."""
        vrs = self.vr(*names)
        out = np.empty((n + 1, len(vrs)))
        out[0] = self.fmu.getReal(vrs)
        for i in range(n):
            self.fmu.doStep(self.t, dt)
            self.t += dt
            out[i + 1] = self.fmu.getReal(vrs)
        return out

    def errors(self) -> str:
        return "\n".join(m for s, m in self.messages if s >= FMI_ERROR)

    def log(self, status: int | None = None) -> str:
        """The messages (of this status only, if given)."""
        return "\n".join(m for s, m in self.messages if status is None or s == status)


def fmpy_simulate_command(fmu, stop_time, step, start: dict, outputs, out) -> list[str]:
    """The ``fmpy simulate`` command line a user types (the venv's fmpy script where there is one)."""
    import sys
    from pathlib import Path

    script = Path(sys.executable).with_name("fmpy")
    cmd = [str(script) if script.exists() else "fmpy", "simulate", str(fmu), "--stop-time", str(stop_time)]
    cmd += ["--output-interval", str(step), "--start-values"]
    cmd += [str(x) for kv in start.items() for x in kv]
    return cmd + ["--output-variables", *outputs, "--output-file", str(out)]
