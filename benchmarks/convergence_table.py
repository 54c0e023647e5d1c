"""Accuracy table: first four flexible frequencies of the paper's crane.

Run:  python benchmarks/convergence_table.py

Prints a Markdown table for the README with, at load positions 1, 22 and 44 m,
the frequencies of the default discretisation (N = 4, 12, 30; N_d = 48) and of
a refined one (N = 64, 192, 480; N_d = 738), each with its relative error
against the independent continuum reference (Euler-Bernoulli beam, Hermite
finite elements with consistent mass, tests/reference/beam_fe.py).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from stackercrane import Crane

from reference.crane_inputs import reference_frequencies

REFINED = (64, 192, 480)


def main() -> None:
    base = Crane()
    print("| load h_h | mode | continuum [Hz] | N_d = 48 [Hz] | error | N_d = 738 [Hz] | error |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for load in (1.0, 22.0, 44.0):
        crane = base.with_load_position(load)
        ref = reference_frequencies(crane, 4, elements_per_metre=8.0)
        coarse = crane.model().modes(5).frequencies_hz[1:]
        fine = crane.model(elements=REFINED).modes(5).frequencies_hz[1:]
        for j in range(4):
            print(
                f"| {load:g} m | {j + 1} | {ref[j]:.5f} | {coarse[j]:.5f} |"
                f" {(coarse[j] - ref[j]) / ref[j]:+.2e} | {fine[j]:.6f} |"
                f" {(fine[j] - ref[j]) / ref[j]:+.1e} |"
            )


if __name__ == "__main__":
    main()
