"""Moves between compartments, many at once: travel while hoisting on the drive-held frame.

The physics is that of :func:`stackercrane.response.hoisting.travel_while_hoisting`
(drive-held base, moving-mass terms, damping of the instantaneous system
with the carriage where it is): in the modal coordinates η of the mast
without the carriage,

    (I + m_c φφᵀ) η̈ + D(h) η̇ + Λ η = -(Γ + m_c φ) a - m_c φ (2ḣ φ'ᵀη̇ + (ḣ² φ'' + ḧ φ')ᵀ η),

linear in y = [η, η̇] with coefficients that depend on the hoist h(t) only:
ẏ = A(t) y + b(t) a(t).  Every move of a batch shares its hoist (the same
pair of levels) and differs in the travel acceleration a(t), so the state
of all moves is propagated together, one affine map per time step applied
to every move:

* **Exponential steps.**  On the uniform grid t_k = k δ (δ 1/8 of the
  period of the fastest retained mode, :data:`SAMPLES_PER_PERIOD`) the
  coefficients are frozen at the middle of each step and the step is exact
  for that frozen system with the input b a linear across the step
  (first-order hold): y_{k+1} = E_k y_k + δ(φ₁ - φ₂) b_k a_k + δ φ₂ b_{k+1} a_{k+1},
  E = e^{Aδ}, φ₁(X) = Σ X^j/(j+1)!, φ₂(X) = Σ X^j/(j+2)! (Taylor series on
  the state scaled by [ω η; η̇], with scaling and squaring by the doubling
  rules φ₁(2X) = (E φ₁ + φ₁)/2, φ₂(2X) = (E φ₂ + φ₁ + φ₂)/4).  The fast
  oscillation of the modes is integrated exactly whatever the step; what
  remains are the variation of A within a step (second order in δ, slow: the
  hoist) and the kinks of a(t) within a step (the hold).  The maps are
  computed once per hoist for all moves; once the hoist has stopped the
  system is time-invariant and the map is one constant matrix.
* **Exact ends.**  Each move ends exactly at its own motion end (the later of
  its travel's and the hoist's end) by one partial step from the last grid
  point; from there the system is time-invariant and unforced and the fork
  error decays in closed form: the free decay of the retained system with
  the carriage at rest at the end of the hoist, whose damping a M + b Λ is
  proportional in its modes (as for the residual sway of
  :mod:`stackercrane.response.hoisting`).
* **Fork-ready time.**  The fork may extend when the fork error stays within
  the tolerance for ever: the last exit of the decaying exponential sum from
  the band, proven for all moves at once (:func:`settling_times`, the
  algorithm of :func:`stackercrane.response.decay.decay_settling_time`
  vectorised across moves that share the decay's exponents, falling back to
  that function for any move the vectorised search cannot finish).

Measured against :func:`~stackercrane.response.hoisting.travel_while_hoisting`
(DOP853, rtol 1e-10, three modes) on the paper's crane and on a 30 m crane:
fork error and drive force within 2e-4 of their peaks at every sample, the
residual fork error within 1.4e-4 of the peak; against its samples every
0.5 ms the peak drive force within 1.6e-4, the RMS force within 5e-5 and the
motoring work within 2e-4 (relative).  With 16 samples per period every one
of these is below 5e-5, at twice the cost.

Travel inputs are :class:`Travel` objects (piecewise-cubic positions, exact
samples of a(t) and v(t) at any time), built from a
:class:`~stackercrane.motion.Profile` or as the convolution of a profile
with an input shaper's impulses (:meth:`Travel.shaped`) without building the
shaped Profile.

**Structural outputs** (:class:`LoadRows`, with ``mechanics(..., heights=)``,
the mast foot always): the bending moment, shear and stress at the heights,
the wheel loads, the lift margin and the traction utilisation of
:func:`stackercrane.structure.loads.moving_mass_signals`, rows on y and a
built per load position with the other outputs; their extremes over the
move and over its free decay up to the fork-ready time, the decay sampled on
the same step from each move's end as E^j y_end (exact at the samples).
Against the reference the moments, shears and wheel loads agree within
2.8e-4 of their peaks at every sample on the paper's crane and a 30 m crane.

The fork error of the drive-held frame is the mast's deflection at the
carriage height (the frame is on its target once the travel has ended):
e(t) = φ(h)ᵀη.  The drive force is the rate of change of the total momentum,
F = m a + (Γ + m_c φ)ᵀη̈ + m_c g, and the hoist's force along the mast
m_c (g₀ + ḧ) plus the vertical component of the guide force N ∂w/∂h.

Every call into :mod:`stackercrane.response` and :mod:`stackercrane.control`
of this sub-package is in this module (the section "calls into the lower
layers"), so that a rename there is a change here only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ...core.reprs import concise_repr
from ...core.validation import ParameterError

if TYPE_CHECKING:
    from ...crane.parameters import Crane
    from ...motion import Profile

__all__ = [
    "Mechanics",
    "MoveBatch",
    "Travel",
    "closed_loop_leg",
    "mechanics",
    "propagate",
    "settling_times",
]

#: grid points per period of the fastest retained mode
SAMPLES_PER_PERIOD = 8
#: largest time step, s
MAX_STEP = 0.02
#: modes of the mast without the carriage retained by default
DEFAULT_MODES = 3
#: steps propagated between two evaluations of the outputs
CHUNK = 1024
#: time resolution of the fork-ready time, s
RESOLUTION = 1e-5
#: candidate intervals per move kept while the settling proof refines
KEEP_CANDIDATES = 8


# ------------------------------------------------------------------ calls into the lower layers
def _bare_system(crane: Crane, modes: int):
    """(modes of the mast without the carriage, damping, carriage field, mass, model)."""
    from ...response.hoisting import CarriageField, mast_without_carriage

    bare = mast_without_carriage(crane)
    full = bare.modes(base="held")
    available = full.count - full.rigid_count
    if modes > available:
        raise ParameterError(
            "modes", f"must be <= {available} (modes of the mast without the carriage)", modes
        )
    md = full.truncated(modes) if modes < available else full
    shapes = np.asarray(md.shapes, dtype=np.float64)
    field = CarriageField.from_shapes(bare.node_heights, shapes)
    return md, bare.damping(), field, float(bare.total_mass), bare


def _load_rows(bare, shapes: np.ndarray, heights: np.ndarray, wheels: object) -> LoadRows:
    """The maps of :func:`stackercrane.structure.loads.moving_mass_signals` on η̈, a and a_c."""
    from ...structure.internal_forces import internal_forces
    from ...structure.wheel_loads import WheelLoads, wheel_load_maps

    z = np.asarray(heights, dtype=np.float64)
    forces = internal_forces(bare, z)
    m = np.asarray(bare.node_masses, dtype=np.float64)
    zn = np.asarray(bare.node_heights, dtype=np.float64)
    lever = np.clip(zn[None, :] - z[:, None], 0.0, None)
    lever[:, 0] = 0.0  # the frame is below every cut
    above = ((zn[None, :] > z[:, None]) & (np.arange(zn.size) > 0)[None, :]).astype(float)
    wm = wheel_load_maps(bare, WheelLoads.of(bare.crane) if wheels is None else wheels)
    w = wm.wheels
    L = w.wheelbase
    g = float(bare.gravity_acceleration)
    return LoadRows(
        heights=z,
        section_modulus=np.asarray(forces.section_modulus, dtype=np.float64),
        moment_modes=-(lever * m) @ shapes,
        moment_frame=-(lever * m).sum(axis=1),
        shear_modes=-(above * m) @ shapes,
        shear_frame=-(above * m).sum(axis=1),
        front_modes=wm.acceleration[0] @ shapes,
        front_frame=float(np.sum(wm.acceleration[0])),
        front_sway=wm.displacement[0] @ (shapes - shapes[:1]),
        wheelbase=L,
        lever_offset=float(w.mast_foot_height),
        gravity=g,
        static_front=float(wm.static[0]),
        static_rear=float(wm.static[1]),
        mast_offset=float(w.mast_offset),
        friction=float(w.friction_coefficient),
        drive=np.asarray(wm.drive_rows, dtype=np.float64),
    )


def _lift(hoist: Profile):
    from ...response.hoisting import PiecewiseCubic

    return PiecewiseCubic.from_profile(hoist)


def _settling_time(omega, damping, weights, state, velocity, tolerance: float) -> float:
    from ...response.decay import free_response_settling_time

    return free_response_settling_time(
        omega, damping, weights, state, velocity, tolerance, resolution=RESOLUTION
    )


def _free_maximum(omega, damping, weights, state, velocity) -> np.ndarray:
    from ...response.decay import free_response_maximum

    return free_response_maximum(omega, damping, weights, state, velocity)


def reference_move(crane: Crane, travel: Profile, hoist: Profile, **options: object):
    """The same move by :func:`stackercrane.response.hoisting.travel_while_hoisting`."""
    from ...response.hoisting import travel_while_hoisting

    return travel_while_hoisting(crane, travel, hoist, **options)


def fastest_profile(models, distance: float, limits, tolerance: float, heights):
    """The robust fastest move of :func:`stackercrane.control.fastest.fastest_move`.

    Without its lower bound (``relaxation_bound=False``): the bound does not
    change the profile and costs about nine tenths of the time.
    """
    from ...control.fastest import fastest_move

    return fastest_move(
        models, distance, limits, tolerance, heights, relaxation_bound=False
    ).profile


def cascade_loop(position_gain: float, kp: float, ki: float):
    """A continuous :class:`stackercrane.control.closedloop.CascadeLoop` (gains in SI units)."""
    from ...control.closedloop import CascadeLoop

    return CascadeLoop(position_gain=position_gain, kp=kp, ki=ki)


def is_linear_cascade(controller: object) -> bool:
    """Whether ``controller`` is a continuous CascadeLoop without force limit."""
    from ...control.closedloop import CascadeLoop

    return isinstance(controller, CascadeLoop) and controller.linear


def closed_loop_move(crane: Crane, travel: Profile, hoist: Profile, controller, **options):
    """The move under a drive loop by :func:`stackercrane.control.varying.closed_loop_hoisting`."""
    from ...control.varying import closed_loop_hoisting

    return closed_loop_hoisting(crane, travel, hoist, controller=controller, **options)


def loop_table_positions(lo: float, hi: float) -> np.ndarray:
    """Load positions (m) at which ``closed_loop_hoisting`` tabulates a drive loop over [lo, hi]."""
    from ...control.varying import DEFAULT_SCHEDULING_STEP, _table_positions

    return _table_positions(float(lo), float(hi), DEFAULT_SCHEDULING_STEP, np.zeros(0))


def held_zero_modes(frame_entries: np.ndarray, omega: np.ndarray):
    """Held modes of a free modal model (:func:`~stackercrane.control.feedforward.held_zero_modes`).

    Returns the held frequencies (rad/s) and shapes in the free modal coordinates.
    """
    from ...control.feedforward import held_zero_modes as held

    return held(frame_entries, omega)


def reference_feedforward(modes, profile: Profile, time: np.ndarray):
    """The feedforward of :func:`stackercrane.control.feedforward.feedforward` at ``time`` (s)."""
    from ...control.feedforward import feedforward

    return feedforward(modes, profile, time=time, heights=[modes.height])


def decay_settling(lam: np.ndarray, coef: np.ndarray, tolerance: float, error: float) -> float:
    """The proven last exit of an exponential sum from the band ±``tolerance``, s.

    :func:`~stackercrane.response.decay.decay_settling_time` with the coefficients' error
    bound ``error`` (unit of the sum).
    """
    from ...response.decay import decay_settling_time

    return decay_settling_time(lam, coef, tolerance, error=error, resolution=RESOLUTION)


# ------------------------------------------------------------------ travel inputs
@dataclass(frozen=True, eq=False)
class Travel:
    """A travel x(t) of the frame: a piecewise cubic in time, at rest outside (SI units).

    Attributes
    ----------
    breakpoints : ndarray, shape (S + 1,)
        Strictly increasing times, s (empty: no travel).
    coefficients : ndarray, shape (4, S)
        Per segment, in the local time τ = t - t_k: position
        c0 τ³ + c1 τ² + c2 τ + c3 (m), the layout of
        :attr:`stackercrane.motion.Profile.coefficients`.
    """

    breakpoints: np.ndarray
    coefficients: np.ndarray

    def __repr__(self) -> str:
        return concise_repr(self, "breakpoints")

    @classmethod
    def none(cls) -> Travel:
        """No travel (distance 0)."""
        return cls(np.zeros(0), np.zeros((4, 0)))

    @classmethod
    def from_profile(cls, profile: Profile | None) -> Travel:
        """The travel of a :class:`~stackercrane.motion.Profile` (None: no travel)."""
        if profile is None or profile.n_segments == 0:
            return cls.none()
        return cls(
            np.asarray(profile.breakpoints, dtype=np.float64).copy(),
            np.asarray(profile.coefficients, dtype=np.float64).copy(),
        )

    @property
    def moves(self) -> bool:
        """Whether there is any travel."""
        return self.breakpoints.size > 1

    @property
    def end_time(self) -> float:
        """End of the travel, s (0 without travel)."""
        return float(self.breakpoints[-1]) if self.moves else 0.0

    def evaluate(self, t: object) -> np.ndarray:
        """Position (m), velocity (m/s), acceleration (m/s²) and jerk (m/s³) at ``t``, (4, n).

        Before the first breakpoint the frame rests at the start position, from
        the last on at the end position.
        """
        tt = np.atleast_1d(np.asarray(t, dtype=np.float64))
        out = np.zeros((4, tt.size))
        if not self.moves:
            return out
        b, c = self.breakpoints, self.coefficients
        n = c.shape[1]
        k = np.searchsorted(b, tt, side="right") - 1
        inside = (k >= 0) & (k < n)
        kk = np.clip(k, 0, n - 1)
        tau = np.where(inside, tt - b[kk], 0.0)
        c0, c1, c2, c3 = c[0, kk], c[1, kk], c[2, kk], c[3, kk]
        out[0] = np.where(inside, ((c0 * tau + c1) * tau + c2) * tau + c3, 0.0)
        out[1] = np.where(inside, (3.0 * c0 * tau + 2.0 * c1) * tau + c2, 0.0)
        out[2] = np.where(inside, 6.0 * c0 * tau + 2.0 * c1, 0.0)
        out[3] = np.where(inside, 6.0 * c0, 0.0)
        last = c[:, -1]
        h = b[-1] - b[-2]
        p_end = ((last[0] * h + last[1]) * h + last[2]) * h + last[3]
        out[0] = np.where(k >= n, p_end, np.where(k < 0, c[3, 0], out[0]))
        return out

    def shaped(self, times: object, amplitudes: object) -> Travel:
        """The travel convolved with impulses (``times`` in s >= 0, ``amplitudes`` summing to 1).

        x_s(t) = Σ_i A_i x(t - t_i): the profile of
        :meth:`stackercrane.motion.Profile.shaped`, built on the union of the
        shifted breakpoints without making the Profile.
        """
        if not self.moves:
            return self
        ti = np.asarray(times, dtype=np.float64).ravel()
        ai = np.asarray(amplitudes, dtype=np.float64).ravel()
        knots = np.unique((ti[:, None] + self.breakpoints[None, :]).ravel())
        # each merged segment read at its middle (a knot shifted back by τ_i may round
        # to either side of the base's breakpoint), then expanded about its start
        mid = 0.5 * (knots[:-1] + knots[1:])
        vals = self.evaluate((mid[None, :] - ti[:, None]).ravel()).reshape(4, ti.size, -1)
        p, v, a, j = (np.einsum("i,in->n", ai, vals[r]) for r in range(4))
        dl = mid - knots[:-1]
        a0 = a - j * dl
        v0 = v - a * dl + 0.5 * j * dl**2
        p0 = p - v * dl + 0.5 * a * dl**2 - j * dl**3 / 6.0
        coef = np.vstack((j / 6.0, a0 / 2.0, v0, p0))
        return Travel(knots, coef)

    def kinematics(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(acceleration m/s², velocity m/s) at the times ``t`` (zero outside the travel)."""
        tt = np.atleast_1d(np.asarray(t, dtype=np.float64))
        if not self.moves:
            return np.zeros(tt.size), np.zeros(tt.size)
        b, c = self.breakpoints, self.coefficients
        k = np.searchsorted(b, tt, side="right") - 1
        inside = (k >= 0) & (k < c.shape[1])
        k = np.where(inside, k, 0)
        tau = np.where(inside, tt - b[k], 0.0)
        c0, c1, c2 = c[0, k] * inside, c[1, k] * inside, c[2, k] * inside
        return 6.0 * c0 * tau + 2.0 * c1, (3.0 * c0 * tau + 2.0 * c1) * tau + c2


def _travel(item: object) -> Travel:
    if isinstance(item, Travel):
        return item
    return Travel.from_profile(item)  # type: ignore[arg-type]


# ------------------------------------------------------------------ mechanics
@dataclass(frozen=True, eq=False)
class LoadRows:
    """The structural outputs' maps of one crane (moving-mass model, SI units).

    The d'Alembert free body of :func:`stackercrane.structure.loads.moving_mass_signals`
    with the node accelerations q̈ = Ψ η̈ + a 1 of the drive-held frame and the
    carriage (mass m_c, absolute horizontal acceleration a_c) at h:

        M(z) = moment_modesᵀη̈ + moment_frame a - [h > z] m_c a_c (h - z),
        V(z) = shear_modesᵀη̈ + shear_frame a - [h > z] m_c a_c,
        N_front = N_front,0 + front_modesᵀη̈ + front_frame a + front_swayᵀη
                  + (-m_c (y_foot + h) a_c + g m_c φ(h)ᵀη) / L,

    N_rear = N_front,0 + N_rear,0 - N_front (their sum is the weight).

    Attributes
    ----------
    heights : ndarray, shape (k,)
        Heights of the internal forces, m (the mast foot first).
    section_modulus : ndarray, shape (k,)
        Elastic section modulus there, m³ (nan where a section has none).
    moment_modes, shear_modes : ndarray, shape (k, K)
        N·m and N per unit modal acceleration.
    moment_frame, shear_frame : ndarray, shape (k,)
        N·m and N per m/s² of frame acceleration.
    front_modes : ndarray, shape (K,)
        Front wheel load per unit modal acceleration.
    front_frame : float
        Front wheel load per m/s² of frame acceleration, N s²/m.
    front_sway : ndarray, shape (K,)
        Front wheel load per modal coordinate (the weights' shift), N.
    wheelbase, lever_offset : float
        L and the mast foot's height above the rail, m.
    gravity : float
        g, m/s².
    static_front, static_rear : float
        Static wheel loads of the mast without the carriage, N.
    mast_offset : float
        e, m.
    friction : float
        μ of the drive wheels.
    drive : ndarray, shape (2,)
        Weights of (front, rear) in the driven wheel load.
    """

    heights: np.ndarray
    section_modulus: np.ndarray
    moment_modes: np.ndarray
    moment_frame: np.ndarray
    shear_modes: np.ndarray
    shear_frame: np.ndarray
    front_modes: np.ndarray
    front_frame: float
    front_sway: np.ndarray
    wheelbase: float
    lever_offset: float
    gravity: float
    static_front: float
    static_rear: float
    mast_offset: float
    friction: float
    drive: np.ndarray

    def __repr__(self) -> str:
        return concise_repr(self, "heights", "friction")

    @property
    def count(self) -> int:
        """Heights k of the internal forces."""
        return int(self.heights.size)

    def static(self, mc: float) -> tuple[float, float]:
        """Static (front, rear) wheel loads with the carriage of mass ``mc`` (kg) on, N."""
        g, L = self.gravity, self.wheelbase
        shift = g * mc * self.mast_offset / L
        return (
            self.static_front + 0.5 * g * mc + shift,
            self.static_rear + 0.5 * g * mc - shift,
        )


@dataclass(frozen=True, eq=False)
class Mechanics:
    """Modal data of one crane (with or without its payload) for the propagation (SI units).

    Attributes
    ----------
    omega : ndarray, shape (K,)
        Natural frequencies of the retained held modes of the mast without
        the carriage, rad/s.
    gamma : ndarray, shape (K,)
        Their participation Γ = ψᵀ M 1, sqrt(kg).
    field : CarriageField
        The modes' smooth displacement field at the carriage.
    mc : float
        Moving mass of the carriage with its payload, kg.
    m_bare : float
        Total mass without the carriage, kg.
    a_mass, b_stiff : float
        Rayleigh coefficients a (1/s) and b (s).
    gravity : float
        m/s².
    loads : LoadRows or None
        The structural outputs (None: none).
    """

    omega: np.ndarray
    gamma: np.ndarray
    field: object
    mc: float
    m_bare: float
    a_mass: float
    b_stiff: float
    gravity: float
    loads: LoadRows | None = None

    def __repr__(self) -> str:
        return concise_repr(self, "omega", "mc", "m_bare")

    @property
    def lam(self) -> np.ndarray:
        return self.omega**2

    @property
    def omega_max(self) -> float:
        return float(np.max(self.omega))

    @property
    def step(self) -> float:
        """Grid step δ in s: 1/:data:`SAMPLES_PER_PERIOD` of the fastest mode's period."""
        return min(2.0 * math.pi / (SAMPLES_PER_PERIOD * self.omega_max), MAX_STEP)

    def coefficients(
        self, h: np.ndarray, hd: np.ndarray, hdd: np.ndarray, loads: bool = True
    ) -> dict:
        """Per load position: A (n, 2K, 2K), b (n, 2K) of ẏ = A y + b a, and output rows.

        Output rows (each (n, 2K) acting on y, plus (n,) acting on a): the fork
        error φᵀη, the drive force F, the carriage's horizontal acceleration
        a_c and the deflection slope φ'ᵀη at the carriage; with :attr:`loads`
        (and ``loads``) ``load_y`` (n, 2k + 1, 2K) and ``load_a`` (n, 2k + 1):
        M(z), V(z) and N_front - N_front,0 (:class:`LoadRows`).
        """
        K = self.omega.size
        P = self.field.evaluate(h)  # (3, n, K)
        phi, d1, d2 = P[0], P[1], P[2]
        mc = self.mc
        n = h.size
        pp = np.einsum("nk,nk->n", phi, phi)
        cf = mc / (1.0 + mc * pp)
        Minv = np.eye(K)[None] - cf[:, None, None] * phi[:, :, None] * phi[:, None, :]
        g_eta = (hd**2)[:, None] * d2 + hdd[:, None] * d1  # g = g_etaᵀη + g_etadᵀη̇
        g_etad = 2.0 * hd[:, None] * d1
        idx = np.arange(K)
        C_eta = mc * phi[:, :, None] * g_eta[:, None, :]
        C_eta[:, idx, idx] += self.lam
        a_m = self.a_mass
        C_etad = (a_m * mc) * phi[:, :, None] * phi[:, None, :]
        C_etad += mc * phi[:, :, None] * g_etad[:, None, :]
        C_etad[:, idx, idx] += self.b_stiff * self.lam + a_m
        bvec = self.gamma[None, :] + mc * phi  # (n, K)
        A = np.zeros((n, 2 * K, 2 * K))
        A[:, idx, K + idx] = 1.0
        A[:, K:, :K] = -Minv @ C_eta
        A[:, K:, K:] = -Minv @ C_etad
        b = np.zeros((n, 2 * K))
        b[:, K:] = -np.einsum("nij,nj->ni", Minv, bvec)
        acc_y = A[:, K:, :]  # η̈ = acc_y y + acc_a a
        acc_a = b[:, K:]
        g_y = np.concatenate((g_eta, g_etad), axis=1)
        force_y = np.einsum("nk,nkj->nj", bvec, acc_y) + mc * g_y
        force_a = (self.m_bare + mc) + np.einsum("nk,nk->n", bvec, acc_a)
        ac_y = np.einsum("nk,nkj->nj", phi, acc_y) + g_y
        ac_a = 1.0 + np.einsum("nk,nk->n", phi, acc_a)
        zeros = np.zeros((n, K))
        out = {
            "A": A,
            "b": b,
            "fork_y": np.concatenate((phi, zeros), axis=1),
            "force_y": force_y,
            "force_a": force_a,
            "ac_y": ac_y,
            "ac_a": ac_a,
            "slope_y": np.concatenate((d1, zeros), axis=1),
        }
        if loads and self.loads is not None:
            out["load_y"], out["load_a"] = self._load_coefficients(h, out, acc_y, acc_a)
        return out

    def _load_coefficients(self, h, co: dict, acc_y, acc_a) -> tuple[np.ndarray, np.ndarray]:
        """Rows (n, 2k + 1, 2K) on y and (n, 2k + 1) on a of M(z), V(z), N_front - N_front,0."""
        lr = self.loads
        mc = self.mc
        on = h[:, None] > lr.heights[None, :]  # (n, k) the carriage above the cut
        arm = np.where(on, mc * (h[:, None] - lr.heights[None, :]), 0.0)
        onm = np.where(on, mc, 0.0)
        ac_y, ac_a = co["ac_y"], co["ac_a"]
        mom_y = np.matmul(lr.moment_modes, acc_y) - arm[:, :, None] * ac_y[:, None]
        mom_a = acc_a @ lr.moment_modes.T + lr.moment_frame[None] - arm * ac_a[:, None]
        sh_y = np.matmul(lr.shear_modes, acc_y) - onm[:, :, None] * ac_y[:, None]
        sh_a = acc_a @ lr.shear_modes.T + lr.shear_frame[None] - onm * ac_a[:, None]
        lever = mc * (lr.lever_offset + h) / lr.wheelbase  # (n,)
        K = self.omega.size
        sway = np.concatenate((lr.front_sway, np.zeros(K)))
        fr_y = np.einsum("k,nkm->nm", lr.front_modes, acc_y) + sway[None]
        fr_y += -lever[:, None] * ac_y + (lr.gravity * mc / lr.wheelbase) * co["fork_y"]
        fr_a = acc_a @ lr.front_modes + lr.front_frame - lever * ac_a
        rows_y = np.concatenate((mom_y, sh_y, fr_y[:, None]), axis=1)
        rows_a = np.concatenate((mom_a, sh_a, fr_a[:, None]), axis=1)
        return rows_y, rows_a

    def final_modes(self, h_end: float):
        """Free decay with the carriage at rest at ``h_end`` (m): modes of (Λ, I + m_c φφᵀ).

        Returns ω (rad/s), the modal damping c = a + b ω² (1/s, the Rayleigh
        damping a M + b Λ is proportional in these modes), the fork error's
        weights (m per modal unit) and the map T = Vᵀ M from η to the modal
        coordinates.
        """
        from scipy.linalg import eigh

        phi = self.field.scalar(float(h_end))[0]
        M = np.eye(self.omega.size) + self.mc * np.outer(phi, phi)
        w2, V = eigh(np.diag(self.lam), M)
        omega = np.sqrt(np.maximum(w2, 0.0))
        return omega, self.a_mass + self.b_stiff * w2, phi @ V, V.T @ M


def mechanics(
    crane: Crane,
    modes: int = DEFAULT_MODES,
    heights: object = (0.0,),
    wheels: object = None,
) -> Mechanics:
    """Modal data of ``crane`` (the carriage mass m_lc + m_p is its moving mass).

    Parameters
    ----------
    crane : Crane
    modes : int
        Modes of the mast without the carriage retained.
    heights : sequence of float or None
        Heights of the internal forces in m (default the mast foot; the foot
        is put first if missing); None: no structural outputs.
    wheels : WheelLoads, optional
        Wheel geometry and adhesion (default the crane's ``[bottom_frame]``).
    """
    md, damping, field, m_bare, bare = _bare_system(crane, int(modes))
    loads = None
    if heights is not None:
        from ...core.signals import check_distinct_heights
        from ...core.validation import check_heights

        given = np.size(heights) > 0 if not isinstance(heights, str) else True
        z = check_heights("heights", heights, float(crane.height)) if given else np.zeros(0)
        z = np.unique(np.concatenate(([0.0], np.asarray(z, dtype=np.float64))))
        check_distinct_heights("heights", z)
        shapes = np.asarray(md.shapes, dtype=np.float64)
        loads = _load_rows(bare, shapes, z, wheels)
    return Mechanics(
        omega=np.asarray(md.omega, dtype=np.float64),
        gamma=np.asarray(md.participation, dtype=np.float64),
        field=field,
        mc=float(crane.lifting_carriage.total_mass),
        m_bare=m_bare,
        a_mass=float(damping.a),
        b_stiff=float(damping.b),
        gravity=float(crane.model_options.gravity_acceleration),
        loads=loads,
    )


# ------------------------------------------------------------------ exponential steps
def _phi_functions(X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """e^X, φ₁(X), φ₂(X) for a batch of matrices X (n, m, m), to rounding (module notes)."""
    m = X.shape[-1]
    norm = float(np.max(np.sum(np.abs(X), axis=-2), initial=0.0))
    s = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    Xs = X / 2.0**s
    # Taylor series of φ₂ up to X^q (remainder below 1e-16 for ||Xs|| <= 1/2), then
    # φ₁ = I + X φ₂ and e^X = I + X φ₁
    q = 12
    eye = np.broadcast_to(np.eye(m), X.shape)
    P2 = eye / math.factorial(q + 2)
    for k in range(q - 1, -1, -1):
        P2 = Xs @ P2 + eye / math.factorial(k + 2)
    P1 = eye + Xs @ P2
    E = eye + Xs @ P1
    for _ in range(s):
        P2 = 0.25 * (E @ P2 + P1 + P2)
        P1 = 0.5 * (E @ P1 + P1)
        E = E @ E
    return E, P1, P2


def _step_maps(mech: Mechanics, co_mid: dict, b0: np.ndarray, b1: np.ndarray, d):
    """Maps y ← E y + u0 a0 + u1 a1 of steps of length d with A frozen at their middles.

    ``b0``, ``b1`` are the input vectors at the steps' two ends; returns E
    (n, m, m), u0 and u1 (n, m), in the unscaled state y = [η; η̇].
    """
    K = mech.omega.size
    sc = np.concatenate((mech.omega, np.ones(K)))  # z = S y, S = diag(ω, 1)
    d = np.broadcast_to(np.asarray(d, dtype=np.float64), (co_mid["A"].shape[0],))
    X = co_mid["A"] * (sc[:, None] / sc[None, :])[None] * d[:, None, None]
    E, P1, P2 = _phi_functions(X)
    u0 = d[:, None] * np.einsum("nij,nj->ni", P1 - P2, b0 * sc[None])
    u1 = d[:, None] * np.einsum("nij,nj->ni", P2, b1 * sc[None])
    E = E * (sc[None, :] / sc[:, None])[None]
    return E, u0 / sc[None], u1 / sc[None]


# ------------------------------------------------------------------ settling proof
def _exponential_terms(omega, c, weights, e, ed):
    """Exponents λ (T,) and coefficients (N, T) of the fork error Re Σ a e^{λt}, or None.

    Per mode: underdamped, λ = -σ + iω_d and a = w (e - i (ė + σ e)/ω_d);
    overdamped, two real exponentials.  None when a mode is within 1e-9 of
    critical damping (the two-term form is singular there).
    """
    sigma = 0.5 * c
    disc = (sigma - omega) * (sigma + omega)
    if np.any(np.abs(disc) <= 1e-9 * omega**2):
        return None
    lam, coef = [], []
    for i in range(omega.size):
        w, s = float(omega[i]), float(sigma[i])
        ei, edi = e[:, i], ed[:, i]
        if disc[i] < 0.0:
            wd = math.sqrt(-disc[i])
            lam.append(complex(-s, wd))
            coef.append(weights[i] * (ei - 1j * (edi + s * ei) / wd))
        else:
            mu = math.sqrt(disc[i])
            l1, l2 = -w * w / (s + mu), -(s + mu)
            c1 = (edi - l2 * ei) / (l1 - l2)
            lam += [complex(l1), complex(l2)]
            coef += [weights[i] * c1 + 0j, weights[i] * (ei - c1) + 0j]
    return np.array(lam), np.stack(coef, axis=1)


def settling_times(
    lam: np.ndarray, coef: np.ndarray, tolerance: float, *, resolution: float = RESOLUTION
) -> tuple[np.ndarray, np.ndarray]:
    """The last exit of |Re Σ_i a_ri e^{λ_i t}| from the band ±``tolerance``, per row r.

    The search of :func:`stackercrane.response.decay.decay_settling_time` for
    many rows sharing the exponents λ (all of them decaying): the envelope
    Σ_i |a_ri| e^{-σ_i t} bounds the sum, so nothing exceeds the tolerance
    after the envelope's time t_env; before, the sum is sampled backwards
    from t_env in windows (16 points per period of the fastest term) and an
    interval may exceed the tolerance only where the larger sample plus
    Δ²/8 sup|y''| (plus the amplitude of the terms left out, at most 1e-3 of
    the tolerance) exceeds it; the last such interval is subdivided by 16
    down to ``resolution``.  The time returned is a proven upper bound of the
    last exceedance and at most ``resolution`` above it.

    Returns
    -------
    times : ndarray, shape (N,)
        s from t = 0 (0 when the sum never leaves the band).
    done : ndarray of bool, shape (N,)
        False for rows whose last candidate interval refined to nothing (the
        search would have to step back): their time is left to the caller
        (:func:`stackercrane.response.decay.decay_settling_time`).
    """
    tol = float(tolerance)
    lam = np.asarray(lam, dtype=np.complex128)
    coef = np.asarray(coef, dtype=np.complex128)
    N = coef.shape[0]
    out = np.zeros(N)
    done = np.ones(N, dtype=bool)
    rate = -lam.real
    if N == 0:
        return out, done
    if np.any(rate <= 0.0):
        raise ParameterError(
            "tolerance", "is never proven to be reached: the mast does not settle (no damping?)"
        )
    amp = np.abs(coef)
    # terms bounded by their amplitude, as decay_settling_time: the smallest,
    # summing to at most 1e-3 of the tolerance in every row
    order = np.argsort(amp.max(axis=0))
    cum = np.cumsum(amp[:, order], axis=1).max(axis=0)
    drop = np.zeros(lam.size, dtype=bool)
    drop[order[cum <= 1e-3 * tol]] = True
    eps = np.sum(amp[:, drop], axis=1)
    keep = ~drop
    L, C, A = lam[keep], coef[:, keep], amp[:, keep]
    r = rate[keep]
    lam2 = np.abs(L) ** 2
    active = np.flatnonzero(amp.sum(axis=1) > tol)
    if active.size == 0 or L.size == 0:
        return out, done
    # envelope time: bisection, all rows at once
    lo = np.zeros(active.size)
    hi = np.full(active.size, 1.0 / float(np.min(r)))

    def envelope(t: np.ndarray) -> np.ndarray:
        return np.einsum("ri,ri->r", amp[active], np.exp(-t[:, None] * rate[None, :]))

    for _ in range(64):
        big = envelope(hi) > tol
        if not np.any(big):
            break
        hi = np.where(big, 2.0 * hi, hi)
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        over = envelope(mid) > tol
        lo, hi = np.where(over, mid, lo), np.where(over, hi, mid)
        if np.max(hi - lo) <= resolution:
            break
    t_env = hi
    freq = np.abs(L.imag)
    step = 2.0 * math.pi / (float(freq.max()) * 16.0) if np.any(freq > 0) else 1.0 / 64.0
    slow = float(np.min(freq[freq > 0])) if np.any(freq > 0) else float(np.min(r))
    window = max(8, math.ceil((2.0 * math.pi / slow) / step))

    def bound(rows: np.ndarray, t0: np.ndarray, h: float) -> np.ndarray:
        """Upper bound of |y| on [t0, t0 + h] per row and interval, t0 (R, G)."""
        Cr, Ar = C[rows], A[rows]
        y0 = np.abs(np.einsum("rt,rgt->rg", Cr, np.exp(t0[..., None] * L)).real)
        y1 = np.abs(np.einsum("rt,rgt->rg", Cr, np.exp((t0 + h)[..., None] * L)).real)
        B2 = np.einsum("rt,rgt->rg", Ar * lam2, np.exp(-t0[..., None] * r))
        return np.maximum(y0, y1) + 0.125 * h * h * B2 + eps[rows][:, None]

    rows = active.copy()
    end = t_env.copy()
    K = KEEP_CANDIDATES
    # per row its last K candidate intervals [left, left + h] (nan: none)
    lefts = np.full((active.size, K), np.nan)
    pending = np.arange(active.size)
    while pending.size:
        rr = rows[pending]
        t0 = end[pending][:, None] - step * np.arange(window, 0, -1)[None, :]
        t0c = np.maximum(t0, 0.0)
        cand = (bound(rr, t0c, step) > tol) & (t0 + step > 0.0)
        has = np.any(cand, axis=1)
        for i in np.flatnonzero(has):
            c = t0c[i, cand[i]][-K:]
            lefts[pending[i], K - c.size :] = c
        end[pending] = t0[:, 0]
        pending = pending[~(has | (t0[:, 0] <= 0.0))]
    # refine: subdivide every kept candidate by 16, keep the last K that may exceed
    todo = np.flatnonzero(np.any(np.isfinite(lefts), axis=1))
    L_t = lefts[todo]
    h = step
    while todo.size and h > resolution:
        sub = h / 16.0
        valid = np.isfinite(L_t)
        t0 = (np.where(valid, L_t, 0.0)[:, :, None] + sub * np.arange(16)).reshape(todo.size, -1)
        cand = (bound(rows[todo], t0, sub) > tol) & np.repeat(valid, 16, axis=1)
        count = np.sum(cand, axis=1)
        dead = count == 0
        done[rows[todo[dead]]] = False
        # the last K candidates of each row, in time order (sub-intervals are sorted)
        idx = np.where(cand, np.arange(t0.shape[1])[None, :], -1)
        last = np.sort(idx, axis=1)[:, -K:]
        L_t = np.where(last >= 0, np.take_along_axis(t0, np.maximum(last, 0), axis=1), np.nan)
        keep_rows = ~dead
        todo, L_t = todo[keep_rows], L_t[keep_rows]
        h = sub
    if todo.size:
        out[rows[todo]] = np.nanmax(L_t, axis=1) + h
    return out, done


# ------------------------------------------------------------------ batch result
@dataclass(frozen=True, eq=False)
class MoveBatch:
    """Moves sharing one hoist, one entry per travel (all SI).

    Attributes
    ----------
    travel_time : ndarray
        Duration of the travel profile, s (0 for no travel).
    hoist_time : float
        Duration of the hoist profile, s.
    motion_end : ndarray
        Later of the two, s from the start of the move.
    fork_ready : ndarray
        Time from the start after which the fork error stays within the
        tolerance for ever (>= motion_end), s.
    residual_fork_error : ndarray
        Largest |fork error| after the motion end (closed form), m; nan
        unless the samples are kept.
    peak_fork_error : ndarray
        Largest |fork error| on the samples during the motion, m.
    peak_force, rms_force : ndarray
        Largest and RMS |drive force| over the motion, N.
    peak_power : ndarray
        Largest drive power F v, W.
    travel_positive, travel_negative : ndarray
        Mechanical work of the travel drive while motoring (>= 0) and while
        braking (<= 0), J.
    hoist_positive, hoist_negative : ndarray
        The same for the hoist, J.
    hoist_peak_power : ndarray
        Largest hoist power, W.
    heights : ndarray, shape (k,)
        Heights of the internal forces, m (the mast foot first; empty
        without structural outputs).
    peak_moment, peak_shear : ndarray, shape (N, k)
        Largest |bending moment| (N·m) and |shear force| (N) at the heights,
        during the move and its free decay up to the fork-ready time.
    peak_stress : ndarray, shape (N, k)
        Largest |extreme-fibre stress| M/W there, Pa (nan without a section
        modulus).
    min_wheel_load : ndarray, shape (N, 2)
        Smallest front and rear wheel loads, N.
    min_lift_margin : ndarray, shape (N,)
        Smallest min(N_front/N_front,0, N_rear/N_rear,0) (1 at rest, <= 0: a
        wheel lifts).
    peak_traction : ndarray, shape (N,)
        Largest |F| / (μ N_drive) (inf where the driven wheels lift).
    histories : tuple or None
        Per move, per height, the reversals of the bending moment (N·m)
        during the move and its decay (``history=`` of :func:`propagate`).
    """

    travel_time: np.ndarray
    hoist_time: float
    motion_end: np.ndarray
    fork_ready: np.ndarray
    residual_fork_error: np.ndarray
    peak_fork_error: np.ndarray
    peak_force: np.ndarray
    rms_force: np.ndarray
    peak_power: np.ndarray
    travel_positive: np.ndarray
    travel_negative: np.ndarray
    hoist_positive: np.ndarray
    hoist_negative: np.ndarray
    hoist_peak_power: np.ndarray
    heights: np.ndarray = field(default_factory=lambda: np.zeros(0))
    peak_moment: np.ndarray | None = None
    peak_shear: np.ndarray | None = None
    peak_stress: np.ndarray | None = None
    min_wheel_load: np.ndarray | None = None
    min_lift_margin: np.ndarray | None = None
    peak_traction: np.ndarray | None = None
    histories: tuple | None = None

    def __repr__(self) -> str:
        return concise_repr(self, "hoist_time", "motion_end", "fork_ready")

    @property
    def waiting(self) -> np.ndarray:
        """Time the fork waits for the mast after both axes stopped, s."""
        return self.fork_ready - self.motion_end


class _Reducer:
    """Running peaks and trapezoidal integrals of the outputs of N moves over samples."""

    def __init__(self, n: int) -> None:
        z = np.zeros(n)
        self.peak_fork = z.copy()
        self.peak_force = z.copy()
        self.peak_power = z.copy()
        self.hoist_peak = z.copy()
        self.f2 = z.copy()
        self.tp, self.tn, self.hp, self.hn = z.copy(), z.copy(), z.copy(), z.copy()

    def add(self, out: dict, weight: np.ndarray, during: np.ndarray) -> None:
        """Samples (N, c) with trapezoid weights (N, c) (zero outside a move's motion)."""
        pt, ph = out["travel_power"], out["hoist_power"]
        self.f2 += np.sum(weight * out["force"] ** 2, axis=1)
        self.tp += np.sum(weight * np.maximum(pt, 0.0), axis=1)
        self.tn += np.sum(weight * np.minimum(pt, 0.0), axis=1)
        self.hp += np.sum(weight * np.maximum(ph, 0.0), axis=1)
        self.hn += np.sum(weight * np.minimum(ph, 0.0), axis=1)
        self.peak_fork = np.maximum(
            self.peak_fork, np.max(np.where(during, np.abs(out["fork"]), 0.0), axis=1)
        )
        self.peak_force = np.maximum(
            self.peak_force, np.max(np.where(during, np.abs(out["force"]), 0.0), axis=1)
        )
        self.peak_power = np.maximum(self.peak_power, np.max(np.where(during, pt, 0.0), axis=1))
        self.hoist_peak = np.maximum(self.hoist_peak, np.max(np.where(during, ph, 0.0), axis=1))


class _LoadPeaks:
    """Running extremes of the structural outputs of N moves (:class:`LoadRows`)."""

    def __init__(self, n: int, loads: LoadRows, mc: float) -> None:
        k = loads.count
        self.k = k
        self.moment = np.zeros((n, k))
        self.shear = np.zeros((n, k))
        self.front_min = np.full(n, np.inf)
        self.front_max = np.full(n, -np.inf)
        self.traction = np.zeros(n)
        self.static = loads.static(mc)
        self.drive = loads.drive
        self.mu = loads.friction

    def add(self, loads: np.ndarray, force: np.ndarray, during: np.ndarray, cols=None) -> None:
        """Samples: loads (c, 2k + 1, n), drive force (c, n), mask (c, n) of the moves
        ``cols`` (default all N)."""
        if cols is not None:
            sub = _LoadPeaks.__new__(_LoadPeaks)
            sub.k, sub.static, sub.drive, sub.mu = self.k, self.static, self.drive, self.mu
            for name in ("moment", "shear", "front_min", "front_max", "traction"):
                setattr(sub, name, getattr(self, name)[cols])
            sub.add(loads, force, during)
            for name in ("moment", "shear", "front_min", "front_max", "traction"):
                getattr(self, name)[cols] = getattr(sub, name)
            return
        k = self.k
        # samples outside a move's span read as the mast at rest (every output 0, the
        # state each leg starts from), so they move no extreme
        x = np.where(during[:, None, :], loads, 0.0)
        hi, lo = np.max(x, axis=0), np.min(x, axis=0)  # (2k + 1, N)
        self.moment = np.maximum(self.moment, np.maximum(hi[:k], -lo[:k]).T)
        self.shear = np.maximum(self.shear, np.maximum(hi[k : 2 * k], -lo[k : 2 * k]).T)
        self.front_min = np.minimum(self.front_min, lo[2 * k])
        self.front_max = np.maximum(self.front_max, hi[2 * k])
        f0, r0 = self.static
        d0, d1 = self.drive
        n_drive = (d0 * f0 + d1 * r0) + (d0 - d1) * x[:, 2 * k]
        # |F| <= u μ N_drive: the largest u per move (inf where the driven wheels lift)
        lifted = np.any(during & (n_drive <= 0.0), axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            util = np.abs(np.where(during, force, 0.0)) / np.maximum(n_drive, 1e-300)
        u = np.max(util, axis=0) / self.mu
        self.traction = np.maximum(self.traction, np.where(lifted, np.inf, u))

    def result(self, loads: LoadRows) -> dict:
        """The fields of :class:`MoveBatch`."""
        f0, r0 = self.static
        fmin = f0 + self.front_min
        rmin = r0 - self.front_max
        W = loads.section_modulus
        return {
            "heights": loads.heights,
            "peak_moment": self.moment,
            "peak_shear": self.shear,
            "peak_stress": self.moment / W[None, :],
            "min_wheel_load": np.column_stack((fmin, rmin)),
            "min_lift_margin": np.minimum(fmin / f0, rmin / r0),
            "peak_traction": self.traction,
        }


def _outputs(mech: Mechanics, co: dict, hv: np.ndarray, Y: np.ndarray, a, v) -> dict:
    """Outputs at samples: co rows (c, m), hoist (3, c), Y (c, m, N), a, v (N, c)."""
    fork = np.einsum("km,kmj->jk", co["fork_y"], Y)
    force = np.einsum("km,kmj->jk", co["force_y"], Y) + co["force_a"][None] * a
    ac = np.einsum("km,kmj->jk", co["ac_y"], Y) + co["ac_a"][None] * a
    slope = np.einsum("km,kmj->jk", co["slope_y"], Y)
    hd, hdd = hv[1], hv[2]
    mc = mech.mc
    p_hoist = mc * (mech.gravity + hdd)[None] * hd[None] + mc * ac * hd[None] * slope
    out = {"fork": fork, "force": force, "travel_power": force * v, "hoist_power": p_hoist}
    if "load_y" in co:
        # (c, s, N): the samples first, as the reductions run along them
        out["loads"] = np.matmul(co["load_y"], Y) + co["load_a"][:, :, None] * a.T[:, None, :]
    return out


_ROW_KEYS = ("fork_y", "force_y", "force_a", "ac_y", "ac_a", "slope_y", "load_y", "load_a")


def _rows(co: dict, idx) -> dict:
    return {k: co[k][idx] for k in _ROW_KEYS if k in co}


def propagate(
    mech: Mechanics,
    hoist: Profile,
    travels: list,
    tolerance: float,
    *,
    keep: bool = False,
    history: tuple | None = None,
) -> MoveBatch | tuple[MoveBatch, dict]:
    """Simulate the moves ``travels`` (from t = 0) with the hoist ``hoist`` (module notes).

    Parameters
    ----------
    mech : Mechanics
    hoist : Profile
        Load position h(t) in m from t = 0 (a zero-duration profile: no hoist).
    travels : list of Travel, Profile or None
        Travel x(t) of the frame, m, each starting at t = 0 at rest (None: no travel).
    tolerance : float
        Fork positioning tolerance, m (> 0).
    keep : bool
        Also return the samples (time, fork error, force, powers and, with
        structural outputs, ``loads``: M(z), V(z), N_front - N_front,0) on the grid.
    history : (after, threshold), optional
        Keep per move and height the reversals of the bending moment
        (:attr:`MoveBatch.histories`) during the move and its free decay, up
        to ``after`` s (scalar or per move, >= 0) past the fork-ready time or
        until the decay's envelope Σ|a_i| e^{-σ_i t} of the moment at each
        height is below ``threshold`` (N·m, one per height), whichever is
        first.  Needs structural outputs (``mech.loads``).

    Returns
    -------
    MoveBatch (and a dict of samples if ``keep``)
    """
    trs = [_travel(p) for p in travels]
    N = len(trs)
    lift = _lift(hoist)
    t_h = float(hoist.duration) if hoist.n_segments else 0.0
    h_end = float(hoist.end_state[0]) if hoist.n_segments else float(hoist.rest_position)
    t_tr = np.array([tr.end_time for tr in trs])
    t_end = np.maximum(t_tr, t_h)
    T = float(np.max(t_end)) if N else 0.0
    d = mech.step
    n = max(math.ceil(T / d - 1e-9), 1)
    d = T / n if T > 0 else d
    tg = d * np.arange(n + 1)
    K = mech.omega.size
    m = 2 * K
    # coefficients on the grid and at the middles while the hoist moves, then constant
    nh = min(int(np.searchsorted(tg, t_h, side="left")), n)  # first grid point >= t_h
    rest = (np.array([h_end]), np.zeros(1), np.zeros(1))
    co_rest = mech.coefficients(*rest)
    hv_g = lift.evaluate(tg[: nh + 1])[:3]
    co_g = mech.coefficients(hv_g[0], hv_g[1], hv_g[2])
    hv_m = lift.evaluate(tg[:nh] + 0.5 * d)[:3]
    co_m = mech.coefficients(hv_m[0], hv_m[1], hv_m[2], loads=False)
    E_h, u0_h, u1_h = _step_maps(mech, co_m, co_g["b"][:nh], co_g["b"][1 : nh + 1], d)
    E_r, u0_r, u1_r = _step_maps(mech, co_rest, co_rest["b"], co_rest["b"], d)
    U_h = np.stack((u0_h, u1_h), axis=2)  # (nh, m, 2)
    U_r = np.stack((u0_r[0], u1_r[0]), axis=1)
    E_r = E_r[0]

    def grid_rows(lo: int, hi: int) -> tuple[dict, np.ndarray]:
        ks = np.arange(lo, hi)
        idx = np.minimum(ks, nh)
        rows = _rows(co_g, idx)
        hv = hv_g[:, idx]
        after = ks > nh
        if np.any(after):
            for key in rows:
                rows[key][after] = co_rest[key][0]
            hv[:, after] = np.vstack(rest)
        return rows, hv

    # travel inputs on the grid, time-major
    acc = np.zeros((n + 1, N))
    vel = np.zeros((n + 1, N))
    for j, tr in enumerate(trs):
        if tr.moves:
            kk = min(math.ceil(tr.end_time / d) + 1, n + 1)
            acc[:kk, j], vel[:kk, j] = tr.kinematics(tg[:kk])
    # composite trapezoid over each move's motion: the grid intervals up to its last
    # grid point k0 <= t_end, then the partial interval to t_end
    k0 = np.minimum(np.floor(t_end / d + 1e-9).astype(int), n)
    red = _Reducer(N)
    lr = mech.loads
    lp = None if lr is None else _LoadPeaks(N, lr, mech.mc)
    if history is not None and lr is None:
        raise ParameterError("history", "needs the structural outputs (mechanics with heights)")
    moments: list[np.ndarray] = []
    end_moment = np.zeros((N, 0 if lr is None else lr.count))
    Yk0 = np.zeros((N, m))
    keep_Y = np.zeros((n + 1, m, N)) if keep else None
    samples: dict[str, list] = {}
    y = np.zeros((m, N))
    for lo in range(0, n + 1, CHUNK):
        hi = min(lo + CHUNK, n + 1)
        block = np.empty((hi - lo, m, N))
        # the input terms of the steps into this chunk's samples, all at once
        s0, s1 = max(lo - 1, 0), hi - 1  # steps s0 .. s1 - 1
        steps = np.arange(s0, s1)
        inp = np.empty((steps.size, m, N))
        th = steps < nh
        if np.any(th):
            kk = steps[th]
            inp[th] = U_h[kk] @ np.stack((acc[kk], acc[kk + 1]), axis=1)
        if not np.all(th):
            kk = steps[~th]
            inp[~th] = U_r @ np.stack((acc[kk], acc[kk + 1]), axis=1)
        for k in range(lo, hi):
            if k > 0:
                kp = k - 1
                y = (E_h[kp] if kp < nh else E_r) @ y + inp[kp - s0]
            block[k - lo] = y
        rows, hv = grid_rows(lo, hi)
        out = _outputs(mech, rows, hv, block, acc[lo:hi].T, vel[lo:hi].T)
        ks = np.arange(lo, hi)[None, :]
        kz = k0[:, None]
        w = 0.5 * d * (((ks >= 1) & (ks <= kz)).astype(float) + (ks <= kz - 1))
        red.add(out, w, ks <= kz)
        if lp is not None:
            lp.add(out["loads"], out["force"].T, (ks <= kz).T)
            if history is not None:
                moments.append(out["loads"][:, : lr.count])
        sel = (k0 >= lo) & (k0 < hi)
        if np.any(sel):
            Yk0[sel] = block[k0[sel] - lo, :, np.flatnonzero(sel)]
        if keep_Y is not None:
            keep_Y[lo:hi] = block
            for key in out:
                samples.setdefault(key, []).append(out[key])
    # exact end of each move: one partial step from its last grid point
    t0 = k0 * d
    s = t_end - t0
    part = s > 1e-12 * max(T, 1.0)
    y_end = Yk0.copy()
    if np.any(part):
        ip = np.flatnonzero(part)
        tt0, ss, te = t0[ip], s[ip], t_end[ip]
        hv0 = lift.evaluate(tt0)[:3]
        hv1 = lift.evaluate(te)[:3]
        hvm = lift.evaluate(tt0 + 0.5 * ss)[:3]
        c0 = mech.coefficients(*hv0, loads=False)
        c1 = mech.coefficients(*hv1)
        Ep, u0p, u1p = _step_maps(mech, mech.coefficients(*hvm, loads=False), c0["b"], c1["b"], ss)
        (a0, v0), (ae, ve) = _kinematics_at(trs, ip, tt0, te)
        y_end[ip] = np.einsum("nij,nj->ni", Ep, Yk0[ip]) + u0p * a0[:, None] + u1p * ae[:, None]
        out_0 = _end_outputs(mech, c0, hv0, Yk0[ip], a0, v0)
        out_1 = _end_outputs(mech, c1, hv1, y_end[ip], ae, ve)
        half = 0.5 * ss
        red.f2[ip] += half * (out_0["force"] ** 2 + out_1["force"] ** 2)
        for key, pos, neg in (("travel_power", "tp", "tn"), ("hoist_power", "hp", "hn")):
            x0, x1 = out_0[key], out_1[key]
            getattr(red, pos)[ip] += half * (np.maximum(x0, 0.0) + np.maximum(x1, 0.0))
            getattr(red, neg)[ip] += half * (np.minimum(x0, 0.0) + np.minimum(x1, 0.0))
        red.peak_force[ip] = np.maximum(red.peak_force[ip], np.abs(out_1["force"]))
        red.peak_fork[ip] = np.maximum(red.peak_fork[ip], np.abs(out_1["fork"]))
        red.peak_power[ip] = np.maximum(red.peak_power[ip], out_1["travel_power"])
        red.hoist_peak[ip] = np.maximum(red.hoist_peak[ip], out_1["hoist_power"])
        if lp is not None:
            at_end = np.zeros((1, 2 * lr.count + 1, N))
            at_end[0][:, ip] = out_1["loads"].T
            f_end = np.zeros((1, N))
            f_end[0, ip] = out_1["force"]
            lp.add(at_end, f_end, part[None, :])
            end_moment = at_end[0, : lr.count].T
    dur = np.maximum(t_end, 1e-300)
    rms = np.sqrt(np.maximum(red.f2, 0.0) / dur)
    rms[t_end <= 0] = 0.0
    # the fork error's free decay from each move's end
    omega_f, c_f, w_f, T_f = mech.final_modes(h_end)
    e = y_end[:, :K] @ T_f.T
    ed = y_end[:, K:] @ T_f.T
    ready = _ready(omega_f, c_f, w_f, e, ed, float(tolerance)) + t_end
    if not np.all(np.isfinite(ready)):
        raise ParameterError(
            "tolerance",
            "is never reached by the fork error: the mast does not settle (no damping?)",
        )
    struct: dict = {}
    if lp is not None:
        after = None
        if history is not None:
            after = _history_span(mech, h_end, co_rest, y_end, ready - t_end, history)
        hist_dec = _decay_loads(mech, co_rest, E_r[None], y_end, d, ready - t_end, lp, after)
        struct = lp.result(lr)
        if history is not None:
            M = np.concatenate(moments, axis=0)  # (n + 1, k, N)
            rev = []
            for j in range(N):
                parts = [M[: k0[j] + 1, :, j].T]
                if part[j]:
                    parts.append(end_moment[j][:, None])
                parts.append(hist_dec[j])
                seq = np.concatenate(parts, axis=1)
                rev.append(tuple(_turning_points(seq[i]) for i in range(lr.count)))
            struct["histories"] = tuple(rev)
    resid = np.full(N, np.nan)
    if keep:
        resid = np.array(
            [float(_free_maximum(omega_f, c_f, w_f[None], e[j], ed[j])[0]) for j in range(N)]
        )
    batch = MoveBatch(
        travel_time=t_tr,
        hoist_time=t_h,
        motion_end=t_end,
        fork_ready=ready,
        residual_fork_error=resid,
        peak_fork_error=red.peak_fork,
        peak_force=red.peak_force,
        rms_force=rms,
        peak_power=red.peak_power,
        travel_positive=red.tp,
        travel_negative=red.tn,
        hoist_positive=red.hp,
        hoist_negative=red.hn,
        hoist_peak_power=red.hoist_peak,
        **struct,
    )
    if keep:
        cat = {k: np.concatenate(v, axis=-1) for k, v in samples.items() if k != "loads"}
        if "loads" in samples:  # per move: (N, s, n)
            cat["loads"] = np.concatenate(samples["loads"], axis=0).transpose(2, 1, 0)
        return batch, {
            "time": tg,
            "fork_error": cat["fork"],
            "drive_force": cat["force"],
            "hoist_power": cat["hoist_power"],
            "travel_power": cat["travel_power"],
            "end_state": y_end,
            "states": keep_Y,
            **({"loads": cat["loads"]} if "loads" in cat else {}),
        }
    return batch


def _turning_points(x: np.ndarray) -> np.ndarray:
    """The reversals of one sampled history (:func:`stackercrane.structure.fatigue.reversals`)."""
    from ...structure.fatigue import reversals

    return reversals(x)


def _decay_loads(mech, co_rest, E, y_end, d, wait, lp: _LoadPeaks, after) -> list | None:
    """The structural outputs of the free decay from each move's end, sampled every ``d`` s.

    y(t_end + j d) = E^j y_end exactly (the system at rest is time-invariant
    and unforced); the peaks take the samples up to the fork-ready time
    (``wait`` after the end), the histories (``after``: per move the span in
    s, or None) theirs.  Returns per move the moment samples (k, j) of the
    decay after the end (None without histories).
    """
    E = E[0]
    N, m = y_end.shape
    span = wait if after is None else np.maximum(wait, after)
    J = math.ceil(float(np.max(span, initial=0.0)) / d - 1e-9) if N else 0
    k = lp.k
    rows_y = co_rest["load_y"][0]  # (s, m)
    force_y = co_rest["force_y"][0]
    hist = None if after is None else [[] for _ in range(N)]
    if J <= 0:
        return None if hist is None else [np.zeros((k, 0)) for _ in range(N)]
    C = min(CHUNK, J)
    P = np.empty((C, m, m))
    P[0] = E
    for i in range(1, C):
        P[i] = E @ P[i - 1]
    y = y_end.T.copy()  # (m, N)
    for j0 in range(0, J, C):
        c = min(C, J - j0)
        tj = d * np.arange(j0 + 1, j0 + c + 1)
        cols = np.flatnonzero(span >= tj[0] - 1e-12)  # the moves whose decay is still kept
        yc = y[:, cols]
        block = np.matmul(P[:c], yc)  # samples j0 + 1 .. j0 + c, (c, m, n)
        loads = np.matmul(rows_y, block)  # (c, s, n)
        force = np.einsum("m,cmn->cn", force_y, block)
        lp.add(loads, force, tj[:, None] <= wait[cols][None, :] + 1e-12, cols)
        if hist is not None:
            inside = tj[None, :] <= after[cols][:, None] + 1e-12
            for i in np.flatnonzero(inside[:, 0]):
                hist[cols[i]].append(loads[inside[i], :k, i].T)
        y[:, cols] = P[c - 1] @ yc
    if hist is None:
        return None
    return [np.concatenate(h, axis=1) if h else np.zeros((k, 0)) for h in hist]


def _history_span(mech, h_end, co_rest, y_end, wait, history) -> np.ndarray:
    """Per move the decay kept for the histories: up to ``after`` past the fork-ready time,
    or until the envelope of each height's moment is below its threshold (s after the end).
    """
    after, threshold = history
    N = y_end.shape[0]
    aft = np.broadcast_to(np.asarray(after, dtype=np.float64), (N,))
    lr = mech.loads
    thr = np.broadcast_to(np.asarray(threshold, dtype=np.float64), (lr.count,))
    limit = wait + aft
    omega, c, _w, T = mech.final_modes(h_end)
    K = omega.size
    V = np.linalg.inv(T)  # η = V ξ
    rows = co_rest["load_y"][0][: lr.count]  # moments (k, 2K)
    alpha, beta = rows[:, :K] @ V, rows[:, K:] @ V  # (k, K)
    xi, xid = y_end[:, :K] @ T.T, y_end[:, K:] @ T.T  # (N, K)
    xidd = -(omega**2) * xi - c * xid
    stop = np.zeros(N)
    for i in range(lr.count):
        y0 = alpha[i] * xi + beta[i] * xid  # each mode's share of the moment, a free response
        yd0 = alpha[i] * xid + beta[i] * xidd
        terms = _exponential_terms(omega, c, np.ones(K), y0, yd0)
        if terms is None:
            return limit
        lam, coef = terms
        amp, rate = np.abs(coef), -lam.real

        def envelope(t: np.ndarray, amp: np.ndarray = amp, rate: np.ndarray = rate) -> np.ndarray:
            return np.sum(amp * np.exp(-rate[None, :] * t[:, None]), axis=1)

        # the envelope decreases: bisect for its first time at or below the threshold
        # (kept at ``limit`` where it is still above there)
        lo, hi = np.zeros(N), limit.copy()
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            big = envelope(mid) > thr[i]
            lo, hi = np.where(big, mid, lo), np.where(big, hi, mid)
        t_i = np.where(envelope(np.zeros(N)) <= thr[i], 0.0, hi)
        stop = np.maximum(stop, t_i)
    return np.minimum(stop, limit)


def _kinematics_at(trs: list[Travel], ip: np.ndarray, *times: np.ndarray):
    """(acceleration, velocity) of travels ``ip`` each at its own times, per time array."""
    av = np.array([trs[j].kinematics(np.array([t[i] for t in times])) for i, j in enumerate(ip)])
    return [(av[:, 0, r], av[:, 1, r]) for r in range(len(times))]


def _end_outputs(mech: Mechanics, co: dict, hv: np.ndarray, y: np.ndarray, a, v) -> dict:
    """Outputs of single samples, one per move: co rows (N, m), hv (3, N), y (N, m)."""
    fork = np.einsum("nm,nm->n", co["fork_y"], y)
    force = np.einsum("nm,nm->n", co["force_y"], y) + co["force_a"] * a
    ac = np.einsum("nm,nm->n", co["ac_y"], y) + co["ac_a"] * a
    slope = np.einsum("nm,nm->n", co["slope_y"], y)
    hd, hdd = hv[1], hv[2]
    mc = mech.mc
    p_hoist = mc * (mech.gravity + hdd) * hd + mc * ac * hd * slope
    out = {"fork": fork, "force": force, "travel_power": force * v, "hoist_power": p_hoist}
    if "load_y" in co:
        out["loads"] = np.einsum("nsm,nm->ns", co["load_y"], y) + co["load_a"] * a[:, None]
    return out


def _ready(omega, c, w, e, ed, tol: float) -> np.ndarray:
    """Settling time of the fork error's free decay per move (rows of e, ė), s."""
    N = e.shape[0]
    terms = _exponential_terms(omega, c, w, e, ed)
    if terms is None:
        return np.array([_settling_time(omega, c, w[None], e[j], ed[j], tol) for j in range(N)])
    lam, coef = terms
    t, done = settling_times(lam, coef, tol)
    for j in np.flatnonzero(~done):
        t[j] = _settling_time(omega, c, w[None], e[j], ed[j], tol)
    return t


# ------------------------------------------------------------------ the closed loop
#: first span after the motion (s) over which the closed loop's fork error is sampled
CLOSED_LOOP_AFTER = 40.0
#: the span is doubled until the fork error has settled, at most to this (s)
CLOSED_LOOP_MAX_AFTER = 640.0
#: sample step of the closed loop's result, s
CLOSED_LOOP_DT = 0.01
#: relative tolerance of the closed loop's integration while the load moves
CLOSED_LOOP_RTOL = 1e-6


def closed_loop_leg(
    crane: Crane,
    travel: Profile | None,
    hoist: Profile,
    controller: object,
    tolerance: float,
    modes: int = DEFAULT_MODES,
) -> dict[str, float]:
    """One move under a drive loop (the frame force-driven), read on the closed loop's samples.

    The reference ``travel`` (None: no travel, the loop holds the frame) and
    the ``hoist`` start together; the loop of
    :func:`stackercrane.control.varying.closed_loop_hoisting` drives the
    frame.  The fork error is the frame's position error against the target
    plus the mast's deflection at the carriage, e = x - x_target + w(h);
    the fork may extend once both profiles have ended and |e| <= ``tolerance``
    (m) from then on, read on the samples every :data:`CLOSED_LOOP_DT`
    seconds (the time returned is one sample after the last exceedance;
    the span after the motion is doubled until the fork error has stayed
    within half the band over the span's last half: a sampled criterion,
    where :mod:`.loop_engine` proves the last exit).  Drive work ∫ F v dt
    and the hoist's m_c (g + ḧ) ḣ plus its work against the horizontal
    coupling are integrated (trapezoid) up to the fork-ready time, as are
    the peak and RMS force.

    Returns
    -------
    dict
        ``fork_ready``, ``motion_end`` (s), ``peak_force``, ``rms_force`` (N),
        ``peak_power`` (W), ``travel_positive``, ``travel_negative``,
        ``hoist_positive``, ``hoist_negative`` (J).
    """
    from ...motion import point_to_point

    ref = travel if travel is not None else point_to_point(0.0, v_max=1.0, a_max=1.0)
    target = float(ref.end_state[0]) if ref.n_segments else float(ref.rest_position)
    after = CLOSED_LOOP_AFTER
    while True:
        res = closed_loop_move(
            crane,
            ref,
            hoist,
            controller,
            modes=modes,
            dt=CLOSED_LOOP_DT,
            after=after,
            tolerance=tolerance,
            rtol=CLOSED_LOOP_RTOL,
        )
        t = res.time
        e = res.position - target + res.carriage_inclination
        over = np.flatnonzero((t >= res.motion_end - 1e-12) & (np.abs(e) > tolerance))
        # the window is long enough when the fork error has been in the band for its last
        # half and stays within half the band there (a sampled criterion, not a proof: the
        # batched loop of loop_engine proves the last exit from the closed-form decay)
        tail = t >= t[-1] - 0.5 * after
        settled = float(np.max(np.abs(e[tail]), initial=0.0)) <= 0.5 * tolerance
        if settled and (over.size == 0 or t[over[-1]] < t[-1] - 0.5 * after):
            break
        if after >= CLOSED_LOOP_MAX_AFTER:
            raise ParameterError(
                "tolerance",
                f"is not reached by the fork error under the drive loop within {after:g} s",
            )
        after *= 2.0
    ready = float(t[over[-1] + 1]) if over.size else float(res.motion_end)
    ready = max(ready, float(res.motion_end))
    k = int(np.searchsorted(t, ready, side="right"))
    tt, F, v = t[:k], res.drive_force[:k], res.velocity[:k]
    hv = _lift(hoist).evaluate(tt)
    mc = float(crane.lifting_carriage.total_mass)
    g = float(crane.model_options.gravity_acceleration)
    p_couple = np.gradient(res.hoist_work[:k], tt) if k > 1 else np.zeros(k)
    p_hoist = mc * (g + hv[2]) * hv[1] + p_couple
    p_travel = F * v

    def trapz(x: np.ndarray) -> float:
        return float(np.sum(0.5 * (x[1:] + x[:-1]) * np.diff(tt))) if k > 1 else 0.0

    return {
        "fork_ready": ready,
        "motion_end": float(res.motion_end),
        "peak_force": float(np.max(np.abs(F), initial=0.0)),
        "rms_force": math.sqrt(trapz(F**2) / max(ready, 1e-300)),
        "peak_power": float(np.max(p_travel, initial=0.0)),
        "travel_positive": trapz(np.maximum(p_travel, 0.0)),
        "travel_negative": trapz(np.minimum(p_travel, 0.0)),
        "hoist_positive": trapz(np.maximum(p_hoist, 0.0)),
        "hoist_negative": trapz(np.minimum(p_hoist, 0.0)),
    }
