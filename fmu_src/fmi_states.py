"""FMU states of the project's slaves: taken, checked against the instance, restored, serialized.

A state is ``state_type(meta, session)``: ``meta`` the slave's own bookkeeping (the model, its
phase, every variable value the slave holds, the start time) and ``session`` the model's part.
Nothing is restored unless the whole state could have been reached by this instance
(:meth:`StateMixin.check_state`): the meta part is checked here - its form, the model, the
phase, every value of the right kind, and every fixed parameter equal to the instance's (only
tunable parameters may differ) - and the session by the model's :meth:`check_session`. A
de-serialized state is checked as soon as the front asks (the probe of
fmi2DeSerializeFMUstate), again at fmi2SetFMUstate, and refused with fmi2Error and the reason.

Loaded by ``fmi_layer`` (never by its plain name); imports nothing of pythonfmu.
"""

from __future__ import annotations

import ctypes
import math

#: The slave's phases and their codes (the front's FmuPhase, fmu_guard.h; checked at build).
PHASES = {"instantiated": 1, "initialization": 2, "step": 4, "failed": 8, "terminated": 16, "error": 32}
#: Phases without a model run (their states have no session).
PRE_RUN = ("instantiated", "initialization")
_KIND_OF = {"real": float, "integer": int, "boolean": bool}


def same(a, b) -> bool:
    """Equal values (NaN equal to NaN: a parameter set to NaN before initialization is kept)."""
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


class SerializedState:
    """Bytes from fmi2DeSerializeFMUstate, decoded (``decoded``) by the instance that checks them."""

    def __init__(self, data: bytes):
        self.data = data
        self.decoded = None


class StateMixin:
    """FMU states for :class:`fmi_layer.Slave` (which provides values, phase, fail, the channel).

    The model's hooks: :meth:`snapshot` (the session's state, or None), :meth:`check_session`
    (ValueError unless the session part fits), :meth:`restore`, :meth:`state_bytes_max`.
    ``pending_rates`` (name -> derivative) are input derivatives set before initialization; a
    state of those phases carries them as ``meta["input_rates"]``.
    """

    pending_rates: dict = {}

    def snapshot(self):
        return None

    def check_session(self, meta: dict, session) -> None:
        if session is not None:
            raise ValueError("this model's states have no session part")

    def restore(self, session) -> None:
        pass

    def state_bytes_max(self) -> int:
        """The largest serialized state of this instance (0: states cannot be de-serialized)."""
        return 0

    def fixed_parameters(self) -> list[str]:
        """The names of the parameters that a state must not change (all but the tunable)."""
        tunable = self.tunable_names
        parameters = [v.name for v in self.vars.values() if v.causality.name == "parameter"]
        return [name for name in parameters if name not in tunable]

    # -- checks -----------------------------------------------------------------------
    def _check_meta(self, meta) -> dict:
        keys = {"phase", "values", "start_time", "model"}
        if not isinstance(meta, dict) or not keys <= set(meta) <= keys | {"input_rates"}:
            raise ValueError("not a state of this FMU (its bookkeeping has other fields)")
        rates = meta.get("input_rates", {})
        inputs = {v.name for v in self.vars.values() if v.causality.name == "input"}
        if not isinstance(rates, dict) or not set(rates) <= inputs:
            raise ValueError("the state's input derivatives are not of this FMU's inputs")
        for name, rate in rates.items():
            if type(rate) is not float or not math.isfinite(rate):
                raise ValueError(f"the state's derivative of {name} = {rate!r} is not a finite number")
            if meta.get("phase") not in PRE_RUN:
                raise ValueError("the state holds input derivatives for the initialization, but it runs")
        if meta["model"] != self.model_name or meta["phase"] not in PHASES:
            raise ValueError(f"not a state of this FMU (model {meta['model']!r}, phase {meta['phase']!r})")
        t0 = meta["start_time"]
        if isinstance(t0, bool) or not isinstance(t0, (int, float)) or not math.isfinite(t0):
            raise ValueError(f"the state's start time {t0!r} is not a finite number")
        values = meta["values"]
        if not isinstance(values, dict) or set(values) != set(self.values):
            raise ValueError("the state was not written by this FMU (its variables differ)")
        kinds = {v.name: v for v in self.vars.values()}
        for name, value in values.items():
            kind = _KIND_OF[self.kind_of(kinds[name])]
            if type(value) is not kind:  # (a real is written as a float, even if integral)
                raise ValueError(f"the state's {name} = {value!r} is not of the variable's type")
            if kinds[name].causality.name == "input" and not math.isfinite(value):
                raise ValueError(f"the state's input {name} = {value!r} is not finite")
        # before initialization every parameter can still be set: a state with others is one
        # this instance can reach; after it, only the tunable parameters can change
        for name in self.fixed_parameters() if self.phase not in PRE_RUN else ():
            if name in values and not same(values[name], self.values[name]):
                raise ValueError(
                    f"the state's {name} = {values[name]!r} differs from this instance's fixed parameter "
                    f"{name} = {self.values[name]!r} (a state can change only tunable parameters)"
                )
        return meta

    def check_state(self, state):
        """The state as a ``state_type`` if this instance could have reached it; else ValueError."""
        if isinstance(state, SerializedState):
            decoded = state.decoded
            if decoded is None:
                decoded = self.state_type.from_bytes(state.data, max_bytes=self.state_bytes_max())
            state = decoded
        if self.state_type is None or not isinstance(state, self.state_type):
            raise ValueError("not a state of this FMU")
        meta = self._check_meta(state.meta)
        self.check_session(meta, state.session)
        return state

    def _check_probe(self) -> int:
        """fmi2DeSerializeFMUstate's check of the state object at the channel's probe address."""
        try:
            obj = ctypes.cast(ctypes.c_void_p(self._channel.probe), ctypes.py_object).value
            if not isinstance(obj, SerializedState):
                raise ValueError("not a serialized state")
            obj.decoded = self.check_state(obj)
            return 1
        except ValueError as exc:
            self.fail(f"deSerializeFMUstate: the state is refused: {exc}")
        except Exception as exc:
            self.fail(f"deSerializeFMUstate: the state is refused: {type(exc).__name__}: {exc}")
        return 0

    # -- pythonfmu's state functions ----------------------------------------------------
    def _get_fmu_state(self):
        try:
            meta = dict(phase=self.phase, values=dict(self.values), start_time=self.start_time)
            if self.pending_rates:  # derivatives set before initialization (a run holds its own)
                meta["input_rates"] = dict(self.pending_rates)
            return self.state_type(meta=dict(meta, model=self.model_name), session=self.snapshot())
        except Exception as exc:
            self.fail(f"getFMUstate failed: {type(exc).__name__}: {exc}")
            return None

    def _set_fmu_state(self, state):
        try:
            state = self.check_state(state)
            meta = state.meta
            self.restore(state.session)
            self.values, self.start_time = dict(meta["values"]), float(meta["start_time"])
            self.pending_rates = dict(meta.get("input_rates", {}))
            self.phase = meta["phase"]
        except ValueError as exc:
            self.fail(f"setFMUstate: the state is refused: {exc}")
        except Exception as exc:
            self.fail(f"setFMUstate failed: {type(exc).__name__}: {exc}")

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        if isinstance(state, SerializedState):
            return state.data
        try:
            return state.serialized
        except Exception:  # pythonfmu has no instance here: the front reports "cannot be serialized"
            return b""

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        return SerializedState(bytes(state))
