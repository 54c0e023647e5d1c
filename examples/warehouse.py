"""Throughput and energy per cycle of two cranes in their racks, and what sway costs.

    python examples/warehouse.py [--quick] [--fastest]

For the paper's crane in examples/rack_paper.toml (40 columns x 15 levels)
and the 30 m crane of examples/crane_30m.toml in examples/rack_30m.toml
(30 x 10): every compartment move simulated for each shaped travel strategy
(unshaped, ZV, ZVD, EI, robust), the cascaded drive loop (``cascade``, about
a minute of the run) and a rigid mast, composed into single-command
cycles (every compartment), dual-command cycles (Monte Carlo, 95 % interval)
and the FEM 9.851 cycles.  Prints one table per crane: cycle times (s),
cycles per hour, electrical energy per single-command cycle (kWh, and per
1,000 cycles), the longest fork wait (s) and the single-command cycles per
hour that sway costs against the rigid mast.  --quick uses a coarse sample of
each rack (every eighth column, three levels), a small Monte Carlo and the
shaped strategies only (for the tests).  --fastest adds the robust fastest
move (one linear program per travel distance, laden and empty, on two worker
processes: several minutes per crane).  Writes nothing.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

from stackercrane import Crane
from stackercrane.studies.warehouse import SHAPED, Rack, rack_cycles

HERE = Path(__file__).resolve().parent

CASES = (
    ("paper_crane.toml", "rack_paper.toml"),
    ("crane_30m.toml", "rack_30m.toml"),
)


def coarse(rack: Rack) -> Rack:
    """Every eighth column and the lowest, middle and highest level of ``rack``."""
    lv = rack.level_positions
    return replace(
        rack,
        column_positions=rack.column_positions[::8],
        level_positions=lv[[0, lv.size // 2, lv.size - 1]],
        name=f"{rack.name} (coarse sample)",
    )


def table(crane: Crane, rack: Rack, quick: bool, fastest: bool = False) -> str:
    pairs = {"level_pairs": 3, "column_pairs": 2} if quick else {}
    strategies = SHAPED if quick else (*SHAPED, "cascade")
    backend = {}
    if fastest:
        strategies = (*strategies, "fastest")
        backend = {"backend": "processes", "workers": 2}
    res = rack_cycles(crane, rack, strategies, **pairs, **backend)
    nl, nc = rack.shape
    lines = [
        f"{crane.name} in {rack.name}: {nc} x {nl} compartments, "
        f"handling {rack.pick_time:g} + {rack.drop_time:g} s, fork ±{1e3 * rack.tolerance:g} mm, "
        f"dual cycles over {res.samples} pairs",
        f"{'strategy':<9} {'single s':>9} {'1/h':>6} {'dual s':>14} {'1/h':>6} "
        f"{'FEM sgl s':>9} {'FEM dbl s':>9} {'kWh/cyc':>8} {'kWh/1000':>8} "
        f"{'wait s':>7} {'sway 1/h':>8}",
    ]
    for s, r in res.summary().items():
        dual = f"{r['mean_dual_cycle_s']:.1f} ± {r['mean_dual_cycle_ci_s']:.1f}"
        lines.append(
            f"{s:<9} {r['mean_single_cycle_s']:>9.2f} {r['single_throughput_per_h']:>6.1f} "
            f"{dual:>14} {r['dual_throughput_per_h']:>6.1f} "
            f"{r['fem_single_cycle_s']:>9.2f} {r['fem_double_cycle_s']:>9.2f} "
            f"{r['single_energy_kwh']:>8.4f} {r['single_energy_per_1000_kwh']:>8.1f} "
            f"{r['worst_fork_waiting_s']:>7.2f} {r['sway_cost_throughput_per_h']:>8.2f}"
        )
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    quick = "--quick" in argv
    fastest = "--fastest" in argv
    out = []
    for crane_file, rack_file in CASES:
        crane = Crane.from_toml(HERE / crane_file)
        rack = Rack.from_toml(HERE / rack_file, crane)
        out.append(table(crane, coarse(rack) if quick else rack, quick, fastest))
    print("\n\n".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
