"""Modal analysis (section 3 of Hajdu & Gáspár), done so that it stays accurate.

The eigenproblem (λ² M + S) ψ = 0 (equation 5) of this model spans a huge
frequency range: the highest natural frequency grows like N², its square like
N⁴, and the stiffness matrix S in the paper's coordinates is assembled through
the inverse of the kinematic map, which adds further ill-conditioning.  A
dense ``eigh(S, M)`` has an absolute eigenvalue error of order
eps · λ_max, so the low modes -- the only ones that matter for mast sway --
lose accuracy long before N_d ≈ 1000.

Formulation used here
---------------------
In hinge coordinates (see :mod:`stackercrane.multibody`) the strain energy is
diagonal, ½ Σ S_k δ_k².  The rigid travel mode is removed exactly: for every
flexible mode the total momentum vanishes, so the frame displacement is
q_1 = -mᵀ J δ / m_total and the node displacements are q = J_c δ with the
mass-weighted column means removed from J (J[i, k] = max(z_i - h_k, 0)).
With y = S^{1/2} δ the flexible eigenproblem becomes

    Aᵀ A y = (1/α²) y,      A = Qᵀ M^{1/2} J S^{-1/2}

where the columns of Q (from a Householder reflector) are an orthonormal
basis of the complement of the rigid mode M^{1/2} 1, so QᵀM^{1/2}J equals
M^{1/2} J_c in that basis without any cancellation

(rows for the rotary inertia are appended to A when that option is on), so
the natural frequencies are α_j = 1 / σ_j, σ_j the singular values of A, and
the mass-normalised mode shapes are ψ_j = M^{-1/2} Q u_j with u_j the left
singular vectors.  The SVD gives σ_j to an absolute error eps · σ_max, i.e.
the *lowest* frequencies to full relative precision, and Ψᵀ M Ψ = I to
rounding for every mode; S is never formed.  The rigid mode is
ψ_0 = 1 / sqrt(m_total) at every node (equations 10-11 hold with α_0 = 0).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from scipy.linalg import svd

from .damping import RayleighDamping
from .validation import ParameterError, check_heights, check_integer

if TYPE_CHECKING:
    from .multibody import MultiBodyModel

__all__ = ["Modes", "compute_modes"]


@dataclass(frozen=True, eq=False)
class Modes:
    """Natural frequencies and mass-normalised mode shapes of a crane model.

    Mode 0 is the rigid travel mode (α_0 = 0); the rest are the flexible mast
    modes in ascending frequency.  Shapes are normalised so that Ψᵀ M Ψ = I
    and Ψᵀ S Ψ = Λ = diag(α_j²) (equations 10 and 11), and signed so that
    the mast-tip displacement of every flexible mode is positive.

    Attributes
    ----------
    omega : ndarray, shape (K,)
        Natural frequencies α_j in rad/s.
    shapes : ndarray, shape (N_d, K)
        Mode shapes Ψ at the generalised coordinates q, in 1/sqrt(kg).
    hinge_rotations : ndarray, shape (n, K)
        Relative hinge rotations of each mode in rad/sqrt(kg).
    hinge_heights : ndarray, shape (n,)
        Hinge heights in m (from the model).
    height : float
        Mast height in m.
    damping : RayleighDamping
        Rayleigh damping attached to the modes.
    """

    omega: np.ndarray
    shapes: np.ndarray
    hinge_rotations: np.ndarray
    hinge_heights: np.ndarray
    height: float
    damping: RayleighDamping

    @property
    def count(self) -> int:
        """Number of modes kept, the rigid mode included."""
        return self.omega.size

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Natural frequencies in Hz (0 for the rigid mode)."""
        return self.omega / (2.0 * np.pi)

    @property
    def rigid(self) -> np.ndarray:
        """Boolean mask of the rigid-body mode(s)."""
        mask = np.zeros(self.count, dtype=bool)
        mask[0] = True
        return mask

    @property
    def modal_damping(self) -> np.ndarray:
        """Modal damping coefficients 2 ζ_j α_j = a + b α_j² in 1/s (equation 21)."""
        return self.damping.modal_coefficients(self.omega, self.rigid)

    @property
    def damping_ratios(self) -> np.ndarray:
        """Damping ratios ζ_j (equation 22); the rigid mode has none (NaN)."""
        out = np.full(self.count, np.nan)
        out[1:] = self.damping.ratios(self.omega[1:])
        return out

    @property
    def periods(self) -> np.ndarray:
        """Natural periods in s (inf for the rigid mode)."""
        with np.errstate(divide="ignore"):
            return 2.0 * np.pi / self.omega

    def displacement(self, heights: object) -> np.ndarray:
        """Horizontal displacement of each mode at any ``heights`` (m) on the mast.

        Returns
        -------
        ndarray, shape (k, K)
            In 1/sqrt(kg) (mass-normalised shapes).
        """
        z = check_heights("heights", heights, self.height)
        influence = np.maximum(z[:, None] - self.hinge_heights[None, :], 0.0)
        return self.shapes[0][None, :] + influence @ self.hinge_rotations

    def inclination(self, heights: object) -> np.ndarray:
        """Mast inclination (displacement at the height minus at the foot) of each mode.

        Returns
        -------
        ndarray, shape (k, K)
            In 1/sqrt(kg).
        """
        z = check_heights("heights", heights, self.height)
        influence = np.maximum(z[:, None] - self.hinge_heights[None, :], 0.0)
        return influence @ self.hinge_rotations

    def modal_force(self, force: object) -> np.ndarray:
        """Modal excitation Φ = Ψᵀ F (equation 14) of a generalised force F in N.

        Parameters
        ----------
        force : array_like, shape (N_d,) or (N_d, m)

        Returns
        -------
        ndarray, shape (K,) or (K, m), in sqrt(kg)·m/s².
        """
        F = np.asarray(force, dtype=np.float64)
        if F.shape[0] != self.shapes.shape[0]:
            raise ParameterError(
                "force", f"must have N_d = {self.shapes.shape[0]} rows, got shape {F.shape}"
            )
        return self.shapes.T @ F

    def truncated(self, flexible: int) -> Modes:
        """The rigid mode plus the first ``flexible`` flexible modes (modal truncation)."""
        k = check_integer("flexible", flexible, 0)
        if k > self.count - 1:
            raise ParameterError("flexible", f"must be <= {self.count - 1} (modes available)", k)
        return replace(
            self,
            omega=self.omega[: k + 1],
            shapes=self.shapes[:, : k + 1],
            hinge_rotations=self.hinge_rotations[:, : k + 1],
        )

    def with_damping(self, damping: RayleighDamping) -> Modes:
        """The same modes with another Rayleigh damping."""
        if not isinstance(damping, RayleighDamping):
            raise ParameterError("damping", "must be a RayleighDamping", damping)
        return replace(self, damping=damping)


def _complement_basis_apply(u0: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Rows 1: of H X, H the Householder reflector with H u0 = ±e_1 (|u0| = 1).

    The rows returned are the coordinates of X in an orthonormal basis of the
    complement of u0, computed without cancellation.
    """
    v = u0.copy()
    v[0] += np.copysign(1.0, u0[0])
    HX = X - np.outer(v, (v @ X) / (v @ v) * 2.0)
    return HX[1:]


def _complement_basis(u0: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Map coordinates Y in that complement basis back: H [0; Y]."""
    v = u0.copy()
    v[0] += np.copysign(1.0, u0[0])
    Z = np.vstack((np.zeros((1, Y.shape[1])), Y))
    return Z - np.outer(v, (v @ Z) / (v @ v) * 2.0)


def flexibility_factor(model: MultiBodyModel) -> tuple[np.ndarray, np.ndarray]:
    """The matrix A whose singular values are 1/α_j of the flexible modes.

    The translational rows M^{1/2} J are expressed in an orthonormal basis of
    the complement of the rigid mode u_0 = sqrt(m / m_total) (which removes the
    rigid mode exactly, see module notes); rows for the rotary inertia follow
    when that option is on.

    Returns
    -------
    A : ndarray, shape (N_d - 1, n) or (N_d - 1 + n, n)
    u0 : ndarray, shape (N_d,)
        The rigid mode in mass-weighted coordinates.
    """
    m = model.node_masses
    J = model.node_influence
    u0 = np.sqrt(m / m.sum())
    inv_sqrt_s = 1.0 / np.sqrt(model.hinge_stiffness)
    A = _complement_basis_apply(u0, np.sqrt(m)[:, None] * J) * inv_sqrt_s[None, :]
    if model.rotary_inertia:
        n = model.hinge_heights.size
        rot = np.tril(np.ones((n, n)))  # θ_e = Σ_{k<=e} δ_k
        A_rot = (np.sqrt(model.element_rotary_inertia)[:, None] * rot) * inv_sqrt_s[None, :]
        A = np.vstack((A, A_rot))
    return A, u0


def compute_modes(
    model: MultiBodyModel, count: int | None = None, damping: RayleighDamping | None = None
) -> Modes:
    """Modal analysis of ``model`` (see the module notes for the method).

    Parameters
    ----------
    model : MultiBodyModel
    count : int, optional
        Modes to keep, rigid mode included, 1 <= count <= N_d (default N_d).
    damping : RayleighDamping, optional
        Default: the crane's specification.
    """
    nd = model.dof
    count = nd if count is None else check_integer("count", count, 1)
    if count > nd:
        raise ParameterError("count", f"must be <= N_d = {nd}", count)
    if damping is None:
        damping = model.damping()
    elif not isinstance(damping, RayleighDamping):
        raise ParameterError("damping", "must be a RayleighDamping", damping)

    m = model.node_masses
    A, u0 = flexibility_factor(model)
    U, sigma, Vt = svd(A, full_matrices=False, lapack_driver="gesdd", check_finite=False)
    k = count - 1
    U, sigma, Vt = U[: nd - 1, :k], sigma[:k], Vt[:k]
    omega_flex = 1.0 / sigma
    shapes_flex = _complement_basis(u0, U) / np.sqrt(m)[:, None]
    rot_flex = (Vt.T / np.sqrt(model.hinge_stiffness)[:, None]) / sigma[None, :]

    # sign: positive tip displacement
    tip = model.hinge_influence(np.array([model.height]))[0] @ rot_flex
    sign = np.where(tip < 0.0, -1.0, 1.0)
    shapes_flex = shapes_flex * sign
    rot_flex = rot_flex * sign

    n = model.hinge_heights.size
    omega = np.concatenate(([0.0], omega_flex))
    shapes = np.column_stack((np.full(nd, 1.0 / np.sqrt(m.sum())), shapes_flex))
    rotations = np.column_stack((np.zeros(n), rot_flex))
    return Modes(
        omega=omega,
        shapes=shapes,
        hinge_rotations=rotations,
        hinge_heights=model.hinge_heights,
        height=model.height,
        damping=damping,
    )
