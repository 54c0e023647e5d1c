"""Benchmark: single- and dual-command cycles over a 40 x 15 rack, shaped strategies, one core.

    python benchmarks/bench_cycles.py [--repeats N] [--sample N]
    python benchmarks/bench_cycles.py --cascade [--sample N]

The paper's crane in examples/rack_paper.toml (600 compartments), the
shaped strategies (unshaped, ZV, ZVD, EI, robust), single- and
dual-command cycles (16 x 12 pairs), one BLAS/OpenMP thread.  Reports the
median wall time of ``rack_cycles`` over the repeats and the number of
compartment moves it simulated, then times a direct loop of
:func:`stackercrane.response.hoisting.travel_while_hoisting` over a random
sample of the same moves (laden, I/O to a compartment, ZV) and prints the
speed ratio per move.

``--cascade`` (about a minute, not in the default run) times the ``cascade``
strategy instead: the batched closed loops of the rack's 40 travel
distances for one hoist (I/O to the top level, laden) against
:func:`~stackercrane.studies.warehouse.engine.closed_loop_leg` on a sample
of the same legs in the same run (the fork-ready times of both printed),
then ``rack_cycles`` of the whole rack, single and dual cycles.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from stackercrane import Crane, motion  # noqa: E402
from stackercrane.core.threads import blas_threads  # noqa: E402
from stackercrane.studies.warehouse import SHAPED, Rack, engine, rack_cycles  # noqa: E402
from stackercrane.studies.warehouse.strategies import Planner  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _option(argv: list[str], name: str, default: int) -> int:
    return int(argv[argv.index(name) + 1]) if name in argv else default


def cascade(argv: list[str]) -> int:
    """The cascade strategy: per-move cost batched and one leg at a time (module notes)."""
    from stackercrane.studies.warehouse.loop_engine import CascadeBatch
    from stackercrane.studies.warehouse.strategies import default_cascade

    sample = _option(argv, "--sample", 2)
    crane = Crane.from_toml(EXAMPLES / "paper_crane.toml")
    rack = Rack.from_toml(EXAMPLES / "rack_paper.toml", crane)
    nl, nc = rack.shape
    x0, h0 = (float(v) for v in rack.io)
    v, a, j = rack.hoist.as_tuple()
    top = float(rack.level_positions[-1])
    hoist = motion.point_to_point(top - h0, v_max=v, a_max=a, j_max=j, start=h0)
    dist = np.abs(rack.column_positions - x0)
    plan = Planner(crane, rack)
    loop = default_cascade(crane)
    with blas_threads(1):
        t0 = time.perf_counter()
        batch = CascadeBatch(crane, engine.mechanics(crane), loop)
        res = batch.run(hoist, [plan.base(float(d)) for d in dist], rack.tolerance)
        t_batch = time.perf_counter() - t0
        picks = np.linspace(0, dist.size - 1, sample).round().astype(int)
        legs = []
        t0 = time.perf_counter()
        for i in picks:
            leg = engine.closed_loop_leg(
                crane, plan.unshaped(float(dist[i])), hoist, loop, rack.tolerance
            )
            legs.append(leg)
        t_leg = (time.perf_counter() - t0) / max(sample, 1)
    print(f"{crane.name}, hoist {h0:g} -> {top:g} m laden, {dist.size} travel distances")
    print(
        f"batched cascade: {t_batch:.2f} s, {1e3 * t_batch / dist.size:.1f} ms per move "
        "(including the loop table of the hoist)"
    )
    print(
        f"closed_loop_leg, {sample} of the legs: {t_leg:.1f} s per move, "
        f"{t_leg * dist.size / t_batch:.0f} x the batch"
    )
    for i, leg in zip(picks, legs, strict=True):
        print(
            f"  {dist[i]:6.2f} m: fork ready {res.fork_ready[i]:.4f} s (batch), "
            f"{leg['fork_ready']:.2f} s (closed_loop_leg, 0.01 s samples)"
        )
    level_pairs, column_pairs = 16, 12
    moves = 4 * nl * nc + level_pairs * column_pairs
    with blas_threads(1):
        t0 = time.perf_counter()
        cyc = rack_cycles(
            crane,
            rack,
            ("cascade",),
            cycles=("single", "dual"),
            rigid=False,
            level_pairs=level_pairs,
            column_pairs=column_pairs,
        )
        t_rack = time.perf_counter() - t0
    print(
        f"rack_cycles, cascade, single and dual: {t_rack:.1f} s, {moves} moves, "
        f"{1e3 * t_rack / moves:.1f} ms per move; mean single cycle "
        f"{cyc.mean_single('cascade'):.3f} s"
    )
    return 0


def main(argv: list[str]) -> int:
    if "--cascade" in argv:
        return cascade(argv)
    repeats = _option(argv, "--repeats", 1)
    sample = _option(argv, "--sample", 6)
    crane = Crane.from_toml(EXAMPLES / "paper_crane.toml")
    rack = Rack.from_toml(EXAMPLES / "rack_paper.toml", crane)
    nl, nc = rack.shape
    level_pairs, column_pairs = 16, 12
    moves = (4 * nl * nc + level_pairs * column_pairs) * len(SHAPED)
    times = []
    with blas_threads(1):
        for _ in range(repeats):
            t0 = time.perf_counter()
            res = rack_cycles(
                crane,
                rack,
                SHAPED,
                cycles=("single", "dual"),
                rigid=False,
                level_pairs=level_pairs,
                column_pairs=column_pairs,
            )
            times.append(time.perf_counter() - t0)
    t_rack = statistics.median(times)
    print(f"{crane.name}, {rack.name}: {nc} x {nl} = {rack.size} compartments")
    print(
        f"rack_cycles, {len(SHAPED)} shaped strategies, single and dual: median {t_rack:.1f} s "
        f"over {repeats} run(s) ({', '.join(f'{t:.1f}' for t in times)}), "
        f"{moves} moves simulated, {1e3 * t_rack / moves:.2f} ms per move"
    )
    print(f"mean single cycle, zv: {res.mean_single('zv'):.3f} s")

    rng = np.random.default_rng(1)
    x0, h0 = (float(v) for v in rack.io)
    plan = Planner(crane, rack)
    v, a, j = rack.hoist.as_tuple()
    direct = []
    with blas_threads(1):
        for _ in range(sample):
            x = float(rack.column_positions[rng.integers(nc)])
            h = float(rack.level_positions[rng.integers(nl)])
            hoist = motion.point_to_point(h - h0, v_max=v, a_max=a, j_max=j, start=h0)
            travel = plan.profile("zv", x - x0, hoist)
            t0 = time.perf_counter()
            engine.reference_move(crane, travel, hoist)
            direct.append(time.perf_counter() - t0)
    per_move = statistics.median(direct)
    print(
        f"direct loop over travel_while_hoisting, {sample} sampled moves: median "
        f"{per_move:.3f} s per move; the whole rack so: about {per_move * moves / 60:.0f} min, "
        f"{per_move * moves / t_rack:.0f} x the batched engine"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
