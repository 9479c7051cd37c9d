"""Endurance in the plain C host (``tests/c_host``): repeated two-FMU processes exit normally in
either load order, and instantiate/free cycles do not grow the resident memory. Both are slow
(``-m slow``, run by ``.ci/run``).
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from c_host_support import CC, DT, OK, cosim_script, run_host

pytest.importorskip("fmpy")

pytestmark = [pytest.mark.skipif(CC is None, reason="no C compiler (cc) to build the C FMI host")]


# -- exit status over repeated runs ---------------------------------------------------------

#: Runs per load order. The requirement is 0 abnormal exits in 200 runs in either order
#: (AIRFOIL_C_HOST_RUNS=200 runs that); one run takes 0.5-2 s here, so the default suite
#: runs 40 per order (~1-2 min for both) to stay within the CI budget. At the crash rate seen
#: before the fix (1 run in 5 to 1 in 8), 40 clean runs happen by chance with p < 0.5 %.
RUNS = int(os.environ.get("AIRFOIL_C_HOST_RUNS", "40"))


@pytest.mark.slow
@pytest.mark.parametrize(
    "order", [("airfoil", "controller"), ("controller", "airfoil")], ids=lambda o: "-first-".join(o)
)
def test_coupled_runs_exit_normally_every_time_in_either_load_order(
    order, c_host, c_airfoil, c_controller, c_host_env, tmp_path, U_L_built
):
    """Both FMUs loaded in ``order``, a coupled loop of 100 steps (Gauss-Seidel and Jacobi in
    turn), both freed, exit: every run must end with exit code 0 after its last line."""
    scripts = {
        s: cosim_script(c_airfoil, c_controller, s, 100, 1.1 * U_L_built, order) for s in ("gs", "jacobi")
    }
    abnormal, seconds = [], []
    for k in range(RUNS):
        r = run_host(
            c_host, ["quiet 1", *scripts["gs" if k % 2 == 0 else "jacobi"]], c_host_env, tmp_path, timeout=120
        )
        seconds.append(r.seconds)
        if not r.completed or len(r.crows) != 101:
            abnormal.append((k, r.returncode, r.stderr.strip()[-300:]))
    assert not abnormal, (
        f"{len(abnormal)} of {RUNS} runs ({' then '.join(order)}) ended abnormally "
        f"(run, exit code, stderr): {abnormal[:5]}; median run {np.median(seconds):.2f} s"
    )


# -- memory over instantiate/free cycles ----------------------------------------------------

CYCLES = 500
WARM_UP = 100
#: The bound on the RSS growth per instantiate/free cycle after the warm-up (least-squares
#: slope over cycles 100-500). One retained airfoil instance (its model arrays and Python
#: objects) costs ~120 kB: measured here as 120 kB per cycle while freed instances were kept.
#: With instances released the residual measured 1.9-2.9 kB per cycle (four runs; CPython and
#: pythonfmu bookkeeping). The bound, a tenth of one retained instance and 4x that residual,
#: catches any retained instance; over a 10^4-run sweep it allows at most 120 MB.
GROWTH_PER_CYCLE_KB = 12.0


@pytest.mark.slow
def test_instantiate_free_cycles_do_not_grow_the_resident_memory(c_host, c_airfoil, c_host_env, tmp_path):
    """500 cycles of instantiate, initialise, one step, terminate, free of the airfoil FMU; the
    host reads its own VmRSS (/proc/self/status) after each cycle."""
    script = [c_airfoil.load(0), "quiet 1", "rss", f"repeat {CYCLES}"]
    script += c_airfoil.start(0, 0, "cycle", logging=0)
    script += [f"step 0 0 {DT!r}", *c_airfoil.stop(0), "rss", "end"]
    r = run_host(c_host, script, c_host_env, tmp_path, timeout=900)
    assert r.completed, r.describe()
    assert not r.status or set(r.status.values()) == {OK}, {t: s for t, s in r.status.items() if s != OK}
    rss = np.array(r.rss_kb[1:], dtype=float)  # after each cycle
    assert rss.shape == (CYCLES,)
    k = np.arange(WARM_UP, CYCLES)
    slope = np.polyfit(k, rss[WARM_UP:], 1)[0]
    assert slope <= GROWTH_PER_CYCLE_KB, (
        f"RSS grows by {slope:.1f} kB per cycle (bound {GROWTH_PER_CYCLE_KB} kB): "
        f"{rss[0] / 1024:.1f} MB after 1 cycle, {rss[-1] / 1024:.1f} MB after {CYCLES}"
    )
