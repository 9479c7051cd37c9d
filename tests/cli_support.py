"""The command line as a user runs it: ``python -m airfoil_rom.cli`` in a subprocess."""

from __future__ import annotations

import os
import subprocess
import sys


def run_cli(*args, env: dict | None = None, timeout: float = 300, cwd=None) -> subprocess.CompletedProcess:
    """Run the CLI with ``args`` (this environment updated by ``env``); assert that it printed no
    traceback; return the completed process."""
    p = subprocess.run(
        [sys.executable, "-m", "airfoil_rom.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=dict(os.environ, **(env or {})),
        cwd=cwd,
    )
    assert "Traceback" not in p.stderr, p.stderr
    return p
