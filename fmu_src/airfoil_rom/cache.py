"""On-disk cache of lattice bases: atomic writes, checksums, shape checks.

A cache entry is one ``.npz`` file named by a SHA-256 key of the quantities it
depends on. Every array's SHA-256 is stored beside it; on load the digests,
the shapes and the key are verified, and a mismatch (a truncated or corrupt
file, a stale format) makes the loader rebuild the entry rather than use it.
Entries are written to a temporary file in the same directory and moved into
place with :func:`os.replace`, so a reader never sees a partly written file and
two processes building the same entry at once each publish a complete file.

The directory is ``$AIRFOIL_ROM_CACHE`` if set, else the user cache directory
(``platformdirs.user_cache_dir("airfoil-rom")``). ``AIRFOIL_ROM_CACHE=off``
disables the disk cache.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

__all__ = ["cache_dir", "cache_key", "load_entry", "store_entry", "cached_arrays"]

log = logging.getLogger(__name__)

FORMAT_VERSION = 1


def cache_dir() -> Path | None:
    """The cache directory, or None when the disk cache is disabled."""
    env = os.environ.get("AIRFOIL_ROM_CACHE")
    if env is not None and env.strip().lower() in ("off", "0", "none", ""):
        return None
    if env:
        return Path(env)
    try:
        import platformdirs

        return Path(platformdirs.user_cache_dir("airfoil-rom"))
    except ImportError:  # pragma: no cover - platformdirs is a dependency
        return Path.home() / ".cache" / "airfoil-rom"


def cache_key(params: Mapping) -> str:
    """A stable hex key of a JSON-serialisable mapping."""
    text = json.dumps({"format": FORMAT_VERSION, **params}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _digest(a: np.ndarray) -> str:
    a = np.ascontiguousarray(a)
    h = hashlib.sha256()
    h.update(str(a.dtype).encode())
    h.update(str(a.shape).encode())
    h.update(a.tobytes())
    return h.hexdigest()


def store_entry(path: Path, key: str, arrays: Mapping[str, np.ndarray]) -> None:
    """Write ``arrays`` with their digests to ``path`` atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = {
        "key": key,
        "format": FORMAT_VERSION,
        "digests": {k: _digest(v) for k, v in arrays.items()},
        "shapes": {k: list(np.shape(v)) for k, v in arrays.items()},
    }
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, __meta__=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8), **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def load_entry(
    path: Path, key: str, expected_shapes: Mapping[str, tuple] | None = None
) -> dict[str, np.ndarray] | None:
    """Load and verify an entry; None if it is missing, corrupt or does not match."""
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as npz:
            meta = json.loads(bytes(npz["__meta__"]).decode())
            if meta.get("key") != key or meta.get("format") != FORMAT_VERSION:
                raise ValueError("key or format mismatch")
            out = {}
            for name, digest in meta["digests"].items():
                arr = npz[name]
                if list(arr.shape) != meta["shapes"][name]:
                    raise ValueError(f"shape mismatch for {name}")
                if expected_shapes and name in expected_shapes:
                    if tuple(arr.shape) != tuple(expected_shapes[name]):
                        raise ValueError(f"unexpected shape for {name}: {arr.shape}")
                if _digest(arr) != digest:
                    raise ValueError(f"checksum mismatch for {name}")
                out[name] = arr
            if expected_shapes and set(expected_shapes) - set(out):
                raise ValueError("missing arrays")
            return out
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, json.JSONDecodeError, EOFError) as exc:
        log.warning("airfoil_rom cache entry %s is unusable (%s); rebuilding it", path, exc)
        return None


def cached_arrays(
    kind: str,
    params: Mapping,
    build: Callable[[], dict[str, np.ndarray]],
    expected_shapes: Mapping[str, tuple] | None = None,
    directory: Path | None = None,
) -> tuple[dict[str, np.ndarray], str]:
    """Return ``(arrays, origin)`` from the disk cache, building and storing on a miss.

    ``origin`` is ``"disk"`` or ``"built"``.
    """
    key = cache_key({"kind": kind, **params})
    directory = directory if directory is not None else cache_dir()
    if directory is not None:
        path = Path(directory) / f"{kind}-{key}.npz"
        got = load_entry(path, key, expected_shapes)
        if got is not None:
            return got, "disk"
    arrays = build()
    if directory is not None:
        try:
            store_entry(path, key, arrays)
        except OSError as exc:  # a read-only cache is not fatal
            log.warning("could not write airfoil_rom cache entry %s: %s", path, exc)
    return arrays, "built"
