"""Damaged and forged serialized FMU states, each fed to a running instance in a process of its own.

A *damaged* blob is a real one truncated, bit-flipped, overwritten or replaced by random bytes;
its SHA-256 trailer no longer matches. A *forged* blob is a real one decoded, changed and
encoded again with the trailer recomputed - valid in form, so only the checks of its content
against the instance can refuse it (``airfoil_rom.cosim.state_codec``, ``.state_check``, the
slave's ``check_state``). The blobs are decoded and encoded here by a codec written for the test
(:func:`split`, :func:`join`), not by the library's. Every damaged and forged blob must be
refused with fmi2Error (at fmi2DeSerializeFMUstate, or at the latest fmi2SetFMUstate), and the
instance must continue bit for bit as if nothing had happened. Controls show that the checks do
not refuse everything: the real blob, the test codec's re-encoding of it, a consistent change of
the tunable U, and a forged change of fixed parameters into an instance before initialization
(which could still set them) are accepted. Listed in ``docs/reliability.md``.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import random
import struct

import fmi_harness
import numpy as np
import pytest
from fmi_harness import DT, Family, accepted, feed_blob, refused
from robustness_helpers import needs_fmu

pytest.importorskip("fmpy")

MAGIC = b"AIRFOIL-ROM-FMU-STATE\n"
N0, N1 = 10, 10  # steps before the state is taken, and after it
#: the runs whose states are forged: start values, and inputs or tunable changes on the way
SOURCES = {
    "default": {"moment_ext": 1e-3},
    "convected": {"gust_convected": True, "U": 1.0},
    "flap": {"flap": True},
    "tuned": {"U_at_5": 2.5},  # U changed during the run
    "mu50": {"mu": 50.0},  # another fixed parameter
}
_DRIVEN = ("moment_ext", "U_at_5")  # not start values: set on the way
BLOBS = Family("blobs", check_fresh=False)  # each case checks that its own instance goes on exactly


def split(blob: bytes) -> tuple[dict, bytes]:
    """(JSON header, raw arrays) of a serialized state: magic, little-endian uint32 header length,
    header, arrays, 32-byte SHA-256 of all that precedes it."""
    assert blob.startswith(MAGIC) and hashlib.sha256(blob[:-32]).digest() == blob[-32:]
    (n,) = struct.unpack("<I", blob[len(MAGIC) : len(MAGIC) + 4])
    start = len(MAGIC) + 4
    return json.loads(blob[start : start + n]), blob[start + n : -32]


def join(header, payload: bytes, head: bytes | None = None) -> bytes:
    """A blob from a header (or its raw bytes ``head``) and the arrays, with a valid trailer."""
    head = json.dumps(header, sort_keys=True, separators=(",", ":")).encode() if head is None else head
    body = MAGIC + struct.pack("<I", len(head)) + head + payload
    return body + hashlib.sha256(body).digest()


def _start(name: str) -> dict:
    return {k: v for k, v in SOURCES[name].items() if k not in _DRIVEN}


def _drive(inst, name: str) -> None:
    """The first N0 steps of the run ``name``."""
    values = SOURCES[name]
    if "moment_ext" in values:
        inst.set(moment_ext=values["moment_ext"])
    if name == "convected":  # changes of the leading-edge gust in flight over the chord
        inst.run(DT, N0 - 1)
        inst.set(gust=0.1)
        inst.run(DT, 1)
        inst.set(gust=0.2)
    elif name == "tuned":
        inst.run(DT, 5)
        inst.set(U=values["U_at_5"])
        inst.run(DT, N0 - 5)
    else:
        inst.run(DT, N0)


def _source(ctx, name: str) -> dict:
    """A source run: the state after N0 steps as bytes, and the N1 steps that follow it."""
    inst = ctx.fresh(name=f"source-{name}", start_values=_start(name))
    _drive(inst, name)
    blob = inst.fmu.serializeFMUstate(inst.fmu.getFMUstate())
    inst.t = N0 * DT
    after = inst.run(DT, N1)
    inst.close()
    return {"blob": blob, "after": after.tolist()}


def _setup(ctx) -> None:
    ctx.extra.update({name: _source(ctx, name) for name in SOURCES})


BLOBS.setup = _setup


def _feed(ctx, source, blob, running=True, target=None) -> dict:
    """``blob`` fed to an instance of the run ``target`` (fmi_harness.feed_blob, with this file's runs)."""
    return feed_blob(ctx, source, blob, _start, _drive, N0, N1, running, target)


def _add(name: str, source: str, make, expect=refused, running: bool = True, target=None) -> None:
    """A case: ``make(blob) -> blob`` of the source's real blob, fed to an instance."""
    BLOBS.add(name, lambda ctx: _feed(ctx, source, make(ctx.extra[source]["blob"]), running, target), expect)


def _forge(change):
    """``make`` of a forged blob: ``change(header, payload)`` edits the decoded header in place
    (or returns a new (header, payload)); the trailer is recomputed."""

    def make(blob):
        header, payload = split(blob)
        header = copy.deepcopy(header)
        out = change(header, payload)
        return join(*(out if out is not None else (header, payload)))

    return make


def _set(path: str, value):
    """A change that sets the header field at the dotted ``path`` (a missing key is created)."""

    def change(header, payload):
        *parents, key = path.split(".")
        node = header
        for p in parents:
            node = node[p]
        if value is _DELETE:
            del node[key]
        else:
            node[key] = value

    return change


_DELETE = object()

# -- controls: accepted ---------------------------------------------------------------------

for source in SOURCES:
    _add(f"control: the real blob ({source})", source, lambda b: b, lambda r: accepted(r) and r["same"])
    _add(
        f"control: re-encoded by the test's codec ({source})",
        source,
        _forge(lambda h, p: None),
        lambda r: accepted(r) and r["same"],
    )
_add(
    "control: a state with the tunable U changed, into a run that kept it",
    "tuned",
    lambda b: b,
    lambda r: accepted(r) and r["same"],
    target="default",
)
_add(
    "control: a state with another fixed parameter, into an instance before initialization",
    "mu50",
    lambda b: b,
    lambda r: accepted(r) and r["same"],
    running=False,
    target="default",
)
_add("a state with another fixed parameter, into a running instance", "mu50", lambda b: b, target="default")


def _consistent(name, value):
    """A change of the parameter ``name`` in both the FMU's values and the session's parameters."""

    def change(header, payload):
        header["meta"]["values"][name] = value
        header["session"]["parameters"][name] = value

    return change


# -- damaged: the trailer no longer matches ---------------------------------------------------

_rng = random.Random(20)
for n in (0, 1, 10, len(MAGIC), len(MAGIC) + 2, len(MAGIC) + 4, len(MAGIC) + 40, 400, 800):
    _add(f"damaged: cut after {n} bytes", "default", lambda b, n=n: b[:n])
for k in (1, 32, 33, 100):
    _add(f"damaged: the last {k} bytes cut", "default", lambda b, k=k: b[:-k])
for k in range(36):
    _add(
        f"damaged: bit {k % 8} of byte {k}/36 of the length flipped",
        "default",
        lambda b, k=k: (lambda i: b[:i] + bytes([b[i] ^ (1 << (k % 8))]) + b[i + 1 :])(k * len(b) // 36),
    )
for k in range(10):
    _add(
        f"damaged: 16 random bytes written at {k}/10 of the length",
        "default",
        lambda b, k=k: (lambda i, r: b[:i] + r + b[i + 16 :])(k * len(b) // 10, _rng.randbytes(16)),
    )
for n in (0, 1, 31, 32, 33, 64, 1000, 4096, 65536, 10**6):
    _add(f"damaged: {n} random bytes", "default", lambda b, n=n: random.Random(n).randbytes(n))
for n in (4, 32, 1000, 65536):
    _add(
        f"damaged: the magic, then {n} random bytes",
        "default",
        lambda b, n=n: MAGIC + random.Random(n).randbytes(n),
    )
for n in (1, 100):
    _add(f"damaged: {n} bytes appended", "default", lambda b, n=n: b + b"\x00" * n)
_add("damaged: pythonfmu's default JSON state", "default", lambda b: json.dumps({"mu": 1.0}).encode())
_add("damaged: the blob twice", "default", lambda b: b + b)
for source in ("convected", "flap"):
    for k in range(3):
        _add(
            f"damaged: a bit flipped at {k + 1}/4 ({source})",
            source,
            lambda b, k=k: (lambda i: b[:i] + bytes([b[i] ^ 4]) + b[i + 1 :])((k + 1) * len(b) // 4),
        )

# -- forged: valid in form, the trailer recomputed --------------------------------------------

FORGED_HEADER = {
    # the header's own form
    "format": [2, "1", True, None],
    "meta": ["x", None, []],
    "session": ["x", 1],
    "meta.model": ["PitchController", "", 7],
    "meta.phase": ["running", 4, None, "instantiated", "initialization"],
    "meta.start_time": [math.nan, math.inf, "0", True, None, 1.0],
    "meta.values": [{}, None, "mu"],
    # the FMU's values: of the right type, the fixed ones those of the instance
    "meta.values.mu": [123.0, "100", None, math.nan, 100],
    "meta.values.n_chord": [40.0, "40", 20, True],
    "meta.values.static_correction": [1, "true", False],
    "meta.values.force_ext": [math.nan, math.inf, "0"],
    "meta.values.moment_ext": [0.0, 2e-3],
    "meta.values.speed_ratio": [0.3, -1.0],
    "meta.values.U": [2.5],
    "meta.values.alpha0": [0.0],
    "meta.values.max_step": [0.5],
    "meta.values.extra": [1.0],
    # the session's parameters: those of the values, valid
    "session.parameters.mu": [50.0, "50", None],
    "session.parameters.n_chord": [3, 40.0],
    "session.parameters.n_modes": [20.5, 21, 20],
    "session.parameters.static_correction": [1, False],
    "session.parameters.relaxation": [1.0],
    "session.parameters.extra": [1.0],
    # the integrator's state
    "session.integrator.t": [math.nan, math.inf, -1.0, "0.5", True, None],
    "session.integrator.region": [5, -2, 2, "1", True, 1.5, 0, -1, None],
    "session.integrator.n_events": [-1, 1.5, "3", None, True],
    "session.integrator.force_ext": [1e9, math.nan, "0", 1e-3],
    "session.integrator.moment_ext": [1e4, 0.0],
    "session.integrator.gust": [20.0, 0.5, math.nan],
    "session.integrator.flap_cmd": [0.1, 2.0],
    "session.integrator.extra": [1.0],
    # the arrays' descriptions
    "session.arrays.z.dtype": ["<U4", "|V16", ">c16", "<f8", "<c8", "<i8", 16],
    "session.arrays.z.shape": [[-13], [13, 1], [1, 13], [12], [14], [], [2**40], "13", [13.0], None],
    "session.arrays.z.offset": [8, -1, 1.0, None],
    "session.arrays.z.nbytes": [0, 999, 207, None],
    "session.arrays.z.extra": [1],
    "session.arrays.w": [{"dtype": "<f8", "shape": [1], "offset": 208, "nbytes": 8}],
    "session.arrays.gust_points": [{"dtype": "<f8", "shape": [40], "offset": 208, "nbytes": 320}],
    "session.arrays": [[], None],
}
for path, values in FORGED_HEADER.items():
    for value in values:
        _add(f"forged: {path} = {value!r}", "default", _forge(_set(path, value)))
for path in (
    "format",
    "meta",
    "session.parameters",
    "session.integrator",
    "session.integrator.t",
    "session.integrator.region",
    "session.arrays.z",
    "meta.values.mu",
    "session.parameters.mu",
):
    _add(f"forged: {path} removed", "default", _forge(_set(path, _DELETE)))
for name, value in (
    ("mu", 50.0),
    ("n_chord", 20),
    ("alpha0", 0.0),
    ("max_step", 0.5),
    ("flap", True),
    ("gust_convected", True),
    ("eta_k", 0.0),
    ("n_modes", 22),
):
    _add(
        f"forged: the fixed parameter {name} = {value!r} in the values and the session",
        "default",
        _forge(_consistent(name, value)),
    )


def _z(change):
    """A change of the integrator's z (complex128, the first array of the payload)."""

    def make(header, payload):
        n = header["session"]["arrays"]["z"]["nbytes"]
        z = np.frombuffer(payload[:n], dtype="<c16").copy()
        return header, change(z).astype("<c16").tobytes() + payload[n:]

    return make


for label, change in (
    ("a NaN", lambda z: np.where(np.arange(z.size) == 0, np.nan, z)),
    ("an inf", lambda z: np.where(np.arange(z.size) == 3, np.inf, z)),
    ("scaled 1e6 (beyond the bounds)", lambda z: z * 1e6),
    ("scaled -1e4 (beyond the bounds)", lambda z: -1e4 * z),
    ("1e300 everywhere", lambda z: np.full_like(z, 1e300)),
):
    _add(f"forged: z with {label}", "default", _forge(_z(change)))
_add("forged: 8 bytes after the arrays", "default", _forge(lambda h, p: (h, p + b"\0" * 8)))
_add("forged: the arrays cut by 16 bytes", "default", _forge(lambda h, p: (h, p[:-16])))
_add("forged: a session without arrays", "default", _forge(lambda h, p: (h, b"")))


def _raw(make_head):
    def make(blob):
        header, payload = split(blob)
        return join(None, payload, head=make_head(header))

    return make


_add("forged: the header not JSON", "default", _raw(lambda h: b"{not json"))
_add("forged: the header 10^5 nested arrays deep", "default", _raw(lambda h: b"[" * 100000 + b"]" * 100000))
_add("forged: the header not UTF-8", "default", _raw(lambda h: b'{"format": "\xff"}'))
_add("forged: the header a JSON array", "default", _raw(lambda h: b"[1, 2]"))
_add("forged: the header 1 MiB of spaces", "default", _raw(lambda h: json.dumps(h).encode() + b" " * 2**20))


def _long_header(blob):
    body = blob[: len(MAGIC)] + struct.pack("<I", 2**31) + blob[len(MAGIC) + 4 : -32]
    return body + hashlib.sha256(body).digest()


_add("forged: the header length larger than the blob", "default", _long_header)
_add(
    "forged: a session-less state in the step phase",
    "default",
    _forge(lambda h, p: ({**h, "session": None}, b"")),
)
_add(
    "control: the phase failed without a divergence: a state the instance can reach, which takes no step",
    "default",
    _forge(_set("meta.phase", "failed")),
    lambda r: r["deser"] == 0 and r["set"] == 0 and not r["ran"],
)  # a failed instance takes no step

# the convected gust's delay line (the integrator's gust_line, gust_line_points, gust_knots:
# docs/kernel.md), and the flap
FORGED_GUST = {
    "session.arrays.gust_knots.dtype": ["<c16", "<i8"],
    "session.arrays.gust_knots.shape": [[2**21, 8], [3], [1, 7], [-1, 8]],
    "session.arrays.gust_line.shape": [[4], [6]],
    "session.arrays.gust_line_points.shape": [[119]],
    "session.arrays.gust_points.shape": [[39]],
    "session.arrays.gust_line": [None, "x"],
    "session.arrays.gust_points": [None],
    "session.integrator.gust": [0.2],
}
for path, values in FORGED_GUST.items():
    for value in values:
        _add(f"forged (convected gust): {path} = {value!r}", "convected", _forge(_set(path, value)))


def _integrator_array(name, change):
    """A change of one of the integrator's arrays in the payload (in place, same length)."""

    def make(header, payload):
        spec = header["session"]["arrays"][name]
        dtype = np.dtype(spec["dtype"])
        raw = payload[spec["offset"] : spec["offset"] + spec["nbytes"]]
        a = np.frombuffer(raw, dtype=dtype).reshape(spec["shape"]).copy()
        raw = change(a).astype(dtype).tobytes()
        return header, payload[: spec["offset"]] + raw + payload[spec["offset"] + spec["nbytes"] :]

    return make


def _column(j, change):
    """A change of column j of every knot in flight (gust_knots: t_ref, x_ref, value, q, jump, next
    point, phase, seq)."""

    def apply(a):
        a[:, j] = change(a[:, j])
        return a

    return apply


def _entry(j, value):
    def apply(a):
        a[j] = value
        return a

    return apply


for name, label, change in (
    ("gust_knots", "a next point -1", _column(5, lambda c: c * 0 - 1)),
    ("gust_knots", "a next point beyond the last", _column(5, lambda c: c + 1000)),
    ("gust_knots", "a next point that is not a whole number", _column(5, lambda c: c + 0.5)),
    ("gust_knots", "emitted after the state's time", _column(0, lambda c: c + 10.0)),
    ("gust_knots", "a front ahead of the leading edge", _column(1, lambda c: c - 1.5)),
    ("gust_knots", "a NaN in flight", _column(2, lambda c: c * np.nan)),
    ("gust_knots", "a change in flight beyond the gust's range", _column(2, lambda c: c + 50.0)),
    ("gust_knots", "an unknown ramp phase", _column(6, lambda c: c + 7.0)),
    ("gust_line", "the line moving at another U", _entry(0, 2.0)),
    ("gust_line", "a leading-edge change after the state's time", _entry(1, 1e6)),
    ("gust_line", "a leading-edge value beyond the gust's range", _entry(2, 50.0)),
    ("gust_line", "a NaN leading-edge slope", _entry(3, np.nan)),
    ("gust_points", "the points beyond the gust's range", lambda a: a + 50.0),
    ("gust_points", "a NaN at a point", _entry(3, np.nan)),
):
    _add(f"forged (convected gust): {label}", "convected", _forge(_integrator_array(name, change)))
for path, values in {
    "session.integrator.flap_cmd": [2.0, math.nan],
    "session.parameters.flap": [False],
    "meta.values.flap_cmd": [0.5],
}.items():
    for value in values:
        _add(f"forged (flap): {path} = {value!r}", "flap", _forge(_set(path, value)))


@pytest.fixture(scope="module")
def blobs_run(fmu_path):
    return fmi_harness.run_family(__name__, "BLOBS", fmu_path, timeout=900)


@needs_fmu
@pytest.mark.parametrize("name", list(BLOBS.cases))
def test_fmu_state_blob(name, blobs_run):
    fmi_harness.check(name, BLOBS, blobs_run)


def test_at_least_two_hundred_damaged_and_forged_blobs_are_tried():
    bad = [n for n in BLOBS.cases if n.startswith(("damaged", "forged"))]
    assert len([n for n in bad if n.startswith("forged")]) >= 150 and len(bad) >= 200, len(bad)


@needs_fmu
def test_the_blobs_family_process_survives_to_the_end(blobs_run):
    proc, records = blobs_run
    assert proc.returncode == 0 and proc.stdout.rstrip().endswith("DONE"), proc.stderr[-3000:]
    assert set(records) == set(BLOBS.cases)
