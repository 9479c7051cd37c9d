"""Output paths, as a user gives them (subprocess): refused before any computing, ``-`` is stdout.

"Before any computing" is checked by its trace: the runs use a lattice that is not cached
(a fresh cache folder, n_wake = 260) and a refused run must leave no cache entry (the lattice
basis, the first computation of every command, was not built).
"""

from __future__ import annotations

import csv
import io
import json
import os

import pytest
from cli_support import run_cli

#: one command per output option, with its other options (a small non-cached lattice)
COMMANDS = {
    "flutter": ("flutter", "--n-wake", "260", "--save-locus"),
    "simulate": ("simulate", "--n-wake", "260", "--tau-end", "10", "--csv"),
    "statespace": ("statespace", "--n-wake", "260", "--speed", "2", "--out"),
    "lco": ("lco", "--n-wake", "260", "--state-out"),
    "continuation": ("continuation", "--n-wake", "260", "--to", "0.5", "--csv"),
}


def cli(*args, cache=None, cwd=None, timeout=300):
    env = None if cache is None else {"AIRFOIL_ROM_CACHE": str(cache)}
    return run_cli(*args, env=env, cwd=cwd, timeout=timeout)


def _suffix(command: str) -> str:
    return ".npz" if command == "statespace" else ".json" if command == "lco" else ".csv"


def _cases():
    """(command, path, the words the error must contain) for each kind of unwritable path."""
    out = []
    for i, command in enumerate(COMMANDS):
        sfx = _suffix(command)
        pseudo = f"/proc/x{sfx}" if i % 2 == 0 else f"/sys/x{sfx}"  # a path on the kernel's file systems
        out += [
            (command, pseudo, "file system"),
            (command, f"/nonexistent/dir/x{sfx}", "the folder /nonexistent/dir does not exist"),
        ]
    # paths that exist: a kernel file (root can open it, writing fails only at the write) and a folder
    out += [("simulate", "/proc/version", "file system"), ("continuation", "FOLDER", "is a folder")]
    return out


@pytest.mark.parametrize("command, path, words", _cases(), ids=lambda v: str(v))
def test_an_unwritable_output_is_refused_in_one_line_before_any_computing(tmp_path, command, path, words):
    cache = tmp_path / "cache"
    path = str(tmp_path) if path == "FOLDER" else path
    p = cli(*COMMANDS[command], path, cache=cache)
    assert p.returncode == 2 and p.stdout == ""
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("airfoil-rom: error: ") and words in lines[0], p.stderr
    assert not cache.exists() or list(cache.iterdir()) == []  # no lattice basis was built


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write a file without write permission")
def test_a_read_only_file_is_refused(tmp_path):
    f = tmp_path / "ro.csv"
    f.write_text("keep me\n")
    f.chmod(0o444)
    p = cli(*COMMANDS["simulate"], str(f), cache=tmp_path / "cache")
    assert p.returncode == 2 and "cannot be written" in p.stderr
    assert f.read_text() == "keep me\n"


def test_csv_dash_writes_the_csv_to_stdout_and_the_summary_to_stderr(tmp_path):
    """simulate --csv - gives the same rows as --csv FILE (the same run), on stdout; no file
    named "-" is created."""
    args = ("simulate", "--tau-end", "10", "--json", "--csv")
    to_stdout = cli(*args, "-", cwd=tmp_path)
    assert to_stdout.returncode == 0, to_stdout.stderr
    assert not (tmp_path / "-").exists()
    f = tmp_path / "run.csv"
    to_file = cli(*args, str(f))
    assert to_stdout.stdout == f.read_text()
    rows = list(csv.reader(io.StringIO(to_stdout.stdout)))
    assert rows[0][:3] == ["tau", "h_over_b", "alpha_rad"] and len(rows) == 102
    summary = json.loads(to_stdout.stderr.strip().splitlines()[-1])
    assert summary["alpha_max_deg"] == json.loads(to_file.stdout)["alpha_max_deg"]


def test_continuation_csv_dash_writes_the_branch_to_stdout(tmp_path):
    p = cli(
        "continuation",
        "--freeplay-deg",
        "0",
        "--speed-ratio",
        "1.1",
        "--to",
        "1.05",
        "--csv",
        "-",
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(io.StringIO(p.stdout)))
    assert (
        rows
        and float(rows[0]["speed_ratio"]) == pytest.approx(1.1)
        and float(rows[-1]["speed_ratio"]) == pytest.approx(1.05)
    )
    assert "points in" in p.stderr and not (tmp_path / "-").exists()


def test_binary_statespace_output_cannot_go_to_stdout():
    p = cli("statespace", "--speed", "2", "--out", "-")
    assert p.returncode == 2 and "--out -" in p.stderr and len(p.stderr.strip().splitlines()) == 1
