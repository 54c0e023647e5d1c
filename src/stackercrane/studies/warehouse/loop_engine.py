"""Moves under the cascaded drive loop, many at once: the force-driven frame while hoisting.

The batched counterpart of :func:`.engine.closed_loop_leg` for a linear,
continuous :class:`~stackercrane.control.closedloop.CascadeLoop` (no force
limit, no sample time: :func:`.engine.is_linear_cascade`).  The mast is that
of :mod:`~stackercrane.studies.warehouse.engine` (the retained held modes of
the mast without the carriage, moving carriage, y = [η, η̇]); the frame is
force-driven, its acceleration from the drive-force rows of :meth:`.engine.Mechanics.coefficients`,

    F = force_y(t)·y + force_a(t) a   ⇒   a = (F - force_y·y) / force_a,

and the drive force is the cascade's law on the reference travel profile
x_r(t), v_r(t) (the same law as
:func:`stackercrane.control.varying.closed_loop_hoisting` applies),

    e = v_r + K_x (x_r - x) - v,   ẋ_c = e,   F = K_p e + K_i x_c + F_ff(t, h),

so the closed loop is ż = A_cl(t) z + B_cl(t) r(t) with z = [η, η̇, x, v, x_c]
and r = [v_r, x_r, F_ff], its coefficients depending on the hoist h(t) only:
one set of step maps for every move of one hoist.

* **The feedforward force** F_ff is what ``closed_loop_hoisting`` feeds the
  loop: the force that makes the *full* constant-load model (every mode,
  the carriage at a node) with the carriage at h follow the reference
  (:func:`stackercrane.control.feedforward.feedforward`), tabulated at the
  load positions of :func:`.engine.loop_table_positions` (at most 1 m apart)
  and linear in h between them.  In the held modes ξ_k of that model
  (ξ̈_k + c_k ξ̇_k + ω_k² ξ_k = -g_k a, the damping diagonal for the crane's
  Rayleigh damping), F_ff = m a + √m Σ_k w_k ξ̈_k (the total momentum).  A
  piecewise-cubic travel has a piecewise-linear acceleration, so
  ξ̈_k = -g_k Im S_k(t) / ω_dk with the exponential sum over the travel's
  breakpoints t_b (jerk steps Δj_b, acceleration steps Δa_b)
  S_k(t) = Σ_{t_b ≤ t} (Δj_b + λ_k Δa_b) e^{λ_k (t - t_b)}, λ_k = -c_k/2 + iω_dk:
  closed form at any time, one complex exponential per mode and move (the
  running sum over the breakpoints is a recursion).  The held modes above
  :data:`FEEDFORWARD_CUTOFF` (the Nyquist frequency of the reference's own
  samples of F_ff, every :data:`~.engine.CLOSED_LOOP_DT` s) are taken
  quasi-statically: their ξ̈ is zero but for transients of a few ms after
  each jerk step (about 1 N each on the paper's crane), which the reference
  samples cannot resolve either.  After the travel S_k decays freely:
  [Re S, Im S] are the feedforward's own states in the closed-form decay.
* **Exponential steps** (:func:`.engine._phi_functions`, first-order hold
  of r), the step 1/:data:`~.engine.SAMPLES_PER_PERIOD` of the period of the
  fastest closed-loop eigenvalue at rest along the hoist, the state balanced
  (powers of two) before the series.  While the load moves, the fourth-order
  Magnus exponential of the loop augmented by its two input signals held
  linear across the step (A_cl and B_cl at the two Gauss points): the
  exponential midpoint rule of :mod:`~stackercrane.studies.warehouse.engine`,
  second order, has an error constant about thirty times larger in the closed loop (the frame's
  velocity integrates the error of its acceleration; 1.9 % of the motoring
  work at 8 steps per period, 3e-4 with Magnus); the hoist's end is a grid
  point, and from there the map is one constant matrix.  Each move ends
  exactly at its motion end by one partial step.
* **Fork-ready time.**  From the motion end the loop with the carriage at
  rest is autonomous in w = [z - z_target, Re S, Im S] (block triangular:
  the feedforward's decay drives the loop), ẇ = M w, not proportional: by
  the eigen-decomposition M = V Λ V⁻¹ the fork error
  e = x - x_target + φ(h)ᵀη is the exponential sum Re Σ_i a_i e^{λ_i t}
  with complex exponents, and its last exit from the tolerance band is
  proven by :func:`.engine.settling_times` (envelope Σ|a_i| e^{Re λ_i t}
  beyond which no exit is possible, refined before it with a bound on the
  second derivative) in the band narrowed by the rounding of the
  decomposition (κ(V) ε times the amplitudes), falling back to
  :func:`stackercrane.response.decay.decay_settling_time` for rows the
  vectorised search cannot finish.
* **Quantities** up to the fork-ready time, as :func:`.engine.closed_loop_leg`
  reads them: peak and RMS drive force, peak drive power F v, travel work
  split into motoring and braking, hoist work m_c (g + ḧ) ḣ plus the guide
  force's m_c a_c ḣ φ'ᵀη; trapezoids on the grid, the partial intervals to
  the motion end and to the fork-ready time exact, after the motion end on
  the closed form.

The reference :func:`.engine.closed_loop_leg` integrates the free-base plant
(the same three modes of the mast without the carriage as free modes with
the rigid travel mode) by ``solve_ivp`` and reads the fork error on samples
every 0.01 s; the measured agreement is in the tests and docs/warehouse.rst.
A zero travel (the loop holding the frame while hoisting) needs no
reference profile here (the reference cannot run it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ...core.reprs import concise_repr
from ...core.validation import ParameterError
from . import engine
from .engine import Mechanics, MoveBatch, Travel

if TYPE_CHECKING:
    from ...crane.parameters import Crane
    from ...motion import Profile

__all__ = ["CascadeBatch", "HeldFeedforward", "held_feedforward"]

#: highest held frequency (rad/s) of the feedforward's model followed dynamically
FEEDFORWARD_CUTOFF = math.pi / engine.CLOSED_LOOP_DT
#: the feedforward's held modes below the cutoff must be underdamped by this margin (ζ < 1 - x)
UNDERDAMPED_MARGIN = 1e-3
#: steps per step of the time-invariant loop while the load moves (Magnus: 1 suffices)
HOIST_REFINE = 1
#: rows of feedforward samples evaluated at once (bounds the memory)
SAMPLE_CHUNK = 256


# ------------------------------------------------------------------ the feedforward force
@dataclass(frozen=True, eq=False)
class HeldFeedforward:
    """The feedforward force of the full constant-load model at one load position (SI units).

    F_ff(t) = m a(t) - Σ_k κ_k Im S_k(t) (module notes).

    Attributes
    ----------
    height : float
        Load position, m.
    mass : float
        Total mass m, kg.
    lam : ndarray of complex, shape (n,)
        λ_k = -c_k/2 + iω_dk of the held modes followed, 1/s.
    kappa : ndarray, shape (n,)
        κ_k = √m w_k g_k / ω_dk, kg·s (N per unit of Im S, m/s³).
    """

    height: float
    mass: float
    lam: np.ndarray
    kappa: np.ndarray

    def __repr__(self) -> str:
        return concise_repr(self, "height", "mass", modes=self.lam.size)


def held_feedforward(crane: Crane, height: float) -> HeldFeedforward | None:
    """The feedforward data of ``crane`` with the carriage at ``height`` m, or None.

    None when the closed form does not apply: a damped travel mode (the
    literal Rayleigh damping's drag adds a velocity term), a held damping
    that is not diagonal, or a held mode below :data:`FEEDFORWARD_CUTOFF`
    that is not underdamped.
    """
    lo, hi = crane.lifting_carriage.position_range
    span = max(abs(lo), abs(hi), 1.0)
    h = float(height)
    if lo - 1e-9 * span <= h < lo or hi < h <= hi + 1e-9 * span:
        h = min(max(h, lo), hi)  # the rounding of a hoist's end on the range's end
    md = crane.model(load_position=h).modes()
    beta = np.asarray(md.shapes[0], dtype=np.float64)
    alpha = np.asarray(md.omega, dtype=np.float64).copy()
    alpha[0] = 0.0
    om, W = engine.held_zero_modes(beta, alpha)
    Cm = np.asarray(md.damping_matrix, dtype=np.float64)
    if Cm[0, 0] != 0.0:
        return None
    C = W.T @ Cm @ W
    c = np.diag(C).copy()
    off = C - np.diag(c)
    if np.max(np.abs(off), initial=0.0) > 1e-12 * max(float(np.max(np.abs(c))), 1e-300):
        return None
    sqm = 1.0 / float(beta[0])
    w0 = W[0]
    g = w0 * sqm
    keep = om <= FEEDFORWARD_CUTOFF
    om, c, w0, g = om[keep], c[keep], w0[keep], g[keep]
    if np.any(c >= 2.0 * om * (1.0 - UNDERDAMPED_MARGIN)):
        return None
    wd = np.sqrt((om - 0.5 * c) * (om + 0.5 * c))
    return HeldFeedforward(
        height=float(height),
        mass=sqm * sqm,
        lam=-0.5 * c + 1j * wd,
        kappa=sqm * w0 * g / wd,
    )


def _events(trs: list[Travel]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per move the travel's breakpoints (N, B) with the jumps of jerk and acceleration there.

    Padded with +inf times (and zero jumps) to a common count B.
    """
    rows = []
    for tr in trs:
        if not tr.moves:
            rows.append((np.zeros(0), np.zeros(0), np.zeros(0)))
            continue
        b, c = tr.breakpoints, tr.coefficients
        h = np.diff(b)
        jerk = 6.0 * c[0]
        a0 = 2.0 * c[1]
        a1 = a0 + jerk * h
        j_l = np.concatenate(([0.0], jerk))
        j_r = np.concatenate((jerk, [0.0]))
        a_l = np.concatenate(([0.0], a1))
        a_r = np.concatenate((a0, [0.0]))
        rows.append((b.astype(np.float64), j_r - j_l, a_r - a_l))
    nb = max((r[0].size for r in rows), default=0)
    N = len(trs)
    tb = np.full((N, nb), np.inf)
    dj = np.zeros((N, nb))
    da = np.zeros((N, nb))
    for i, (t, j, a) in enumerate(rows):
        tb[i, : t.size], dj[i, : t.size], da[i, : t.size] = t, j, a
    return tb, dj, da


class _Feedforward:
    """F_ff of one hoist's table for a batch of travels (module notes)."""

    def __init__(self, points: list[HeldFeedforward], trs: list[Travel], on: bool) -> None:
        self.on = on
        self.hs = np.array([p.height for p in points])
        D = max((p.lam.size for p in points), default=0)
        J = len(points)
        self.mass = np.array([p.mass for p in points])
        self.lam = np.full((J, D), -1.0 + 0j)
        self.kappa = np.zeros((J, D))
        for j, p in enumerate(points):
            self.lam[j, : p.lam.size] = p.lam
            self.kappa[j, : p.lam.size] = p.kappa
        self.trs = trs
        tb, dj, da = _events(trs)
        self.tb = tb
        N, nb = tb.shape
        # running sums Q_b = Σ_{b' <= b} (Δj + λ Δa)_{b'} e^{λ (t_b - t_b')}, (J, N, nb, D)
        Q = np.zeros((J, N, nb, D), dtype=np.complex128)
        lam = self.lam[:, None, :]
        for b in range(nb):
            w = dj[None, :, b, None] + lam * da[None, :, b, None]
            if b == 0:
                Q[:, :, 0] = w
                continue
            real = np.isfinite(tb[:, b])
            gap = np.zeros(N)
            gap[real] = tb[real, b] - tb[real, b - 1]
            Q[:, :, b] = Q[:, :, b - 1] * np.exp(lam * gap[None, :, None]) + w
        self.Q = Q

    def where(self, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(i, s) of each load position in the table, as the loop table reads it."""
        hs = self.hs
        if hs.size == 1:
            return np.zeros(h.size, dtype=int), np.zeros(h.size)
        i = np.clip(np.searchsorted(hs, h, side="right") - 1, 0, hs.size - 2)
        s = (h - hs[i]) / (hs[i + 1] - hs[i])
        one = s == 1.0
        return np.where(one, i + 1, i), np.where(one, 0.0, s)

    def _samples(self, j: np.ndarray, q: np.ndarray, acc: np.ndarray) -> np.ndarray:
        """F_ff of table point j[r] at the sample time q[r] δ_s for every move, (R, N).

        ``acc`` the travels' accelerations at the sample times, (Q, N).
        """
        R = j.size
        N, nb = self.tb.shape
        out = self.mass[j][:, None] * acc[q]
        D = self.lam.shape[1]
        if nb == 0 or D == 0 or R == 0:
            return out
        # per sample and move the last breakpoint at or before it and the time since
        nq = acc.shape[0]
        tq = engine.CLOSED_LOOP_DT * np.arange(nq)
        B = np.empty((nq, N), dtype=int)
        for i in range(N):
            B[:, i] = np.searchsorted(self.tb[i], tq, side="right") - 1
        Bc = np.maximum(B, 0)
        tau = np.where(B >= 0, tq[:, None] - self.tb[np.arange(N)[None, :], Bc], 0.0)
        moves = np.arange(N)[None, :]
        sig, om = self.lam.real, self.lam.imag
        Qr, Qi = self.Q.real, self.Q.imag
        for lo in range(0, R, SAMPLE_CHUNK):
            sl = slice(lo, min(lo + SAMPLE_CHUNK, R))
            jj, qq = j[sl], q[sl]
            b = Bc[qq]
            ta = tau[qq][:, :, None]
            # Im(Q e^{λτ}) = e^{στ} (Q_r sin ωτ + Q_i cos ωτ)
            ph = om[jj][:, None, :] * ta
            im = np.exp(sig[jj][:, None, :] * ta) * (
                Qr[jj[:, None], moves, b] * np.sin(ph) + Qi[jj[:, None], moves, b] * np.cos(ph)
            )
            val = np.einsum("rnd,rd->rn", im, self.kappa[jj])
            out[sl] -= np.where(B[qq] >= 0, val, 0.0)
        return out

    def _reads(self, t: np.ndarray, h: np.ndarray, nq: int):
        """Where the table is read at times t with the load at h: (sample pairs, weights)."""
        x = t / engine.CLOSED_LOOP_DT
        q = np.clip(np.floor(x + 1e-9).astype(int), 0, max(nq - 2, 0))
        w = x - q if nq > 1 else np.zeros(t.size)
        q1 = np.minimum(q + 1, nq - 1)
        i, s = self.where(h)
        i1 = np.minimum(i + 1, self.hs.size - 1)
        # rows: (i, q), (i, q+1), (i+1, q), (i+1, q+1); weights of the bilinear read
        js = np.stack((i, i, i1, i1))
        qs = np.stack((q, q1, q, q1))
        ws = np.stack(((1.0 - s) * (1.0 - w), (1.0 - s) * w, s * (1.0 - w), s * w))
        return js, qs, ws

    def force(self, t: np.ndarray, h: np.ndarray, acc: np.ndarray) -> np.ndarray:
        """F_ff (R, N) at times t (R,) with the load at h (R,), as the loop table reads it.

        The table's samples every :data:`~.engine.CLOSED_LOOP_DT` s (exact;
        ``acc`` the travels' accelerations at them, (Q, N)), linear in time
        between them and linear in h between the table's points.
        """
        R, N = t.size, self.tb.shape[0]
        if not self.on:
            return np.zeros((R, N))
        nq = acc.shape[0]
        js, qs, ws = self._reads(t, h, nq)
        used = ws != 0.0
        used[0] = True
        keys = (js * nq + qs)[used]
        uniq, inv = np.unique(keys, return_inverse=True)
        vals = self._samples(uniq // nq, uniq % nq, acc)
        out = np.zeros((R, N))
        pos = np.zeros(js.shape, dtype=int)
        pos[used] = inv
        for c in range(4):
            rows = used[c]
            out[rows] += ws[c, rows][:, None] * vals[pos[c, rows]]
        return out

    def force_each(self, t: np.ndarray, h: np.ndarray, acc: np.ndarray) -> np.ndarray:
        """F_ff of move i at its own time t[i] (N,), the load at h[i] (``acc``: :meth:`force`)."""
        N = self.tb.shape[0]
        if not self.on:
            return np.zeros(N)
        nq = acc.shape[0]
        js, qs, ws = self._reads(t, h, nq)
        vals = self._samples(js.ravel(), qs.ravel(), acc).reshape(4, N, N)
        own = vals[:, np.arange(N), np.arange(N)]  # (4, N): each move's own column
        return np.sum(ws * own, axis=0)

    def tail_state(self, j: np.ndarray | int, t: np.ndarray) -> np.ndarray:
        """S_k of table point j (one, or one per move) at each move's time t (N,), (N, D)."""
        N, nb = self.tb.shape
        D = self.lam.shape[1]
        if nb == 0 or D == 0 or not self.on:
            return np.zeros((N, D), dtype=np.complex128)
        jj = np.broadcast_to(np.asarray(j), (N,))
        B = np.sum(t[:, None] >= self.tb, axis=1) - 1
        Bc = np.maximum(B, 0)
        tau = np.where(B >= 0, t - self.tb[np.arange(N), Bc], 0.0)
        S = self.Q[jj, np.arange(N), Bc] * np.exp(self.lam[jj] * tau[:, None])
        return np.where((B >= 0)[:, None], S, 0.0)


# ------------------------------------------------------------------ the closed loop
def _loop(co: dict, gains: tuple[float, float, float]) -> tuple[np.ndarray, ...]:
    """A_cl (n, m, m), B_cl (n, m, 3), the force's rows (n, m), (3,) and a's rows (n, m), (n, 3).

    z = [y, x, v, x_c], r = [v_r, x_r, F_ff] (module notes).
    """
    kx, kp, ki = gains
    A, b = co["A"], co["b"]
    n, my = b.shape
    m = my + 3
    X, V, C = my, my + 1, my + 2
    Fz = np.zeros(m)
    Fz[X], Fz[V], Fz[C] = -kp * kx, -kp, ki
    Fr = np.array([kp, kp * kx, 1.0])
    fa = co["force_a"][:, None]
    az = np.broadcast_to(Fz, (n, m)).copy()
    az[:, :my] -= co["force_y"]
    az /= fa
    ar = Fr[None, :] / fa
    Acl = np.zeros((n, m, m))
    Acl[:, :my, :my] = A
    Acl[:, :my, :] += b[:, :, None] * az[:, None, :]
    Acl[:, X, V] = 1.0
    Acl[:, V, :] = az
    Acl[:, C, X] = -kx
    Acl[:, C, V] = -1.0
    Bcl = np.zeros((n, m, 3))
    Bcl[:, :my, :] = b[:, :, None] * ar[:, None, :]
    Bcl[:, V, :] = ar
    Bcl[:, C, :] = [1.0, kx, 0.0]
    return Acl, Bcl, Fz, Fr, az, ar


def _step_maps(Acl: np.ndarray, B0: np.ndarray, B1: np.ndarray, d, sc: np.ndarray):
    """z ← E z + U0 r0 + U1 r1 over steps of length d, A_cl frozen (first-order hold of r).

    ``sc`` the balancing scale of the state (z = T ẑ, T = diag(sc)).
    """
    n = Acl.shape[0]
    d = np.broadcast_to(np.asarray(d, dtype=np.float64), (n,))
    X = Acl * (sc[None, :] / sc[:, None])[None] * d[:, None, None]
    E, P1, P2 = engine._phi_functions(X)
    dd = d[:, None, None]
    U0 = dd * (P1 - P2) @ (B0 / sc[None, :, None]) * sc[None, :, None]
    U1 = dd * P2 @ (B1 / sc[None, :, None]) * sc[None, :, None]
    E = E * (sc[:, None] / sc[None, :])[None]
    return E, U0, U1


def _magnus_maps(A1, A2, B1, B2, d: float, sc: np.ndarray, mix: np.ndarray):
    """z ← E z + U0 r0 + U1 r1 over steps of length d of the time-varying loop.

    The fourth-order Magnus exponential on the state augmented by the input
    held linear across the step, w = [z, ρ, ρ̇]: exp(d/2 (Ã₁ + Ã₂) +
    √3 d²/12 [Ã₂, Ã₁]) with Ã at the two Gauss points (A_cl and B_cl there);
    B_cl = B̃ ``mix`` with a constant ``mix`` (the loop's law: ρ = mix r, two
    signals for the three references); ``sc`` the balancing scale of z.
    """
    n, m, p = B1.shape
    q = m + 2 * p

    def aug(A, B):
        out = np.zeros((n, q, q))
        out[:, :m, :m] = A * (sc[None, :] / sc[:, None])[None]
        out[:, :m, m : m + p] = B / sc[None, :, None]
        out[:, m : m + p, m + p :] = np.eye(p)[None]
        return out

    X1, X2 = aug(A1, B1), aug(A2, B2)
    Om = 0.5 * d * (X1 + X2) + (math.sqrt(3.0) * d * d / 12.0) * (X2 @ X1 - X1 @ X2)
    E = engine._phi_functions(Om)[0]
    Ez = E[:, :m, :m] * (sc[:, None] / sc[None, :])[None]
    Er = E[:, :m, m : m + p] * sc[None, :, None]
    Ed = E[:, :m, m + p :] * sc[None, :, None] / d
    return Ez, (Er - Ed) @ mix, Ed @ mix


def _balance(A: np.ndarray) -> np.ndarray:
    from scipy.linalg import matrix_balance

    _, (scale, _) = matrix_balance(A, permute=False, separate=True)
    return np.asarray(scale, dtype=np.float64)


class _Sums:
    """Running peaks and integrals of the quantities of N moves (SI units)."""

    def __init__(self, n: int) -> None:
        z = np.zeros(n)
        self.peak_fork = z.copy()
        self.peak_force = z.copy()
        self.peak_power = z.copy()
        self.hoist_peak = z.copy()
        self.f2, self.tp, self.tn, self.hp, self.hn = (z.copy() for _ in range(5))

    def add(self, w: np.ndarray, F: np.ndarray, pt: np.ndarray, ph: np.ndarray, inside) -> None:
        """Samples (N, c) with trapezoid weights w (N, c); ``inside`` masks the peaks."""
        self.f2 += np.sum(w * F * F, axis=1)
        self.tp += np.sum(w * np.maximum(pt, 0.0), axis=1)
        self.tn += np.sum(w * np.minimum(pt, 0.0), axis=1)
        self.hp += np.sum(w * np.maximum(ph, 0.0), axis=1)
        self.hn += np.sum(w * np.minimum(ph, 0.0), axis=1)
        self.peak_force = np.maximum(
            self.peak_force, np.max(np.where(inside, np.abs(F), 0.0), axis=1, initial=0.0)
        )
        self.peak_power = np.maximum(
            self.peak_power, np.max(np.where(inside, pt, 0.0), axis=1, initial=0.0)
        )
        self.hoist_peak = np.maximum(
            self.hoist_peak, np.max(np.where(inside, ph, 0.0), axis=1, initial=0.0)
        )


class CascadeBatch:
    """The cascade drive loop of one crane for batches of moves sharing a hoist (module notes).

    Parameters
    ----------
    crane : Crane
        The crane (its carriage mass m_lc + m_p is the moving mass).
    mech : Mechanics
        Its modal data (:func:`.engine.mechanics`): the plant.
    controller : CascadeLoop
        A continuous CascadeLoop without force limit (:func:`.engine.is_linear_cascade`).
    design : Crane, optional
        The model whose full constant-load models give the feedforward force
        (default ``crane``, as ``closed_loop_hoisting``): another crane for a
        plant that differs from the model the drive was set up on.
    """

    def __init__(
        self, crane: Crane, mech: Mechanics, controller: object, design: Crane | None = None
    ) -> None:
        if not engine.is_linear_cascade(controller):
            raise ParameterError(
                "controller",
                "must be a continuous CascadeLoop (no force limit, no sample time)",
                controller,
            )
        self.crane = crane
        self.design = crane if design is None else design
        self.mech = mech
        self.gains = (
            float(controller.position_gain),
            float(controller.kp),
            float(controller.ki),
        )
        self.feedforward = bool(controller.feedforward)
        self._points: dict[float, HeldFeedforward | None] = {}

    def __repr__(self) -> str:
        return concise_repr(self, gains=self.gains, feedforward=self.feedforward)

    def _table(self, hoist: Profile) -> list[HeldFeedforward | None]:
        lo, hi = engine._lift(hoist).extrema()  # the hoist's range, as the loop table's
        out = []
        for h in engine.loop_table_positions(lo, hi):
            key = float(h)
            if key not in self._points:
                self._points[key] = held_feedforward(self.design, key)
            out.append(self._points[key])
        return out

    def applies(self, hoist: Profile) -> bool:
        """Whether the closed form of the feedforward applies along ``hoist`` (module notes)."""
        return all(p is not None for p in self._table(hoist))

    def run(
        self, hoist: Profile, travels: list, tolerance: float, *, keep: bool = False
    ) -> MoveBatch | tuple[MoveBatch, dict]:
        """The moves ``travels`` (reference profiles from t = 0) with the hoist ``hoist``.

        Parameters
        ----------
        hoist : Profile
            Load position h(t) in m from t = 0 (a zero-duration profile: no hoist).
        travels : list of Travel, Profile or None
            The loop's reference travel x_r(t) of the frame, m, each from rest at
            0 at t = 0 (None: no travel, the loop holds the frame at 0).
        tolerance : float
            Fork positioning tolerance, m (> 0).
        keep : bool
            Also return the samples on the grid (time, fork error, drive force,
            frame position and velocity, per move).

        Returns
        -------
        MoveBatch (and a dict of samples if ``keep``)
            The quantities up to each move's fork-ready time (module notes);
            ``peak_fork_error`` during the motion, ``residual_fork_error`` nan.
        """
        tol = float(tolerance)
        if not (math.isfinite(tol) and tol > 0.0):
            raise ParameterError("tolerance", "must be a finite length > 0 in m", tolerance)
        points = self._table(hoist)
        if any(p is None for p in points):
            raise ParameterError(
                "crane",
                "has a damping for which the feedforward's closed form does not apply "
                "(a damped travel mode or an overdamped slow held mode)",
            )
        mech = self.mech
        trs = [engine._travel(p) for p in travels]
        N = len(trs)
        ff = _Feedforward(points, trs, self.feedforward)
        lift = engine._lift(hoist)
        t_h = float(hoist.duration) if hoist.n_segments else 0.0
        h_end = float(hoist.end_state[0]) if hoist.n_segments else float(hoist.rest_position)
        t_tr = np.array([tr.end_time for tr in trs])
        target = np.array(
            [float(tr.evaluate(tr.end_time)[0, 0]) if tr.moves else 0.0 for tr in trs]
        )
        t_end = np.maximum(t_tr, t_h)
        T = float(np.max(t_end)) if N else 0.0
        K = mech.omega.size
        my = 2 * K
        m = my + 3
        X_, V_ = my, my + 1
        # the step from the fastest closed-loop eigenvalue at rest along the hoist
        probe = np.unique(np.concatenate((ff.hs[[0, -1]], [h_end])))
        co_p = mech.coefficients(probe, np.zeros(probe.size), np.zeros(probe.size))
        Ap = _loop(co_p, self.gains)[0]
        fastest = max(float(np.max(np.abs(np.linalg.eigvals(a)))) for a in Ap)
        d = min(2.0 * math.pi / (engine.SAMPLES_PER_PERIOD * fastest), engine.MAX_STEP)
        # the grid: steps of d / HOIST_REFINE up to the hoist's end (on the grid), then d
        nh = math.ceil(t_h * HOIST_REFINE / d - 1e-9) if t_h > 0.0 else 0
        d_h = t_h / nh if nh else d
        n_r = math.ceil((T - t_h) / d - 1e-9) if t_h < T else 0
        if nh + n_r == 0:
            n_r = 1
        d_r = (T - t_h) / n_r if t_h < T else d
        tg = np.concatenate((d_h * np.arange(nh + 1), t_h + d_r * np.arange(1, n_r + 1)))
        tg[nh] = t_h
        n = tg.size - 1
        dt = np.diff(tg)
        co_rest = mech.coefficients(np.array([h_end]), np.zeros(1), np.zeros(1))
        A_r, B_r, Fz, Fr, az_r, ar_r = _loop(co_rest, self.gains)
        sc = _balance(A_r[0])
        hv_g = lift.evaluate(tg[: nh + 1])[:3]
        co_g = mech.coefficients(hv_g[0], hv_g[1], hv_g[2])
        _, _, _, _, az_g, ar_g = _loop(co_g, self.gains)
        # two Gauss points per step of the moving load (fourth-order Magnus)
        gauss = tg[:nh, None] + d_h * (0.5 + np.array([-1.0, 1.0]) * math.sqrt(3.0) / 6.0)
        hv_q = lift.evaluate(gauss.ravel())[:3]
        A_q, B_q = _loop(mech.coefficients(hv_q[0], hv_q[1], hv_q[2]), self.gains)[:2]
        kx, kp, _ = self.gains
        mix = np.array([[kp, kp * kx, 1.0], [1.0, kx, 0.0]])
        Bt = np.zeros((*B_q.shape[:2], 2))
        Bt[:, :, 0] = B_q[:, :, 2]  # the acceleration per newton of the law's force
        Bt[:, my + 2, 1] = 1.0  # the integrator's reference speed
        E_h, U0_h, U1_h = _magnus_maps(A_q[0::2], A_q[1::2], Bt[0::2], Bt[1::2], d_h, sc, mix)
        E_r, U0_r, U1_r = _step_maps(A_r, B_r, B_r, d_r, sc)
        # reference signals on the grid, (n+1, 3, N)
        acc = np.zeros((n + 1, N))
        vel = np.zeros((n + 1, N))
        pos = np.zeros((n + 1, N))
        for j, tr in enumerate(trs):
            if tr.moves:
                ev = tr.evaluate(tg)
                pos[:, j], vel[:, j], acc[:, j] = ev[0], ev[1], ev[2]
        h_grid = np.where(np.arange(n + 1) <= nh, 0.0, h_end)
        h_grid[: nh + 1] = hv_g[0]
        h_grid[nh + 1 :] = h_end
        r = np.empty((n + 1, 3, N))
        r[:, 0], r[:, 1] = vel, pos
        # the travels' accelerations at the loop table's own sample times
        nq = math.floor(T / engine.CLOSED_LOOP_DT + 1e-9) + 2
        tq = engine.CLOSED_LOOP_DT * np.arange(nq)
        acc_q = np.zeros((nq, N))
        for j, tr in enumerate(trs):
            if tr.moves:
                acc_q[:, j] = tr.evaluate(tq)[2]
        r[:, 2] = ff.force(tg, h_grid, acc_q)
        # propagate every move together
        inp = np.empty((n, m, N))
        if nh:
            inp[:nh] = U0_h @ r[:nh] + U1_h @ r[1 : nh + 1]
        if nh < n:
            inp[nh:] = U0_r[0] @ r[nh:n] + U1_r[0] @ r[nh + 1 :]
        Z = np.empty((n + 1, m, N))
        z = np.zeros((m, N))
        Z[0] = z
        for k in range(n):
            z = (E_h[k] if k < nh else E_r[0]) @ z + inp[k]
            Z[k + 1] = z
        # outputs on the grid
        idx = np.minimum(np.arange(n + 1), nh)
        after = np.arange(n + 1) > nh

        def rows(key: str, co: dict, rest: dict) -> np.ndarray:
            out = co[key][idx].copy()
            out[after] = rest[key][0]
            return out

        az = az_g[idx].copy()
        az[after] = az_r[0]
        ar = ar_g[idx].copy()
        ar[after] = ar_r[0]
        hv = hv_g[:, idx].copy()
        hv[:, after] = np.array([[h_end], [0.0], [0.0]])
        F = np.einsum("m,kmn->kn", Fz, Z) + np.einsum("p,kpn->kn", Fr, r)
        a = np.einsum("km,kmn->kn", az, Z) + np.einsum("kp,kpn->kn", ar, r)
        fork = (
            np.einsum("km,kmn->kn", rows("fork_y", co_g, co_rest), Z[:, :my])
            + Z[:, X_]
            - target[None]
        )
        ac = (
            np.einsum("km,kmn->kn", rows("ac_y", co_g, co_rest), Z[:, :my])
            + rows("ac_a", co_g, co_rest)[:, None] * a
        )
        slope = np.einsum("km,kmn->kn", rows("slope_y", co_g, co_rest), Z[:, :my])
        mc, grav = mech.mc, mech.gravity
        ph = mc * ((grav + hv[2]) * hv[1])[:, None] + mc * ac * (hv[1][:, None] * slope)
        pt = F * Z[:, V_]
        # trapezoid over each move's motion up to its last grid point k0 <= t_end
        k0 = np.searchsorted(tg, t_end + 1e-12 * max(T, 1.0), side="right") - 1
        ks = np.arange(n + 1)[None, :]
        kz = k0[:, None]
        left = np.concatenate(([0.0], dt))[None, :]  # the interval before each sample
        right = np.concatenate((dt, [0.0]))[None, :]
        w = 0.5 * (left * ((ks >= 1) & (ks <= kz)) + right * (ks <= kz - 1))
        inside = ks <= kz
        sums = _Sums(N)
        sums.add(w, F.T, pt.T, ph.T, inside)
        sums.peak_fork = np.max(np.where(inside, np.abs(fork.T), 0.0), axis=1)
        # exact end of each move: one partial step from k0
        cols = np.arange(N)
        t0 = tg[k0]
        s = np.maximum(t_end - t0, 0.0)
        z_end = Z[k0, :, cols].copy()  # (N, m)
        part = np.flatnonzero(s > 1e-12 * max(T, 1.0))
        if part.size:
            tt0, ss, te = t0[part], s[part], t_end[part]
            hv0 = lift.evaluate(tt0)[:3]
            hv1 = lift.evaluate(te)[:3]
            hvm = lift.evaluate(tt0 + 0.5 * ss)[:3]
            c0 = mech.coefficients(*hv0)
            c1 = mech.coefficients(*hv1)
            Am = _loop(mech.coefficients(*hvm), self.gains)[0]
            L0 = _loop(c0, self.gains)
            L1 = _loop(c1, self.gains)
            Ep, U0p, U1p = _step_maps(Am, L0[1], L1[1], ss, sc)
            r0 = r[k0[part], :, part]  # (P, 3)
            kin = [trs[j].evaluate(np.array([te[i]]))[:3, 0] for i, j in enumerate(part)]
            kin = np.array(kin).reshape(part.size, 3)
            r1 = np.empty((part.size, 3))
            r1[:, 0], r1[:, 1] = kin[:, 1], kin[:, 0]
            t_all = t_end.copy()
            h_all = np.full(N, h_end)
            h_all[part] = hv1[0]
            r1[:, 2] = ff.force_each(t_all, h_all, acc_q)[part]
            z1 = (
                np.einsum("pij,pj->pi", Ep, z_end[part])
                + np.einsum("pij,pj->pi", U0p, r0)
                + np.einsum("pij,pj->pi", U1p, r1)
            )

            def ends(Lc, co, hvx, zz, rr):
                _, _, _, _, azc, arc = Lc
                Fc = zz @ Fz + rr @ Fr
                ac_ = np.einsum("pm,pm->p", azc, zz) + np.einsum("pk,pk->p", arc, rr)
                acx = np.einsum("pm,pm->p", co["ac_y"], zz[:, :my]) + co["ac_a"] * ac_
                sl = np.einsum("pm,pm->p", co["slope_y"], zz[:, :my])
                phx = mc * (grav + hvx[2]) * hvx[1] + mc * acx * hvx[1] * sl
                fk = np.einsum("pm,pm->p", co["fork_y"], zz[:, :my]) + zz[:, X_] - target[part]
                return Fc, Fc * zz[:, V_], phx, fk

            F0, pt0, ph0, _ = ends(L0, c0, hv0, z_end[part], r0)
            F1, pt1, ph1, fk1 = ends(L1, c1, hv1, z1, r1)
            half = 0.5 * ss
            sums.f2[part] += half * (F0**2 + F1**2)
            sums.tp[part] += half * (np.maximum(pt0, 0.0) + np.maximum(pt1, 0.0))
            sums.tn[part] += half * (np.minimum(pt0, 0.0) + np.minimum(pt1, 0.0))
            sums.hp[part] += half * (np.maximum(ph0, 0.0) + np.maximum(ph1, 0.0))
            sums.hn[part] += half * (np.minimum(ph0, 0.0) + np.minimum(ph1, 0.0))
            sums.peak_force[part] = np.maximum(sums.peak_force[part], np.abs(F1))
            sums.peak_power[part] = np.maximum(sums.peak_power[part], pt1)
            sums.hoist_peak[part] = np.maximum(sums.hoist_peak[part], ph1)
            sums.peak_fork[part] = np.maximum(sums.peak_fork[part], np.abs(fk1))
            z_end[part] = z1
        # the autonomous loop from the motion end: w = [z - z_target, Re S, Im S]
        j_e = int(ff.where(np.array([h_end]))[0][0])
        S0 = ff.tail_state(j_e, t_end)  # (N, D)
        lam_f = ff.lam[j_e]
        kap = ff.kappa[j_e] if self.feedforward else np.zeros(lam_f.size)
        D = lam_f.size
        nw = m + 2 * D
        M = np.zeros((nw, nw))
        M[:m, :m] = A_r[0]
        cF = np.concatenate((np.zeros(D), -kap))  # F_ff = -Σ κ Im S
        M[:m, m:] = np.outer(B_r[0][:, 2], cF)
        G = np.zeros((2 * D, 2 * D))
        ii = np.arange(D)
        G[ii, ii] = lam_f.real
        G[D + ii, D + ii] = lam_f.real
        G[ii, D + ii] = -lam_f.imag
        G[D + ii, ii] = lam_f.imag
        M[m:, m:] = G
        w0 = np.zeros((N, nw))
        w0[:, :m] = z_end
        w0[:, X_] -= target
        w0[:, m : m + D] = S0.real
        w0[:, m + D :] = S0.imag
        mu, Vm = np.linalg.eig(M)
        Vinv = np.linalg.inv(Vm)
        cw = w0.astype(np.complex128) @ Vinv.T  # (N, nw) modal amplitudes
        row_e = np.zeros(nw)
        row_e[:my] = co_rest["fork_y"][0]
        row_e[X_] = 1.0
        row_F = np.zeros(nw)
        row_F[:m] = Fz
        row_F[m:] = Fr[2] * cF
        row_v = np.zeros(nw)
        row_v[V_] = 1.0
        coef_e = (row_e @ Vm)[None, :] * cw
        kappa_v = float(np.linalg.norm(Vm, 1) * np.linalg.norm(Vinv, 1))
        rounding = (
            kappa_v
            * 1e2
            * np.finfo(float).eps
            * (np.abs(w0) @ np.abs(row_e) + np.sum(np.abs(coef_e), axis=1))
        )
        if np.any(rounding > 0.25 * tol):
            raise ParameterError(
                "controller",
                "gives a closed loop too close to defective for the closed-form decay "
                f"(eigenvector condition number {kappa_v:.3g})",
            )
        band = tol - rounding
        wait = np.zeros(N)
        if np.any(mu.real >= 0.0):
            raise ParameterError(
                "controller", "does not make the loop stable with the carriage at rest"
            )
        for rows_ in _same_band(band):
            tt, done = engine.settling_times(mu, coef_e[rows_], float(band[rows_[0]]))
            for q in np.flatnonzero(~done):
                tt[q] = engine.decay_settling(
                    mu, coef_e[rows_[q]][None], tol, float(rounding[rows_[q]])
                )
            wait[rows_] = tt
        ready = t_end + wait
        # the quantities over [t_end, ready] on the closed form
        self._tail_sums(sums, mu, Vm, cw, row_F, row_v, wait, d)
        dur = np.maximum(ready, 1e-300)
        rms = np.sqrt(np.maximum(sums.f2, 0.0) / dur)
        rms[ready <= 0.0] = 0.0
        batch = MoveBatch(
            travel_time=t_tr,
            hoist_time=t_h,
            motion_end=t_end,
            fork_ready=ready,
            residual_fork_error=np.full(N, np.nan),
            peak_fork_error=sums.peak_fork,
            peak_force=sums.peak_force,
            rms_force=rms,
            peak_power=sums.peak_power,
            travel_positive=sums.tp,
            travel_negative=sums.tn,
            hoist_positive=sums.hp,
            hoist_negative=sums.hn,
            hoist_peak_power=sums.hoist_peak,
        )
        if keep:
            return batch, {
                "time": tg,
                "fork_error": fork.T,
                "drive_force": F.T,
                "position": Z[:, X_].T,
                "velocity": Z[:, V_].T,
                "feedforward": r[:, 2].T,
                "end_state": z_end,
                "decay": {
                    "matrix": M,
                    "state": w0,
                    "fork_row": row_e,
                    "exponents": mu,
                    "coefficients": coef_e,
                    "rounding": rounding,
                },
            }
        return batch

    @staticmethod
    def _tail_sums(sums: _Sums, mu, Vm, cw, row_F, row_v, wait: np.ndarray, d: float) -> None:
        """Add the force and the travel power over [0, wait] of the closed-form decay, per move."""
        if not np.any(wait > 0.0):
            return
        cF = (row_F @ Vm)[None, :] * cw
        cv = (row_v @ Vm)[None, :] * cw
        L = math.ceil(float(np.max(wait)) / d - 1e-9)
        step = 4096
        for lo in range(0, L + 1, step):
            ls = np.arange(lo, min(lo + step, L + 1))
            tl = ls * d
            ex = np.exp(np.outer(tl, mu))  # (c, nw)
            Fv = (cF @ ex.T).real  # (N, c)
            vv = (cv @ ex.T).real
            k1 = np.floor(wait / d + 1e-9).astype(int)[:, None]
            li = ls[None, :]
            w = 0.5 * d * (((li >= 1) & (li <= k1)).astype(float) + (li <= k1 - 1))
            inside = (li <= k1) & (wait[:, None] > 0.0)
            pt = Fv * vv
            sums.add(w, Fv, pt, np.zeros_like(pt), inside)
        # the partial interval to each fork-ready time
        k1 = np.floor(wait / d + 1e-9).astype(int)
        ta, tb = k1 * d, wait
        part = tb - ta > 0.0
        if not np.any(part):
            return
        ea = np.exp(ta[:, None] * mu[None, :])
        eb = np.exp(tb[:, None] * mu[None, :])
        Fa, Fb = np.sum(cF * ea, axis=1).real, np.sum(cF * eb, axis=1).real
        va, vb = np.sum(cv * ea, axis=1).real, np.sum(cv * eb, axis=1).real
        h = np.where(part, 0.5 * (tb - ta), 0.0)
        pa, pb = Fa * va, Fb * vb
        sums.f2 += h * (Fa**2 + Fb**2)
        sums.tp += h * (np.maximum(pa, 0.0) + np.maximum(pb, 0.0))
        sums.tn += h * (np.minimum(pa, 0.0) + np.minimum(pb, 0.0))
        sums.peak_force = np.maximum(sums.peak_force, np.where(part, np.abs(Fb), 0.0))
        sums.peak_power = np.maximum(sums.peak_power, np.where(part, pb, 0.0))


def _same_band(band: np.ndarray) -> list[np.ndarray]:
    """Rows grouped by equal band half-width (settling_times takes one tolerance)."""
    order = np.argsort(band, kind="stable")
    groups: list[np.ndarray] = []
    # rows whose band differs by rounding only share the narrowest one (still proven)
    start = 0
    for i in range(1, order.size + 1):
        if i == order.size or band[order[i]] > band[order[start]] * (1.0 + 1e-9):
            groups.append(order[start:i])
            start = i
    return groups
