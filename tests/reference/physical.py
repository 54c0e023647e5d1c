"""The damped model's physical state space, built directly from M, D, S.

An independent reference for the library's modal computations: it uses only
the model's matrices (equation 17) and numpy, never the modes.

State x = [q̇; q] (equation 25), A = [[-M⁻¹D, -M⁻¹S], [I, 0]], input the
tractive force on q_1 (N).  Outputs, in this order: crane position q_1 (m),
crane velocity q̇_1 (m/s), then the mast inclination (m) at each height.

The assembled S has S·1 of rounding size instead of 0 (its entries reach
~1e10-1e12 N/m); over metres of travel that acts as a spurious spring.  With
``exact_null=True`` the residual r = S·1 is removed by a symmetric rank-2
correction of rounding size, restoring S·1 = 0.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def exact_null(S: np.ndarray, M: np.ndarray) -> np.ndarray:
    """S with S·1 = 0 restored (removes the rounding residual symmetrically)."""
    one = np.ones(S.shape[0])
    m = M @ one
    mt = m.sum()
    r = S @ one
    s = one @ r
    return S - np.outer(r, m) / mt - np.outer(m, r) / mt + np.outer(m, m) * s / mt**2


def physical_state_space(
    model,
    damping=None,
    heights: Sequence[float] = (45.0, 30.0, 15.0),
    *,
    exact_null_space: bool = True,
    position: bool = True,
    velocity: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of the physical state space of ``model``.

    Parameters
    ----------
    model : MultiBodyModel
    damping : RayleighDamping, optional
        Default: the model's own.
    heights : sequence of float
        Heights (m) of the inclination outputs.
    exact_null_space : bool
        Restore S·1 = 0 (see the module notes).
    position, velocity : bool
        Whether the crane position / velocity outputs come first.
    """
    n = model.dof
    M = model.mass_matrix
    S = model.stiffness_matrix
    if exact_null_space:
        S = exact_null(S, M)
    damping = model.damping() if damping is None else damping
    D = damping.matrix(M, S)
    Mi = np.linalg.inv(M)
    A = np.block([[-Mi @ D, -Mi @ S], [np.eye(n), np.zeros((n, n))]])
    B = np.concatenate((Mi @ model.force_vector(), np.zeros(n)))[:, None]
    e1 = np.eye(n)[:1]
    rows = []
    if position:
        rows.append(np.hstack((np.zeros((1, n)), e1)))
    if velocity:
        rows.append(np.hstack((e1, np.zeros((1, n)))))
    if len(heights):
        rows.append(np.hstack((np.zeros((len(heights), n)), model.inclination_operator(heights))))
    C = np.vstack(rows)
    return A, B, C, np.zeros((C.shape[0], 1))
