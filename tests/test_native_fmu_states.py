"""The native FMU's states: damaged and forged blobs are refused, the instance stays healthy (issue 20
section 3, for the native FMU: the same kinds of blob as tests/test_fmi_state_blobs.py).

Each case runs in a forked child of one family process (``tests/fmi_harness.py``): a crash or a
hang fails that case only. A blob comes from a source run (the state after N0 steps), is damaged
(bytes cut, flipped, appended, replaced) or forged (a field changed with the CRC recomputed, by
the codec written here from the layout in fmu_src/native/model_state.c and kernel/snapshot.c),
then de-serialized and, if that was accepted, set, into an instance at the same point; the
instance then takes N1 steps. Refused: fmi2Error with a message, and those steps are exactly
the ones it takes without the attempt. The controls (the real blob, the codec's round trip, a
state of another instance, a state before initialisation) are accepted and continue as the
source did.
"""

from __future__ import annotations

import math
import random
import struct
import zlib
from ctypes import byref, c_char, c_void_p

import native_lib
import numpy as np
import pytest
from fmi_harness import DT, ERROR, Family, accepted, check, feed_blob, refused, run_family

N0, N1 = 10, 10
SOURCES = {
    "default": {"moment_ext": 1e-3},
    "convected": {"gust_convected": True, "U": 1.0},
    "flap": {"flap": True, "flap_cmd": 0.01},
    "tuned": {"U_at_5": 2.5},
    "mu50": {"mu": 50.0},
}
_DRIVEN = ("moment_ext", "U_at_5", "flap_cmd")
NATIVE_BLOBS = Family("native-blobs")

# -- the codec (model_state.c, snapshot.c) --------------------------------------------------------

HEAD = struct.Struct("<8sIIQQiidIIQ")
KHEAD = struct.Struct("<IIIIIIiI")
MAGIC = b"AFNATFS\x1a"


def decode(blob: bytes, md) -> dict:
    """The fields of a state (the CRC checked)."""
    assert zlib.crc32(blob[:-8]) == struct.unpack("<I", blob[-8:-4])[0]
    h = dict(
        zip(
            (
                "magic",
                "version",
                "header",
                "total",
                "guid",
                "phase",
                "zero",
                "start_time",
                "n_values",
                "has_run",
                "kernel_bytes",
            ),
            HEAD.unpack(blob[:64]),
            strict=True,
        )
    )
    names = [v.name for v in md.modelVariables if v.causality in ("parameter", "input")]
    p = 64
    values = dict(zip(names, struct.unpack(f"<{len(names)}d", blob[p : p + 8 * len(names)]), strict=True))
    p += 8 * len(names)
    du = np.frombuffer(blob[p : p + 32], dtype="<f8").copy()
    hold = np.frombuffer(blob[p + 32 : p + 48], dtype="<f8").copy()  # the uniform gust's hold: on, target
    p += 48
    out = {"h": h, "values": values, "du": du, "hold": hold, "k": None}
    if h["has_run"]:
        kb = blob[p : p + h["kernel_bytes"]]
        kh = dict(
            zip(
                ("magic", "version", "n", "n_points", "m", "n_knots", "region", "reserved"),
                KHEAD.unpack(kb[:32]),
                strict=True,
            )
        )
        d = np.frombuffer(kb[32:], dtype="<f8").copy()
        m, M = kh["m"], kh["n_points"]
        n_in = 4 + M
        k = {"h": kh, "t": d[0], "n_events": d[1], "z": d[2 : 2 + 2 * m].view(complex).copy()}
        q = 2 + 2 * m
        k["u0"], k["u1"] = d[q : q + n_in].copy(), d[q + n_in : q + 2 * n_in].copy()
        q += 2 * n_in
        if M:
            k["scalars"], k["points"] = d[q : q + 5].copy(), d[q + 5 : q + 5 + 3 * M].copy()
            k["knots"] = d[q + 5 + 3 * M : len(d) - 2 - M].reshape(-1, 8).copy()
            k["window"] = d[len(d) - 2 - M :].copy()  # the central rate's: on, h, M midpoint values
        out["k"] = k
    return out


def encode(s: dict) -> bytes:
    """The bytes of decoded fields, sizes and CRC recomputed from the fields' lengths."""
    body = b""
    if s["k"] is not None:
        k = s["k"]
        parts = [np.array([k["t"], k["n_events"]]), np.asarray(k["z"], complex).view(float), k["u0"], k["u1"]]
        if "scalars" in k:
            parts += [k["scalars"], k["points"], np.asarray(k["knots"], float).ravel(), k["window"]]
        kh = dict(k["h"], m=len(k["z"]), n_knots=len(k.get("knots", ())))
        body = KHEAD.pack(*kh.values()) + np.concatenate(parts).astype("<f8").tobytes()
    h = dict(s["h"], kernel_bytes=len(body), n_values=len(s["values"]))
    payload = (
        struct.pack(f"<{len(s['values'])}d", *s["values"].values())
        + s["du"].astype("<f8").tobytes()
        + s["hold"].astype("<f8").tobytes()
        + body
    )
    h["total"] = 64 + len(payload) + 8
    blob = HEAD.pack(*h.values()) + payload
    return blob + struct.pack("<I", zlib.crc32(blob)) + b"\0" * 4


def raw_encode(s: dict) -> bytes:
    """As encode, but the header's sizes kept as they are in ``s`` (a forged size)."""
    blob = encode(s)
    head = HEAD.pack(*s["h"].values())
    blob = head + blob[64:-8]
    return blob + struct.pack("<I", zlib.crc32(blob)) + b"\0" * 4


# -- the cases ---------------------------------------------------------------------------------


def _start(name):
    return {k: v for k, v in SOURCES[name].items() if k not in _DRIVEN}


def _drive(inst, name):
    values = SOURCES[name]
    for key in ("moment_ext", "flap_cmd"):
        if key in values:
            inst.set(**{key: values[key]})
    if name == "convected":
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


def _setup(ctx):
    for name in SOURCES:
        inst = ctx.fresh(name=f"source-{name}", start_values=_start(name))
        _drive(inst, name)
        blob = inst.fmu.serializeFMUstate(inst.fmu.getFMUstate())
        inst.t = N0 * DT
        ctx.extra[name] = {"blob": bytes(blob), "after": inst.run(DT, N1).tolist()}
        inst.close()
    pre = ctx.fresh(name="pre", initialize=False)
    ctx.extra["pre-run"] = {"blob": bytes(pre.fmu.serializeFMUstate(pre.fmu.getFMUstate()))}
    pre.fmu.freeInstance()


NATIVE_BLOBS.setup = _setup


def _feed(ctx, source, blob, running=True, target=None) -> dict:
    """``blob`` fed to an instance of the run ``target`` (fmi_harness.feed_blob, with this file's runs)."""
    return feed_blob(ctx, source, blob, _start, _drive, N0, N1, running, target)


def _add(name, source, make, expect=refused, running=True, target=None):
    def action(ctx):
        return _feed(ctx, source, make(ctx.extra[source]["blob"], ctx.md), running, target)

    NATIVE_BLOBS.add(name, action, expect)


def _forge(change, raw=False):
    def make(blob, md):
        s = decode(blob, md)
        out = change(s)
        s = out if out is not None else s
        return raw_encode(s) if raw else encode(s)

    return make


def _field(part, key, value):
    """A change of one field: part "h" (the header), "values", "k" (the kernel's) or "kh" (its header)."""

    def change(s):
        node = {"h": s["h"], "values": s["values"]}.get(part) if part in ("h", "values") else None
        node = node if node is not None else (s["k"] if part == "k" else s["k"]["h"])
        node[key] = value

    return change


for source in SOURCES:
    _add(f"control: the real blob ({source})", source, lambda b, md: b, lambda r: accepted(r) and r["same"])
    _add(
        f"control: re-encoded by the test's codec ({source})",
        source,
        _forge(lambda s: None),
        lambda r: accepted(r) and r["same"],
    )
_add(
    "control: a state with the tunable U changed, into a run that kept it",
    "tuned",
    lambda b, md: b,
    lambda r: accepted(r) and r["same"],
    target="default",
)
_add(
    "control: a state with another fixed parameter, into an instance before initialization",
    "mu50",
    lambda b, md: b,
    lambda r: accepted(r) and r["same"],
    running=False,
    target="default",
)
_add(
    "a state with another fixed parameter, into a running instance", "mu50", lambda b, md: b, target="default"
)
NATIVE_BLOBS.add(
    "control: a state before initialization, into a running instance",
    lambda ctx: _feed(ctx, "default", ctx.extra["pre-run"]["blob"]),
    lambda r: r["deser"] == 0 and r["set"] == 0 and not r["ran"],
)  # back in initialization mode

# damaged: the CRC no longer matches (or the sizes do not)
_rng = random.Random(22)
for n in (0, 1, 8, 63, 64, 100, 300):
    _add(f"damaged: cut after {n} bytes", "default", lambda b, md, n=n: b[:n])
for k in (1, 4, 8, 9, 16):
    _add(f"damaged: the last {k} bytes cut", "default", lambda b, md, k=k: b[:-k])
for k in range(0, 36, 3):
    _add(
        f"damaged: bit {k % 8} of byte {k}/36 of the length flipped",
        "default",
        lambda b, md, k=k: (lambda i: b[:i] + bytes([b[i] ^ (1 << (k % 8))]) + b[i + 1 :])(k * len(b) // 36),
    )
for k in range(5):
    _add(
        f"damaged: 16 random bytes written at {k}/5 of the length",
        "default",
        lambda b, md, k=k: (lambda i: b[:i] + random.Random(k).randbytes(16) + b[i + 16 :])(
            k * (len(b) - 16) // 5
        ),
    )
for n in (16, 64, 500, 5000):
    _add(f"damaged: {n} random bytes", "default", lambda b, md, n=n: random.Random(n).randbytes(n))
    _add(
        f"damaged: the magic, then {n} random bytes",
        "default",
        lambda b, md, n=n: MAGIC + random.Random(n).randbytes(n),
    )
for n in (1, 8, 1000):
    _add(f"damaged: {n} bytes appended", "default", lambda b, md, n=n: b + b"\0" * n)
_add("damaged: the blob twice", "default", lambda b, md: b + b)
_add("damaged: the pythonfmu FMU's magic", "default", lambda b, md: b"AIRFOIL-ROM-FMU-STATE\n" + b[22:])
for source in ("convected", "flap"):
    for k in range(3):
        _add(
            f"damaged: a bit flipped at {k + 1}/4 ({source})",
            source,
            lambda b, md, k=k: (lambda i: b[:i] + bytes([b[i] ^ 4]) + b[i + 1 :])((k + 1) * len(b) // 4),
        )

# forged: the fields of the header, the values, the kernel's state; the CRC recomputed
FORGED = {
    ("h", "version"): [1, 3, 0],  # 2: the state with the gust's hold
    ("h", "header"): [65, 0],
    ("h", "guid"): [0, 12345],
    ("h", "phase"): [0, 3, 64, -1, 1, 2],
    ("h", "zero"): [1],
    ("h", "start_time"): [math.nan, math.inf, 1.0, 100.0],
    ("h", "has_run"): [0, 2],
    ("values", "mu"): [123.0, math.nan, 50.0],
    ("values", "n_chord"): [20.0, 40.5],
    ("values", "n_modes"): [20.5, 22.0, 20.0, -1.0, 3e9],
    ("values", "static_correction"): [0.5, 0.0, 2.0],
    ("values", "flap"): [1.0],
    ("values", "gust_convected"): [1.0],
    ("values", "force_ext"): [math.nan, math.inf, 1e-3],
    ("values", "moment_ext"): [0.0, 2e-3],
    ("values", "speed_ratio"): [0.3, -1.0, math.nan],
    ("values", "U"): [0.0, -1.0, 2000.0, math.nan],
    ("values", "alpha0"): [0.0],
    ("values", "max_step"): [0.5, 0.0],
    ("values", "relaxation"): [1.0, 0.5],
    ("values", "eta_k"): [-1.0],
    ("values", "x_alpha"): [0.6],
    ("kh", "magic"): [0],
    ("kh", "version"): [1, 3],  # 2: the kernel's state with the rate window
    ("kh", "n"): [25, 0],
    ("kh", "n_points"): [40],
    ("kh", "region"): [5, -2, 2],
    ("kh", "reserved"): [1],
    ("k", "t"): [math.nan, math.inf, -1.0],
    ("k", "n_events"): [-1.0, 1.5, math.nan],
}
for (part, key), values in FORGED.items():
    for value in values:
        _add(f"forged: {part}.{key} = {value!r}", "default", _forge(_field(part, key, value)))


def _array(key, change, source="default"):
    def make(s):
        s["k"][key] = change(np.array(s["k"][key]))

    _add(f"forged ({source}): {key} {change.__doc__}", source, _forge(make))


def _doc(text):
    def wrap(f):
        f.__doc__ = text
        return f

    return wrap


_array("z", _doc("with a NaN")(lambda z: np.where(np.arange(z.size) == 0, np.nan, z)))
_array("z", _doc("with an inf")(lambda z: np.where(np.arange(z.size) == 3, np.inf, z)))
_array("z", _doc("scaled 1e6 (beyond the bounds)")(lambda z: z * 1e6))
_array("z", _doc("scaled -1e4 (beyond the bounds)")(lambda z: -1e4 * z))
_array("z", _doc("1e300 everywhere")(lambda z: np.full_like(z, 1e300)))
_array("z", _doc("one shorter")(lambda z: z[:-1]))
_array("z", _doc("one longer")(lambda z: np.append(z, 0)))
_array("z", _doc("a real mode with an imaginary part")(lambda z: z + 1e-9j * (np.abs(z.imag) == 0)))
_array("u0", _doc("force_ext not the value's")(lambda u: u + np.eye(len(u))[0] * 1e-4))
_array("u0", _doc("a flap command without a flap")(lambda u: u + np.eye(len(u))[3] * 0.1))
_array("u1", _doc("a flap slope without a flap")(lambda u: u + np.eye(len(u))[3] * 0.1))
_array("u1", _doc("a NaN slope")(lambda u: u * np.nan))
_add(
    "forged: the kernel's state cut by 16 bytes",
    "default",
    _forge(lambda s: s["k"].update(z=s["k"]["z"][:-1]) or s, raw=True),
)
_add(
    "forged: a state without a run in the step phase",
    "default",
    _forge(lambda s: dict(s, k=None, h=dict(s["h"], has_run=0))),
)
_add(
    "forged: a state without a run, with the kernel's bytes",
    "default",
    _forge(lambda s: dict(s, h=dict(s["h"], has_run=0))),
)
_add(
    "forged: region 0 with the coordinates of region 1",
    "default",
    _forge(lambda s: s["k"]["h"].update(region=0)),
)
_add(
    "forged: the phase failed without a divergence (a state the instance can reach: no step taken)",
    "default",
    _forge(_field("h", "phase", 8)),
    lambda r: r["deser"] == 0 and r["set"] == 0 and not r["ran"],
)
_add(
    "forged: derivatives of the inputs that are NaN",
    "default",
    _forge(lambda s: s["du"].__setitem__(0, math.nan)),
)
_add(
    "forged: a flap-command derivative without a flap",
    "default",
    _forge(lambda s: s["du"].__setitem__(3, 0.5)),
)
for size in (2**31, 2**40, 2**63, 2**64 - 1):
    NATIVE_BLOBS.add(
        f"damaged: a 64-byte buffer declared as {size} bytes",
        lambda ctx, size=size: _declared(ctx, size),
        lambda r: r["deser"] == ERROR and r["log"] != "",
    )


def _declared(ctx, size):
    inst = ctx.fresh(name="target")
    buffer = (c_char * 64)()
    state = c_void_p()
    deser = inst.raw("fmi2DeSerializeFMUstate", buffer, c_size(size), byref(state))
    log = inst.errors()
    inst.close()
    return {"deser": deser, "log": log}


def c_size(n):
    from ctypes import c_size_t

    return c_size_t(n)


# the convected gust's line (knots in flight) and the flap
FORGED_LINE = {
    "next point -1": lambda kn: kn.__setitem__((slice(None), 5), -1.0),
    "next point beyond the last": lambda kn: kn.__setitem__((slice(None), 5), kn[:, 5] + 1000),
    "next point the front has not reached": lambda kn: kn.__setitem__((slice(None), 5), kn[:, 5] + 5),
    "emitted after the state's time": lambda kn: kn.__setitem__((slice(None), 0), kn[:, 0] + 10.0),
    "a front past its next point": lambda kn: kn.__setitem__((slice(None), 1), kn[:, 1] + 1.5),
    "a NaN in flight": lambda kn: kn.__setitem__((slice(None), 2), np.nan),
    "a change in flight beyond the gust's range": lambda kn: kn.__setitem__(
        (slice(None), 2), kn[:, 2] + 50.0
    ),
    "the knots out of emission order": lambda kn: kn.__setitem__(slice(None), kn[::-1]),
    "a phase 0.5": lambda kn: kn.__setitem__((slice(None), 6), 0.5),
}
for label, change in FORGED_LINE.items():

    def make(s, change=change):
        assert len(s["k"]["knots"]) >= 2
        change(s["k"]["knots"])

    _add(f"forged (convected gust): {label}", "convected", _forge(make))
for label, change in {
    "the points' gust differing from the knots'": lambda s: s["k"]["u0"].__setitem__(
        slice(4, None), s["k"]["u0"][4:] + 0.01
    ),
    "a point's slope not its pattern's": lambda s: s["k"]["u1"].__setitem__(10, 0.3),
    "a point following a knot not yet emitted": lambda s: s["k"]["points"].__setitem__(slice(40, 80), 99.0),
    "a point ramping towards no knot": lambda s: s["k"]["points"].__setitem__(slice(80, 120), 1.0),
    "the line's speed U not the model's": lambda s: s["k"]["scalars"].__setitem__(0, 2.0),
    "the emission count below the knots'": lambda s: s["k"]["scalars"].__setitem__(4, 0.0),
    "a uniform gust beside the convected one": lambda s: s["k"]["u0"].__setitem__(2, 0.1),
    "the value gust not the leading edge's": lambda s: s["values"].__setitem__("gust", 0.3),
}.items():
    _add(f"forged (convected gust): {label}", "convected", _forge(change))


def _flap_beyond(s):
    s["k"]["u0"][3] = s["values"]["flap_cmd"] = 2.0


_add("forged (flap): flap_cmd beyond its range in the kernel and the values", "flap", _forge(_flap_beyond))
_add(
    "forged (flap): flap_cmd in the values not the kernel's",
    "flap",
    _forge(_field("values", "flap_cmd", 0.5)),
)
_add("forged (flap): the flap off with the flap's state", "flap", _forge(_field("values", "flap", 0.0)))


@pytest.fixture(scope="module")
def blobs_run():
    return run_family(__name__, "NATIVE_BLOBS", native_lib.native_fmu(), timeout=900)


def test_enough_damaged_and_forged_blobs():
    bad = [n for n in NATIVE_BLOBS.cases if n.startswith(("damaged", "forged", "a state"))]
    assert len(bad) >= 150, len(bad)


@pytest.mark.parametrize("name", list(NATIVE_BLOBS.cases))
def test_native_fmu_state_blob(name, blobs_run):
    check(name, NATIVE_BLOBS, blobs_run)
