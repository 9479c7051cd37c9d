"""The FMU state and its binary form, for fmi2SerializeFMUstate.

Magic, format version, JSON header (floats in their shortest round-trip form), raw
little-endian arrays and a SHA-256 trailer: a state restores bit for bit. :meth:`FmuState.from_bytes`
checks the *form* of what it is given before it allocates or builds anything - the size, the
header's length and JSON structure, every field's type, every array's dtype, shape, place and
length - and raises ValueError naming what is wrong. The trailer is a *damage check*: it
catches truncated and corrupted bytes, but anyone can recompute it, so it says nothing about
where a blob came from. Whether the content is a state the instance could have reached is
checked against the instance (:mod:`.state_check`, the slave's ``check_state``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import struct
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..integrator import IntegratorState
from .session import SessionState
from .spec import _TABLE, PARAMETER_KINDS, _canonical

_MAGIC = b"AIRFOIL-ROM-FMU-STATE\n"
_FORMAT = 1
_DIGEST = 32  # SHA-256 trailer
#: Largest JSON header accepted (a state's header is about 1-2 KiB: the parameter values twice
#: and a few scalars; 64 KiB leaves room for long instance metadata).
HEADER_LIMIT = 64 * 1024
#: Largest number of convected-gust changes in flight a state may carry (each 32 bytes). A run
#: has one per leading-edge change less than a transit time 2/U ago: 2^20 is a change every
#: 2e-6/U in tau over the whole transit.
GUST_CHANGES_LIMIT = 2**20

#: The integrator's fields and the JSON type each must have.
_INTEGRATOR_SCALARS = {
    "t": float,
    "region": int,
    "force_ext": float,
    "moment_ext": float,
    "n_events": int,
    "gust": float,
    "flap_cmd": float,
    "gust_hold": float,
}
#: The integrator's scalars a state may leave out (their defaults come back).
_OPTIONAL_SCALARS = {"gust", "flap_cmd", "gust_hold"}
#: The arrays a state may hold: their dtype (little-endian, as written) and number of dimensions
#: (the layout of :class:`airfoil_rom.integrator.IntegratorState`, docs/kernel.md).
_INTEGRATOR_ARRAYS = {
    "z": "<c16",
    "gust_points": "<f8",
    "input_rates": "<f8",
    "gust_point_rates": "<f8",
    "gust_line": "<f8",
    "gust_line_points": "<f8",
    "gust_knots": "<f8",
    "rate_window": "<f8",
}
_ARRAY_NDIM = {"gust_knots": 2}
#: Numbers per knot of the convected gust in flight (the second dimension of gust_knots).
_KNOT_SIZE = 8


def _integrator_to_json(s: IntegratorState) -> tuple[dict, dict, list[bytes]]:
    return _fields_to_json({f.name: getattr(s, f.name) for f in dataclasses.fields(s)}, 0)


def _fields_to_json(values: dict, offset: int) -> tuple[dict, dict, list[bytes]]:
    """Scalars for the JSON header, arrays as raw little-endian blobs from ``offset`` on; a None
    field is left out (its default, None, comes back)."""
    scalars, arrays, blobs = {}, {}, []
    for name, v in values.items():
        if v is None:
            continue
        if isinstance(v, np.ndarray):
            a = np.ascontiguousarray(v)
            dtype = a.dtype.newbyteorder("<")
            raw = a.astype(dtype, copy=False).tobytes()
            arrays[name] = {
                "dtype": dtype.str,
                "shape": list(a.shape),
                "offset": offset,
                "nbytes": len(raw),
            }
            blobs.append(raw)
            offset += len(raw)
        elif isinstance(v, (bool, np.bool_)):
            scalars[name] = bool(v)
        elif isinstance(v, (int, np.integer)):
            scalars[name] = int(v)
        elif isinstance(v, (float, np.floating)):
            scalars[name] = float(v)
        else:
            raise TypeError(f"cannot serialise integrator field {name} of type {type(v).__name__}")
    return scalars, arrays, blobs


def _dict(name: str, value, required: set, optional: set = frozenset()) -> dict:
    """``value`` as a JSON object with exactly the ``required`` keys and some of ``optional``."""
    if not isinstance(value, dict):
        raise ValueError(f"the state's {name} is not a JSON object")
    keys = set(value)
    if not required <= keys or not keys <= required | optional:
        raise ValueError(
            f"the state's {name} has the fields {sorted(keys)}, expected {sorted(required)}"
            + (f" and some of {sorted(optional)}" if optional else "")
        )
    return value


def _scalars(name: str, values: dict, kinds: dict) -> dict:
    for key, kind in kinds.items():
        if key not in values:
            continue
        v = values[key]
        ok = isinstance(v, kind) and not isinstance(v, bool)
        if not ok or (kind is float and not math.isfinite(v)):
            raise ValueError(f"the state's {name} field {key} = {v!r} is not a finite {kind.__name__}")
    return values


def _offset(item) -> int:
    spec = item[1]
    offset = spec.get("offset") if isinstance(spec, dict) else None
    return offset if isinstance(offset, int) else -1


def _arrays_from(payload: bytes, arrays: dict, dtypes: dict, offset: int) -> tuple[dict, int]:
    """The arrays described by ``arrays``, each of its expected dtype, contiguous from ``offset``
    on in the order written; (arrays, offset after them)."""
    out = {}
    for name, spec in sorted(arrays.items(), key=_offset):
        if name not in dtypes:
            raise ValueError(f"the state has an unknown array {name!r}")
        spec = _dict(f"array {name}", spec, {"dtype", "shape", "offset", "nbytes"})
        shape, ndim = spec["shape"], _ARRAY_NDIM.get(name, 1)
        if spec["dtype"] != dtypes[name] or not isinstance(shape, list) or len(shape) != ndim:
            raise ValueError(f"the state's array {name} is not a {ndim}-D {dtypes[name]} array")
        if not all(isinstance(k, int) and not isinstance(k, bool) and k >= 0 for k in shape):
            raise ValueError(f"the state's array {name} has an invalid shape {shape!r}")
        if ndim == 2 and shape[1] != _KNOT_SIZE:
            raise ValueError(f"the state's array {name} must have {_KNOT_SIZE} columns, not {shape[1]}")
        if shape[0] > GUST_CHANGES_LIMIT:  # checked before the product: no huge numbers formed
            raise ValueError(f"the state's array {name} declares {shape[0]} rows, more than any state has")
        nbytes = np.dtype(dtypes[name]).itemsize * math.prod(shape)
        if spec["offset"] != offset or spec["nbytes"] != nbytes or offset + nbytes > len(payload):
            raise ValueError(f"the state's array {name} does not lie where its header says")
        a = np.frombuffer(payload[offset : offset + nbytes], dtype=np.dtype(dtypes[name])).reshape(shape)
        out[name] = a.astype(a.dtype.newbyteorder("="))
        offset += nbytes
    return out, offset


def _decode_session(sess, payload: bytes) -> SessionState:
    sess = _dict("session", sess, {"parameters", "integrator", "arrays"})
    params = sess["parameters"]
    if not isinstance(params, dict) or set(params) - set(PARAMETER_KINDS):
        raise ValueError("the state's session parameters are not this model's")
    params.setdefault("gust_convected", False)  # a state written before the parameter existed
    if set(params) != set(PARAMETER_KINDS):
        raise ValueError("the state's session parameters are not this model's")
    for key, kind in PARAMETER_KINDS.items():
        v = params[key]
        ok = {"real": isinstance(v, float), "integer": isinstance(v, int) and not isinstance(v, bool)}
        if not ok.get(kind, isinstance(v, bool)):
            raise ValueError(f"the state's session parameter {key} = {v!r} is not of kind {kind}")
    scalars = _scalars("integrator", dict(sess["integrator"]), _INTEGRATOR_SCALARS)
    _dict("integrator", scalars, set(_INTEGRATOR_SCALARS) - _OPTIONAL_SCALARS, _OPTIONAL_SCALARS)
    arrays = _dict("arrays", sess["arrays"], {"z"}, set(_INTEGRATOR_ARRAYS) - {"z"})
    fields, end = _arrays_from(payload, arrays, _INTEGRATOR_ARRAYS, 0)
    if end != len(payload):
        raise ValueError(f"the state has {len(payload) - end} bytes that no array of its header describes")
    integ = IntegratorState(**scalars, **fields)
    return SessionState(parameters=_canonical(params), integrator=integ)


@dataclass(frozen=True)
class FmuState:
    """An FMU state: the slave's own bookkeeping ``meta`` (JSON-able) and the session's state.

    ``to_bytes`` gives the binary form (magic, JSON header, raw arrays, SHA-256 damage check)
    that restores bit for bit: floats go through JSON's shortest round-trip representation,
    arrays as raw little-endian bytes. The optional fields of the integrator's state (the input
    rates, the uniform gust's hold, the convected gust's points, delay line and rate window) are
    written only when present, so a state without them is the same bytes as before.
    """

    meta: dict
    session: SessionState | None

    @cached_property
    def serialized(self) -> bytes:
        """:meth:`to_bytes`, computed once (fmi2SerializedFMUstateSize and fmi2SerializeFMUstate
        both need it)."""
        return self.to_bytes()

    def to_bytes(self) -> bytes:
        header = {"format": _FORMAT, "meta": self.meta, "session": None}
        blobs: list[bytes] = []
        if self.session is not None:
            scalars, arrays, blobs = _integrator_to_json(self.session.integrator)
            header["session"] = {
                "parameters": _canonical(self.session.parameters),
                "integrator": scalars,
                "arrays": arrays,
            }
        head = json.dumps(header, sort_keys=True, separators=(",", ":")).encode()
        body = _MAGIC + struct.pack("<I", len(head)) + head + b"".join(blobs)
        return body + hashlib.sha256(body).digest()

    @classmethod
    def from_bytes(cls, data: bytes, max_bytes: int | None = None) -> FmuState:
        """Decode :meth:`to_bytes`; ValueError for anything else (larger than ``max_bytes``,
        truncated, damaged, foreign, or of a form that :meth:`to_bytes` never writes)."""
        if max_bytes is not None and len(data) > max_bytes:
            raise ValueError(f"the serialised FMU state has {len(data)} bytes, more than any state here")
        data = bytes(data)
        n0 = len(_MAGIC) + 4
        if len(data) < n0 + _DIGEST or not data.startswith(_MAGIC):
            raise ValueError("not a serialised AeroelasticAirfoil FMU state")
        body, digest = data[:-_DIGEST], data[-_DIGEST:]
        if hashlib.sha256(body).digest() != digest:
            raise ValueError("the serialised FMU state is damaged (its SHA-256 damage check fails)")
        (n_head,) = struct.unpack("<I", body[len(_MAGIC) : n0])
        if n_head > min(HEADER_LIMIT, len(body) - n0):
            raise ValueError(f"the serialised FMU state declares a header of {n_head} bytes")
        try:
            header = json.loads(body[n0 : n0 + n_head].decode())
        except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
            raise ValueError(f"the serialised FMU state has a bad header: {exc}") from None
        header = _dict("header", header, {"format", "meta", "session"})
        if header["format"] != _FORMAT or isinstance(header["format"], bool):
            raise ValueError(f"unsupported FMU state format {header['format']!r}")
        if not isinstance(header["meta"], dict):
            raise ValueError("the state's meta is not a JSON object")
        payload = body[n0 + n_head :]
        if header["session"] is None:
            if payload:
                raise ValueError("the state has bytes after a header without a session")
            return cls(meta=header["meta"], session=None)
        return cls(meta=header["meta"], session=_decode_session(header["session"], payload))


def max_state_bytes(values: Mapping, any_configuration: bool = False) -> int:
    """The most bytes a serialised state of an instance with the parameter ``values`` can have:
    the header, the integrator's eigen-coordinates z (at most one complex number per state of
    the system, R + 4, + 2 with the flap) and, with the convected gust, the gust at each
    collocation point twice and up to :data:`GUST_CHANGES_LIMIT` changes in flight. With
    ``any_configuration`` (an instance whose parameters can still be set) the most for any valid
    parameters. Values that are not valid parameters give the bound of a state without a session."""
    fixed = len(_MAGIC) + 4 + HEADER_LIMIT + _DIGEST
    if any_configuration:
        values = {k: _TABLE[k].hi for k in ("n_modes", "n_chord")}
        values.update(flap=True, gust_convected=True)
    try:
        n_states = int(values["n_modes"]) + 4 + 2 * bool(values["flap"])
        M = int(values["n_chord"])
        convected = bool(values["gust_convected"])
    except (KeyError, TypeError, ValueError):
        return fixed
    if not (0 < n_states <= 10**5 and 0 < M <= 10**5):
        return fixed
    # gust_points, gust_point_rates (M each), gust_line_points (3 M), gust_line (5), rate_window
    # (M + 1) and the knots
    gust = 8 * (6 * M + 6) + 8 * _KNOT_SIZE * GUST_CHANGES_LIMIT if convected else 0
    return fixed + 16 * n_states + 8 * 4 + gust  # z, input_rates
