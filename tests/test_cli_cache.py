"""``airfoil-rom cache --list / --clear``, as a user runs it (subprocess), on a private cache."""

from __future__ import annotations

import json

import pytest
from cli_support import run_cli


def cli(*args, cache):
    return run_cli(*args, env={"AIRFOIL_ROM_CACHE": str(cache)})


@pytest.mark.slow  # seconds to a minute on 2 cores: make test-slow, .ci/run
def test_cache_lists_the_entries_with_their_lattices_and_sizes_and_clears_them(tmp_path):
    """Two lattices built through the CLI: --list names each (n_chord, n_wake, w) with the bytes on
    disk (the files' sizes, counted here); an entry takes 4 n_wake^2 float64 (log_map, Lam, Psi,
    PhiT; the README's size rule) within 2 %; --clear deletes both and --list is then empty."""
    cache = tmp_path / "cache"
    for n_wake in ("200", "60"):
        assert cli("eigenvalues", "--n-wake", n_wake, cache=cache).returncode == 0
    p = cli("cache", "--list", "--json", cache=cache)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["directory"] == str(cache) and len(out["entries"]) == 2
    on_disk = sum(f.stat().st_size for f in cache.iterdir())
    assert out["total_bytes"] == on_disk
    big, small = out["entries"]  # largest first
    assert (big["parameters"]["n_wake"], small["parameters"]["n_wake"]) == (200, 60)
    assert big["parameters"]["relaxation"] == repr(0.996) and big["current"] is True
    assert abs(big["bytes"] / (4 * 200**2 * 8) - 1) < 0.02
    text = cli("cache", "--list", cache=cache).stdout
    assert str(cache) in text and "n_wake = 200" in text and "MB" in text
    cleared = json.loads(cli("cache", "--clear", "--json", cache=cache).stdout)
    assert cleared["deleted_files"] == 4 and cleared["deleted_bytes"] == on_disk
    assert json.loads(cli("cache", "--list", "--json", cache=cache).stdout)["entries"] == []


def test_cache_says_when_it_is_off_and_needs_list_or_clear(tmp_path):
    p = cli("cache", "--list", cache="off")
    assert p.returncode == 0 and "off" in p.stdout
    p = cli("cache", cache=tmp_path)
    assert p.returncode == 2 and "--list" in p.stderr and len(p.stderr.strip().splitlines()) == 1
