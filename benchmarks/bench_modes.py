"""Benchmark: building the model and its modes, against SciPy's dense eigh.

Run:  python benchmarks/bench_modes.py

For each discretisation it reports the median time of
  * stackercrane: ``crane.model(h).modes()`` (model build + SVD modal analysis),
  * SciPy: ``scipy.linalg.eigh(S, M)`` on the same model's matrices (the
    matrices are formed outside the timed region, which favours SciPy),
and the relative error of the first flexible frequency of each against a
converged continuum reference (Hermite finite elements, tests/reference).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import scipy.linalg

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _timing import median_time
from stackercrane import Crane

from reference.crane_inputs import reference_frequencies


def main() -> None:
    crane = Crane().with_load_position(22.0)
    ref = reference_frequencies(crane, 1, elements_per_metre=8.0)[0]
    print(f"continuum reference f1 = {ref:.9f} Hz (load at 22 m)")
    header = (
        f"{'N_d':>5} {'stackercrane [ms]':>18} {'scipy eigh [ms]':>16} {'ratio':>7}"
        f" {'f1 error (ours)':>16} {'f1 error (eigh)':>16}"
    )
    print(header)
    for factor in (1, 4, 10, 20):
        elements = [4 * factor, 12 * factor, 30 * factor]
        model = crane.model(elements=elements)
        S, M = model.stiffness_matrix, model.mass_matrix
        repeat = 21 if factor < 10 else 5
        t_ours = median_time(lambda el=elements: crane.model(elements=el).modes(), repeat)
        t_scipy = median_time(lambda S=S, M=M: scipy.linalg.eigh(S, M), repeat)
        f_ours = model.modes(2).frequencies_hz[1]
        lam = scipy.linalg.eigh(S, M, eigvals_only=True)
        f_eigh = np.sqrt(abs(lam[1])) / (2 * np.pi)
        print(
            f"{model.dof:>5} {1e3 * t_ours:>18.3f} {1e3 * t_scipy:>16.3f}"
            f" {t_scipy / t_ours:>7.2f} {abs(f_ours - ref) / ref:>16.2e}"
            f" {abs(f_eigh - ref) / ref:>16.2e}"
        )
    print("(the f1 error of the discretisation itself falls as 1/N^2; eigh adds rounding error)")


if __name__ == "__main__":
    main()
