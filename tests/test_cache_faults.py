"""Lattice-cache faults: corrupt, forged, oversized, foreign, unwritable or raced cache entries are
detected and rebuilt with the reason logged (logger ``airfoil_rom.cache``), never used, never
fatal; the FMU gives the same run. Listed in ``docs/reliability.md``.

An entry is an arrays file (``.npz``) and, apart from it, its record (``.json``: the content
hash of the arrays file, its size, each array's shape and dtype); the file names are the
cache's (``cache.store_entry`` returns the arrays file, its record is beside it).
"""

from __future__ import annotations

import json
import logging
import multiprocessing
import os
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from robustness_helpers import (
    DT,
    SMALL,
    child_lines,
    digest,
    needs_fmu,
    open_fmu,
    run_child,
)

import airfoil_rom as ar
from airfoil_rom import cache
from airfoil_rom.lattice_basis import clear_memory_cache, is_cached, lattice_cache_key
from airfoil_rom.vortex_lattice import ARRAY_SHAPES

#: a lattice (valid, with a real logarithm) used only by the cache-fault tests
FAULT_LATTICE = ar.LatticeParams(n_chord=12, n_wake=60, relaxation=0.99)


def _store(directory: Path, lat: ar.LatticeParams, arrays: dict) -> Path:
    return cache.store_entry(directory, "lattice", lattice_cache_key(lat), arrays)


def _entry(directory: Path, lat: ar.LatticeParams) -> tuple[Path, Path]:
    """(arrays file, record) of the entry of ``lat``, named by the cache."""
    return cache.entry_files(directory, "lattice", lattice_cache_key(lat))


def _load(directory: Path, lat: ar.LatticeParams):
    return cache.load_entry(directory, "lattice", lattice_cache_key(lat), _shapes(lat))


def _shapes(lat: ar.LatticeParams) -> dict:
    """The shapes of a basis entry's arrays (the cache's own table of them)."""
    return {name: shape(lat.n_wake) for name, shape in ARRAY_SHAPES.items()}


def _arrays(basis) -> dict:
    return {name: np.asarray(getattr(basis, name)) for name in ARRAY_SHAPES}


def _npy_header(shape) -> bytes:
    """A .npy version 1.0 header claiming ``shape`` of float64."""
    d = repr({"descr": "<f8", "fortran_order": False, "shape": tuple(shape)})
    pad = 64 - (10 + len(d) + 1) % 64
    return b"\x93NUMPY\x01\x00" + (len(d) + pad + 1).to_bytes(2, "little") + (d + " " * pad + "\n").encode()


def _reseal(npz: Path, record: Path) -> None:
    """Recompute the record's hash and size after a change of the arrays file (a forger's edit):
    the hash detects damage, not forgery, so the checks behind it must hold on their own."""
    import hashlib

    meta = json.loads(record.read_text())
    meta["sha256"] = hashlib.sha256(npz.read_bytes()).hexdigest()
    meta["size"] = npz.stat().st_size
    record.write_text(json.dumps(meta))


def _corrupt(kind: str, npz: Path, record: Path, good: dict) -> None:
    lat = FAULT_LATTICE
    if kind == "zero-length":
        npz.write_bytes(b"")
    elif kind == "garbage":
        npz.write_bytes(bytes(range(256)) * 64)
    elif kind == "truncated":
        npz.write_bytes(npz.read_bytes()[:200])
    elif kind == "bit-flip":
        raw = bytearray(npz.read_bytes())
        raw[len(raw) // 2] ^= 0x01
        npz.write_bytes(bytes(raw))
    elif kind == "record-missing":
        record.unlink()
    elif kind == "record-garbage":
        record.write_bytes(b"\xff\xfe not json")
    elif kind == "record-huge":
        record.write_bytes(b" " * (cache.MAX_RECORD_BYTES + 1))
    elif kind == "wrong-shape":  # the right key, a sealed entry of arrays of another lattice
        other = ar.lattice_basis(ar.LatticeParams(n_chord=12, n_wake=30, relaxation=0.99), use_disk=False)
        _store(npz.parent, lat, _arrays(other))
    elif kind == "wrong-entry":  # a complete entry of another lattice under this name
        other = ar.LatticeParams(n_chord=12, n_wake=60, relaxation=0.995)
        src = _store(Path(tempfile.mkdtemp()), other, _arrays(ar.lattice_basis(other, use_disk=False)))
        npz.write_bytes(src.read_bytes())
        record.write_bytes(src.with_suffix(".json").read_bytes())
    elif kind == "missing-array":
        _store(npz.parent, lat, {k: v for k, v in good.items() if k != "PhiT"})
    elif kind == "huge-header":  # log_map's header claims (200000, 200000): 320 GB if it were read
        with zipfile.ZipFile(npz) as zf:
            members = {n: zf.read(n) for n in zf.namelist()}
        data = members["log_map.npy"]
        members["log_map.npy"] = _npy_header((200000, 200000)) + data[128:]
        with zipfile.ZipFile(npz, "w") as zf:
            for n, b in members.items():
                zf.writestr(n, b)
        _reseal(npz, record)
    elif kind == "oversized":  # a sealed entry larger than any basis of this lattice can be
        big = dict(good, Psi=np.zeros((60, 60 * 200)))
        _store(npz.parent, lat, big)
        meta = json.loads(record.read_text())
        meta["arrays"]["Psi"]["shape"] = [60, 60]  # and a record that lies about it
        record.write_text(json.dumps(meta))
    elif kind == "old-format":
        meta = json.loads(record.read_text())
        meta["format"] = cache.FORMAT_VERSION - 1
        record.write_text(json.dumps(meta))
    elif kind == "directory":
        npz.unlink()
        npz.mkdir()
    else:  # pragma: no cover
        raise ValueError(kind)


FAULTS = [
    "zero-length",
    "garbage",
    "truncated",
    "bit-flip",
    "record-missing",
    "record-garbage",
    "record-huge",
    "wrong-shape",
    "wrong-entry",
    "missing-array",
    "huge-header",
    "oversized",
    "old-format",
    "directory",
]


@pytest.fixture
def private_cache(tmp_path, monkeypatch):
    directory = tmp_path / "cache"
    monkeypatch.setenv("AIRFOIL_ROM_CACHE", str(directory))
    clear_memory_cache()
    yield directory
    clear_memory_cache()


@pytest.fixture(scope="module")
def fault_reference() -> dict:
    arrays = _arrays(ar.lattice_basis(FAULT_LATTICE, use_disk=False))
    clear_memory_cache()  # lattice_basis keeps even an uncached build in memory
    return arrays


def _same(arrays: dict, basis) -> bool:
    return all(np.array_equal(v, getattr(basis, k)) for k, v in arrays.items())


@pytest.mark.parametrize("kind", FAULTS)
def test_corrupt_cache_entry_is_detected_and_rebuilt_with_the_reason_logged(
    kind, private_cache, fault_reference, caplog
):
    caplog.set_level(logging.WARNING, logger="airfoil_rom.cache")
    assert ar.lattice_basis(FAULT_LATTICE).origin == "built"
    npz, record = _entry(private_cache, FAULT_LATTICE)
    assert npz.is_file() and record.is_file()  # the content hash is stored apart from the arrays
    _corrupt(kind, npz, record, fault_reference)
    caplog.clear()
    assert _load(private_cache, FAULT_LATTICE) is None  # never used, no exception (no MemoryError)
    (warning,) = [r for r in caplog.records if r.name == "airfoil_rom.cache"]
    assert "unusable: " in warning.getMessage() and "rebuilding" in warning.getMessage()
    caplog.clear()
    clear_memory_cache()
    rebuilt = ar.lattice_basis(FAULT_LATTICE)
    assert rebuilt.origin == "built" and _same(fault_reference, rebuilt)
    assert list(private_cache.glob("*.tmp")) == []
    clear_memory_cache()
    again = ar.lattice_basis(FAULT_LATTICE)
    if kind == "directory":  # the entry cannot be replaced: rebuilt each time, a warning
        assert again.origin == "built" and "could not write" in caplog.text
    else:  # the rebuilt entry replaced the bad one
        assert again.origin == "disk"
    assert _same(fault_reference, again)


#: the reason logged for some faults (the words a user reads in the FMU's log)
REASONS = {
    "huge-header": "the array log_map has the header shape (200000, 200000), expected (60, 60)",
    "bit-flip": "its content hash does not match its record",
    "record-missing": "its record (content hash) is missing",
    "oversized": "more than the",
}


@pytest.mark.parametrize("kind", sorted(REASONS))
def test_the_logged_reason_names_the_fault(kind, private_cache, fault_reference, caplog):
    caplog.set_level(logging.WARNING, logger="airfoil_rom.cache")
    ar.lattice_basis(FAULT_LATTICE)
    npz, record = _entry(private_cache, FAULT_LATTICE)
    _corrupt(kind, npz, record, fault_reference)
    caplog.clear()
    assert _load(private_cache, FAULT_LATTICE) is None
    assert REASONS[kind] in caplog.text, caplog.text
    clear_memory_cache()


def test_any_exception_while_loading_is_logged_and_the_entry_rebuilt(
    private_cache, fault_reference, monkeypatch, caplog
):
    """The cache never fails a run: an unforeseen error in the loader (here numpy's) is a rebuild."""
    ar.lattice_basis(FAULT_LATTICE)
    clear_memory_cache()

    def broken(*a, **k):
        raise RuntimeError("an unforeseen failure")

    monkeypatch.setattr(np, "load", broken)
    basis = ar.lattice_basis(FAULT_LATTICE)
    assert basis.origin == "built" and _same(fault_reference, basis)
    assert "RuntimeError: an unforeseen failure" in caplog.text
    clear_memory_cache()


def test_is_cached_tells_a_build_from_a_load(private_cache):
    lat = ar.LatticeParams(n_chord=12, n_wake=44, relaxation=0.99)
    clear_memory_cache()
    assert not is_cached(lat)
    ar.lattice_basis(lat)
    assert is_cached(lat)  # in memory
    clear_memory_cache()
    assert is_cached(lat)  # on disk
    for f in _entry(private_cache, lat):
        f.unlink()
    assert not is_cached(lat)
    clear_memory_cache()


def test_the_arrays_file_depends_only_on_the_arrays(tmp_path, fault_reference):
    """Two publications of one entry are the same bytes (fixed zip timestamps), so that racing
    writers' arrays files and records always match each other."""
    a = _store(tmp_path / "a", FAULT_LATTICE, fault_reference)
    time.sleep(2.1)  # a zip's timestamp has a resolution of 2 s
    b = _store(tmp_path / "b", FAULT_LATTICE, fault_reference)
    assert a.read_bytes() == b.read_bytes()


def test_corrupt_shipped_basis_is_not_used(private_cache, tmp_path, fault_reference, caplog):
    shipped = tmp_path / "shipped"
    shipped.mkdir()
    ar.export_basis(FAULT_LATTICE, shipped)
    clear_memory_cache()
    assert ar.lattice_basis(FAULT_LATTICE, search_dirs=[shipped]).origin == "shipped"
    (path,) = shipped.glob("lattice-*.npz")
    raw = bytearray(path.read_bytes())
    raw[len(raw) // 3] ^= 0x01
    path.write_bytes(bytes(raw))
    clear_memory_cache()
    basis = ar.lattice_basis(FAULT_LATTICE, search_dirs=[shipped])
    assert basis.origin in ("disk", "built") and "unusable" in caplog.text
    assert _same(fault_reference, basis)


def test_unwritable_or_disabled_cache_still_builds(tmp_path, monkeypatch, fault_reference, caplog):
    blocker = tmp_path / "not-a-directory"
    blocker.write_text("a file where the cache directory should be")
    for setting in (str(blocker), "off"):
        monkeypatch.setenv("AIRFOIL_ROM_CACHE", setting)
        clear_memory_cache()
        basis = ar.lattice_basis(FAULT_LATTICE)
        assert basis.origin == "built" and _same(fault_reference, basis)
    assert "could not write" in caplog.text
    assert blocker.read_text().startswith("a file")
    clear_memory_cache()


RACE_LATTICE = {"n_chord": 24, "n_wake": 160, "relaxation": 0.996}


def race_writer(directory, barrier, queue, rounds):
    """Process: build the race lattice through the cache at the barrier, then re-publish it."""
    os.environ["AIRFOIL_ROM_CACHE"] = directory
    clear_memory_cache()
    lat = ar.LatticeParams(**RACE_LATTICE)
    barrier.wait()
    basis = ar.lattice_basis(lat)
    for _ in range(rounds):  # every publication races the other writer and the reader
        _store(Path(directory), lat, _arrays(basis))
    queue.put(("writer", basis.origin, digest(basis.log_map)))


def race_reader(directory, barrier, queue, done):
    """Process: load the entry over and over while the writers publish it (until ``done``)."""
    lat = ar.LatticeParams(**RACE_LATTICE)
    path, _ = _entry(Path(directory), lat)
    warnings = []

    class Collect(logging.Handler):
        def emit(self, record):
            warnings.append(record.getMessage())

    logging.getLogger("airfoil_rom.cache").addHandler(Collect(logging.WARNING))
    barrier.wait()
    ok = missing = 0
    t_end = time.monotonic() + 120.0
    while not done.is_set() and time.monotonic() < t_end:
        if not path.exists():
            missing += 1
            time.sleep(0.001)
            continue
        ok += _load(Path(directory), lat) is not None
    ok += path.exists() and _load(Path(directory), lat) is not None  # and once at the end
    queue.put(("reader", ok, missing, warnings))


@pytest.mark.slow  # seconds to a minute on 2 cores: make test-slow, .ci/run
def test_concurrent_builds_of_one_entry_do_not_corrupt_it(tmp_path, monkeypatch):
    """Two processes build and publish one entry at once (a barrier starts them together) while
    a third reads it in a loop: no reader ever sees a partial file, the entry is complete."""
    directory = tmp_path / "shared-cache"
    directory.mkdir()
    ctx = multiprocessing.get_context("spawn")
    barrier, queue, done = ctx.Barrier(3), ctx.Queue(), ctx.Event()
    procs = [ctx.Process(target=race_writer, args=(str(directory), barrier, queue, 20)) for _ in range(2)]
    procs.append(ctx.Process(target=race_reader, args=(str(directory), barrier, queue, done)))
    for p in procs:
        p.start()
    try:
        writers = [queue.get(timeout=180) for _ in range(2)]
    finally:
        done.set()
    reader = queue.get(timeout=60)
    for p in procs:
        p.join(timeout=60)
        assert p.exitcode == 0
    assert [w[0] for w in writers] == ["writer", "writer"] and reader[0] == "reader"
    assert {w[1] for w in writers} <= {"built", "disk"}
    assert writers[0][2] == writers[1][2]  # both have the same bits
    assert reader[1] > 0 and reader[3] == [], reader  # every read saw a complete, valid entry

    monkeypatch.setenv("AIRFOIL_ROM_CACHE", str(directory))
    clear_memory_cache()
    lat = ar.LatticeParams(**RACE_LATTICE)
    loaded = ar.lattice_basis(lat)
    assert loaded.origin == "disk"
    assert _same(_arrays(ar.lattice_basis(lat, use_disk=False)), loaded)
    assert sorted(p.name for p in directory.iterdir()) == sorted(
        f.name for f in _entry(directory, lat)
    )  # no *.tmp
    clear_memory_cache()


def child_fmu_lattice(fmu_path, n_modes):
    """Child process: the FMU on FAULT_LATTICE; prints the basis origin it logged and a digest."""
    lattice = {
        "n_chord": FAULT_LATTICE.n_chord,
        "n_wake": FAULT_LATTICE.n_wake,
        "relaxation": FAULT_LATTICE.relaxation,
        "n_modes": int(n_modes),
    }
    from fmu_instance import Instance  # fmpy: imported only where an FMU is used

    with tempfile.TemporaryDirectory() as tmp:
        fdir, md = open_fmu(fmu_path, tmp)
        inst = Instance(fdir, md, name="cached", start_values=lattice)
        origin = inst.log().split("lattice basis ")[1].split()[0]
        out = inst.run(DT, 300)
        inst.close()
    print("RESULT" + json.dumps({"origin": origin, "digest": digest(out)}))


@pytest.mark.slow  # seconds to a minute on 2 cores: make test-slow, .ci/run
@needs_fmu
def test_fmu_rebuilds_a_corrupt_or_forged_cache_entry_and_gives_the_same_run(
    fmu_path, tmp_path, fault_reference
):
    """A header claiming (200000, 200000) with the record resealed (it made every run fail with
    MemoryError until the file was deleted by hand), then a truncated file: each is rebuilt, the
    FMU runs the same, bit for bit, and the next run loads the rebuilt entry."""
    pytest.importorskip("fmpy")
    directory = tmp_path / "fmu-cache"
    env = dict(os.environ, AIRFOIL_ROM_CACHE=str(directory))
    n_modes = ar.lattice_basis(FAULT_LATTICE, use_disk=False).valid_mode_counts(10)[-1]

    def run():
        proc = run_child(__name__, "child_fmu_lattice", fmu_path, n_modes, env=env)
        assert proc.returncode == 0, proc.stderr[-3000:]
        (res,) = child_lines(proc, "RESULT")
        return res

    runs = [run()]
    npz, record = _entry(directory, FAULT_LATTICE)
    _corrupt("huge-header", npz, record, fault_reference)
    runs += [run(), run()]
    npz.write_bytes(npz.read_bytes()[:1000])  # truncated
    runs.append(run())
    assert [r["origin"] for r in runs] == ["built", "built", "disk", "built"]
    assert len({r["digest"] for r in runs}) == 1
    assert list(directory.glob("*.tmp")) == []


def test_no_leftover_temporary_files_in_the_session_cache():
    directory = cache.cache_dir()
    if directory is None:
        pytest.skip("the disk cache is disabled (AIRFOIL_ROM_CACHE=off): nothing is written")
    clear_memory_cache()
    ar.lattice_basis(SMALL)  # read from or written to the disk cache: at least one entry exists
    assert directory.is_dir() and list(directory.glob("lattice-*.npz")) != []
    assert list(directory.glob("*.tmp")) == []
