"""Benchmark: the robust fastest move over a 40 x 15 rack, interpolated, with its measured error.

    python benchmarks/bench_fastest_rack.py [--samples N] [--workers N]

The paper's crane in examples/rack_paper.toml (600 compartments).  The
``fastest`` strategy needs one linear program per travel distance (laden and
empty); with ``fastest_samples`` it is computed exactly at that many
distances and every leg quantity is interpolated between them.  This script

1. computes the single-, dual- and FEM cycles of the fastest strategy (and
   the rigid mast) with ``fastest_samples=N`` on ``--workers`` local
   processes and reports the wall time and the cycle numbers;
2. computes the same cycles exactly (one linear program per travel distance)
   on the same processes, reports the wall time and the interpolation error
   of the cycle times and energies (per compartment and of the means).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from stackercrane import Crane  # noqa: E402
from stackercrane.studies.warehouse import Rack, rack_cycles  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _option(argv: list[str], name: str, default: int) -> int:
    return int(argv[argv.index(name) + 1]) if name in argv else default


def main(argv: list[str]) -> int:
    samples = _option(argv, "--samples", 13)
    workers = _option(argv, "--workers", 2)
    crane = Crane.from_toml(EXAMPLES / "paper_crane.toml")
    rack = Rack.from_toml(EXAMPLES / "rack_paper.toml", crane)
    nl, nc = rack.shape
    print(f"{crane.name}, {rack.name}: {nc} x {nl} = {rack.size} compartments")
    t0 = time.perf_counter()
    res = rack_cycles(
        crane,
        rack,
        ("fastest",),
        fastest_samples=samples,
        backend="processes",
        workers=workers,
    )
    t_interp = time.perf_counter() - t0
    s = res.summary()
    for name in ("fastest", "rigid"):
        row = s[name]
        print(
            f"{name:8s} single {row['mean_single_cycle_s']:.2f} s "
            f"({row['single_throughput_per_h']:.1f}/h), dual {row['mean_dual_cycle_s']:.1f} "
            f"± {row['mean_dual_cycle_ci_s']:.1f} s ({row['dual_throughput_per_h']:.1f}/h), "
            f"FEM {row['fem_single_cycle_s']:.2f} / {row['fem_double_cycle_s']:.2f} s, "
            f"{row['single_energy_kwh']:.4f} kWh/cycle, worst wait "
            f"{row['worst_fork_waiting_s']:.2f} s, sway "
            f"{row['sway_cost_throughput_per_h']:.2f}/h"
        )
    print(
        f"fastest_samples={samples}: {2 * samples} linear programs on {workers} processes, "
        f"{t_interp:.0f} s wall time for the whole rack (single, dual and FEM cycles)"
    )

    t0 = time.perf_counter()
    exact = rack_cycles(crane, rack, ("fastest",), backend="processes", workers=workers)
    t_exact = time.perf_counter() - t0
    e = exact.summary()["fastest"]
    print(
        f"exact (one linear program per travel distance, laden and empty): {t_exact:.0f} s "
        f"wall time on {workers} processes; single {e['mean_single_cycle_s']:.2f} s "
        f"({e['single_throughput_per_h']:.1f}/h), dual {e['mean_dual_cycle_s']:.1f} "
        f"± {e['mean_dual_cycle_ci_s']:.1f} s, FEM {e['fem_single_cycle_s']:.2f} / "
        f"{e['fem_double_cycle_s']:.2f} s, {e['single_energy_kwh']:.4f} kWh/cycle, "
        f"worst wait {e['worst_fork_waiting_s']:.2f} s, "
        f"sway {e['sway_cost_throughput_per_h']:.2f}/h"
    )
    got, want = res.single["fastest"], exact.single["fastest"]
    dt = got["time"] - want["time"]
    de = (got["energy"] - want["energy"]) / want["energy"]
    print(
        f"interpolation error (fastest_samples={samples} against exact): mean single cycle "
        f"{res.mean_single('fastest') - exact.mean_single('fastest'):+.4f} s; per compartment "
        f"largest {np.max(np.abs(dt)):.3f} s, RMS {np.sqrt(np.mean(dt**2)):.3f} s; energy per "
        f"cycle largest {np.max(np.abs(de)):.1e} relative; dual cycle "
        f"{s['fastest']['mean_dual_cycle_s'] - e['mean_dual_cycle_s']:+.3f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
