"""Travel strategies of a compartment move: how the frame's travel profile is made.

``unshaped``
    The time-optimal jerk-limited profile (:func:`stackercrane.motion.point_to_point`);
    the fork waits until the mast has settled.
``zv``, ``zvd``, ``ei``
    That profile convolved with an input shaper tuned to the first held
    frequency scheduled on the load position: the mean of f1 over the load
    positions during the shaped travel (16 times, four fixed-point
    iterations), the rule of
    :func:`stackercrane.response.hoisting.scheduled_shaper` with
    ``schedule="mean"``, f1(h) read from a table of exact values (module
    :class:`HeldFrequencies`).
``robust``
    The specified-insensitivity shaper (:func:`stackercrane.motion.robust_shaper`)
    over the band of f1 across every level of the rack widened by the
    frequency uncertainty u (default 2 %): one shaper for the whole rack.
``fastest``
    The robust fastest move of :func:`stackercrane.control.fastest.fastest_move`
    for the travel distance, bounded on the constant-load models at the
    rack's lowest, middle and highest level (residual sway within the fork
    tolerance at those heights over the frequency band): one LP per distance
    (5 to 20 s of CPU each on the paper's crane), independent of the level,
    run on worker processes (``rack_cycles(workers=...)``) or computed at a
    few distances and interpolated along the distance
    (``rack_cycles(fastest_samples=...)``).

``cascade``
    The cascaded drive loop of the frame (position P, speed PI:
    :class:`stackercrane.control.closedloop.CascadeLoop`, default
    :func:`default_cascade`) following the unshaped profile as its reference,
    the frame force-driven, every move of one hoist at once
    (:class:`.loop_engine.CascadeBatch`, the loop of
    :func:`stackercrane.control.varying.closed_loop_hoisting` with its
    feedforward; :func:`.engine.closed_loop_leg` runs that engine one move at
    a time, 7 to 15 s of CPU per move); the fork error adds the frame's
    position error.  About 10 ms of CPU per move on the paper's crane.

``rigid`` is the reference of a rigid mast: the unshaped profiles, no waiting.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ...core.reprs import concise_repr
from ...core.validation import ParameterError

if TYPE_CHECKING:
    from ...crane.parameters import Crane
    from ...motion import Profile
    from .rack import Rack

__all__ = [
    "SHAPED",
    "STRATEGIES",
    "HeldFrequencies",
    "Planner",
    "UnitShapers",
    "check_strategies",
    "default_cascade",
]

#: every travel strategy, in the order of the tables
STRATEGIES = ("unshaped", "zv", "zvd", "ei", "robust", "fastest", "cascade")
#: the strategies whose profiles are built from shapers (fast over a whole rack)
SHAPED = ("unshaped", "zv", "zvd", "ei", "robust")
#: points of the table of the first held frequency over the load range
TABLE_POINTS = 13
#: relative frequency uncertainty of the robust shaper's band
DEFAULT_UNCERTAINTY = 0.02


def default_cascade(crane: Crane):
    """The cascade drive loop of the ``cascade`` strategy for ``crane``.

    Position gain K_x = 1 1/s; the speed PI loop K_p = 20 m (N s/m per kg
    of the crane's total mass m: a speed bandwidth of about 20 rad/s) and
    K_i = K_p / 2 (N/m); continuous, no force limit (the closed loop while
    hoisting takes linear loops only).
    """
    from .engine import cascade_loop

    kp = 20.0 * float(crane.total_mass)
    return cascade_loop(1.0, kp, 0.5 * kp)


def check_strategies(strategies: object) -> tuple[str, ...]:
    """The strategies asked for, each known, without repetition."""
    if isinstance(strategies, str):
        strategies = [s.strip() for s in strategies.split(",") if s.strip()]
    try:
        names = tuple(strategies)  # type: ignore[arg-type]
    except TypeError:
        raise ParameterError(
            "strategies", f"must be names among {', '.join(STRATEGIES)}", strategies
        ) from None
    if not names:
        raise ParameterError("strategies", f"must name at least one of {', '.join(STRATEGIES)}")
    for s in names:
        if s not in STRATEGIES:
            raise ParameterError("strategies", f"must be among {', '.join(STRATEGIES)}", s)
    if len(set(names)) != len(names):
        raise ParameterError("strategies", "must not repeat a strategy", list(names))
    return names


@dataclass(frozen=True, eq=False)
class HeldFrequencies:
    """First held natural frequency f1(h) (Hz) and damping ratio ζ1(h) over the load range.

    Exact values (:meth:`stackercrane.crane.multibody.MultiBodyModel.modes`, held
    base) at ``TABLE_POINTS`` load positions, interpolated by not-a-knot cubic
    splines in between.
    """

    heights: np.ndarray
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray

    def __repr__(self) -> str:
        return concise_repr(self, "heights", "frequency_hz")

    @classmethod
    def of(cls, crane: Crane, points: int = TABLE_POINTS) -> HeldFrequencies:
        lo, hi = crane.lifting_carriage.position_range
        h = np.linspace(lo, hi, points) if hi > lo else np.array([lo])
        f = np.empty(h.size)
        z = np.empty(h.size)
        for i, hh in enumerate(h):
            md = crane.model(load_position=float(hh)).modes(1, base="held")
            f[i], z[i] = float(md.frequencies_hz[0]), float(md.damping_ratios[0])
        return cls(h, f, z)

    def __call__(self, h: object) -> tuple[np.ndarray, np.ndarray]:
        """(f1, ζ1) at load positions ``h`` (m), clipped to the table's range."""
        hh = np.clip(np.asarray(h, dtype=np.float64), self.heights[0], self.heights[-1])
        if self.heights.size < 4:
            return np.interp(hh, self.heights, self.frequency_hz), np.interp(
                hh, self.heights, self.damping_ratio
            )
        return self._splines[0](hh), self._splines[1](hh)

    def __post_init__(self) -> None:
        if self.heights.size >= 4:
            from scipy.interpolate import CubicSpline

            splines = (
                CubicSpline(self.heights, self.frequency_hz),
                CubicSpline(self.heights, self.damping_ratio),
            )
            object.__setattr__(self, "_splines", splines)


@dataclass(frozen=True, eq=False)
class UnitShapers:
    """Designs of one shaper kind at 1 Hz over a range of damping ratios, interpolated.

    A classical shaper's equations are in the dimensionless time ω t for a
    given damping ratio ζ, so the design for f1 is the design at 1 Hz with
    its times divided by f1.  Its impulse times and amplitudes are smooth
    functions of ζ: they are designed exactly
    (:func:`stackercrane.motion.shaper`) at ``NODES`` Chebyshev points of
    [ζ_lo, ζ_hi] and interpolated by the polynomial through them (the
    amplitudes still sum to 1: the interpolation is linear in the nodes'
    values).  The tests measure the interpolation error against exact
    designs (below 1e-9 of the period in time, 1e-9 in amplitude).  A ratio
    outside the range is designed exactly.
    """

    kind: str
    lo: float
    hi: float
    nodes: np.ndarray
    times: np.ndarray  # (nodes, impulses), s at 1 Hz
    amplitudes: np.ndarray  # (nodes, impulses)

    def __repr__(self) -> str:
        return concise_repr(self, "kind", "lo", "hi", "nodes")

    #: Chebyshev points of the interpolation
    NODES = 9

    @classmethod
    def design(cls, kind: str, lo: float, hi: float) -> UnitShapers:
        """Exact designs of ``kind`` at the Chebyshev points of [lo, hi] (damping ratios)."""
        from ...motion import shaper

        lo, hi = float(lo), float(hi)
        if not hi > lo:
            hi = lo + max(1e-6, 1e-3 * lo)
        k = np.arange(cls.NODES)
        x = np.cos(np.pi * (2 * k + 1) / (2 * cls.NODES))[::-1]
        z = 0.5 * (lo + hi) + 0.5 * (hi - lo) * x
        shp = [shaper(kind, frequency_hz=1.0, damping_ratio=float(v)) for v in z]
        return cls(
            kind,
            lo,
            hi,
            z,
            np.array([sh.times for sh in shp]),
            np.array([sh.amplitudes for sh in shp]),
        )

    def __call__(self, zeta: object) -> tuple[np.ndarray, np.ndarray]:
        """Impulse times (s, at 1 Hz) and amplitudes for damping ratios ``zeta``, (n, impulses)."""
        from ...motion import shaper

        z = np.atleast_1d(np.asarray(zeta, dtype=np.float64))
        t = _barycentric(self.nodes, self.times, z)
        a = _barycentric(self.nodes, self.amplitudes, z)
        out = (z < self.lo) | (z > self.hi)
        for i in np.flatnonzero(out):
            sh = shaper(self.kind, frequency_hz=1.0, damping_ratio=float(z[i]))
            t[i], a[i] = sh.times, sh.amplitudes
        return t, a


def _barycentric(nodes: np.ndarray, values: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The polynomial through (nodes, values (n, p)) at x, barycentric form (exact at nodes)."""
    diff = nodes[:, None] - nodes[None, :]
    np.fill_diagonal(diff, 1.0)
    w = 1.0 / np.prod(diff, axis=1)
    dx = x[:, None] - nodes[None, :]
    hit = dx == 0.0
    dx[hit] = 1.0
    c = w[None, :] / dx
    out = (c @ values) / np.sum(c, axis=1)[:, None]
    r, k = np.nonzero(hit)
    out[r] = values[k]
    return out


@dataclass(frozen=True)
class _FastestTask:
    """One fastest move for a worker process (picklable)."""

    index: int
    crane: object
    distance: float
    limits: tuple[float, float, float]
    tolerance: float
    heights: list[float]


def _fastest_task(task: _FastestTask):
    from ..sweep.run import single_blas_thread
    from .engine import fastest_profile

    with single_blas_thread():
        models = [task.crane.model(load_position=h) for h in task.heights]  # type: ignore[attr-defined]
        return fastest_profile(models, task.distance, task.limits, task.tolerance, task.heights)


class Planner:
    """Builds the travel of every strategy for a move (cached where shared).

    Parameters
    ----------
    crane : Crane
        The crane as it moves (with or without its payload).
    rack : Rack
    uncertainty : float
        Relative frequency uncertainty of the robust strategies.
    shapers : dict, optional
        Interpolated unit designs per kind (:class:`UnitShapers`) to share
        between planners (e.g. of the crane laden and empty).
    """

    def __init__(
        self,
        crane: Crane,
        rack: Rack,
        uncertainty: float = DEFAULT_UNCERTAINTY,
        shapers: dict | None = None,
    ) -> None:
        self.crane = crane
        self.rack = rack
        self.uncertainty = float(uncertainty)
        self.table = HeldFrequencies.of(crane)
        self._robust = None
        self._fastest: dict[float, Profile] = {}
        self._base: dict[float, object] = {}
        self._robust_travel: dict[float, object] = {}
        self._units = {} if shapers is None else shapers
        #: damping-ratio range the unit designs cover (None: this crane's, :meth:`zeta_range`)
        self.design_span: tuple[float, float] | None = None

    def zeta_range(self) -> tuple[float, float]:
        """Range of the first held damping ratio over the load range (dense samples)."""
        h = np.linspace(self.table.heights[0], self.table.heights[-1], 401)
        z = self.table(h)[1]
        return float(np.min(z)), float(np.max(z))

    def units(self, kind: str) -> UnitShapers:
        """The interpolated unit designs of ``kind`` covering this crane's damping ratios.

        With :attr:`design_span` set (e.g. to the range of the crane laden and
        empty, whose planners share the designs), the designs cover that range,
        so that they do not depend on which planner asked first.
        """
        lo, hi = self.zeta_range() if self.design_span is None else self.design_span
        u = self._units.get(kind)
        if u is None or lo < u.lo or hi > u.hi:
            if u is not None:
                lo, hi = min(lo, u.lo), max(hi, u.hi)
            pad = 0.01 * (hi - lo) + 1e-6
            u = UnitShapers.design(kind, max(lo - pad, 0.0), hi + pad)
            self._units[kind] = u
        return u

    def unshaped(self, distance: float) -> Profile | None:
        from ...motion import point_to_point

        if distance <= 0.0:
            return None
        v, a, j = self.rack.travel.as_tuple()
        return point_to_point(float(distance), v_max=v, a_max=a, j_max=j)

    def base(self, distance: float):
        """The unshaped :class:`~.engine.Travel` for ``distance`` m (cached)."""
        from .engine import Travel

        key = round(float(distance), 9)
        if key not in self._base:
            self._base[key] = Travel.from_profile(self.unshaped(float(distance)))
        return self._base[key]

    def design(self, kind: str, frequency_hz: float, damping_ratio: float):
        """Shaper ``kind`` for f1 (Hz) and ζ1 (the interpolated design at 1 Hz, times / f1)."""
        from ...motion import Shaper

        t, a = self.units(kind)(float(damping_ratio))
        f = float(frequency_hz)
        v_tol = 0.05 if kind in ("ei", "2ei") else None
        return Shaper(t[0] / f, a[0], kind, (f,), (float(damping_ratio),), v_tol)

    def scheduled(self, kind: str, distances: np.ndarray, hoist: Profile):
        """Impulse times (s) and amplitudes of the scheduled shapers for many travels.

        The rule of :func:`stackercrane.response.hoisting.scheduled_shaper` with
        ``schedule="mean"``: f1 and ζ1 at the load position at the start, then
        four fixed-point iterations of the mean of f1 and ζ1 over 16 times
        spanning the shaped travel.  Returns (times (n, I), amplitudes (n, I)).
        """
        units = self.units(kind)
        d = np.asarray(distances, dtype=np.float64)
        ends = np.array([self.base(float(x)).end_time for x in d])

        def h_at(t):
            if not hoist.n_segments:
                return np.full(np.shape(t), float(hoist.rest_position))
            tt = np.clip(t, hoist.start_time, hoist.end_time)
            return np.asarray(hoist.position(tt.ravel())).reshape(np.shape(t))

        f, z = self.table(h_at(np.zeros(d.size)))
        t1, a1 = units(z)
        for _ in range(4):
            dur = t1[:, -1] / f
            ts = np.linspace(0.0, 1.0, 16)[None, :] * (ends + dur)[:, None]
            fs, zs = self.table(h_at(ts))
            f, z = np.mean(fs, axis=1), np.mean(zs, axis=1)
            t1, a1 = units(z)
        return t1 / f[:, None], a1

    def _scheduled(self, kind: str, base: Profile, hoist: Profile):
        from ...motion import Shaper

        t, a = self.scheduled(kind, np.array([base.distance]), hoist)
        return Shaper(t[0], a[0], kind)

    def robust(self):
        """The robust shaper over the rack's levels (one for the rack)."""
        if self._robust is None:
            from ...motion import robust_shaper

            levels = self.rack.level_positions
            hs = np.linspace(levels[0], levels[-1], 33)
            f, z = self.table(hs)
            u = self.uncertainty
            self._robust = robust_shaper(
                float(np.min(f)) * (1.0 - u),
                float(np.max(f)) * (1.0 + u),
                damping_ratio=float(np.mean(z)),
            )
        return self._robust

    def fastest(self, distance: float) -> Profile | None:
        from .engine import fastest_profile

        if distance <= 0.0:
            return None
        key = round(float(distance), 9)
        if key not in self._fastest:
            lv = self.rack.level_positions
            hs = sorted({float(lv[0]), float(lv[lv.size // 2]), float(lv[-1])})
            models = [self.crane.model(load_position=h) for h in hs]
            self._fastest[key] = fastest_profile(
                models,
                float(distance),
                self.rack.travel.as_tuple(),
                self.rack.tolerance,
                hs,
            )
        return self._fastest[key]

    def prefetch_fastest(self, distances: object, session: object = None) -> None:
        """Compute the fastest moves for ``distances`` (m) at once, on a study backend.

        The linear programs are independent, one per distance; with a
        :class:`~stackercrane.studies.sweep.backends.Session` (processes or
        Dask) they run on its workers, otherwise here one after the other.
        """
        d = np.unique(np.round(np.abs(np.asarray(distances, dtype=np.float64)).ravel(), 9))
        todo = [float(x) for x in d if x > 0.0 and float(x) not in self._fastest]
        if not todo:
            return
        if session is None or len(todo) == 1:
            for x in todo:
                self.fastest(x)
            return
        lv = self.rack.level_positions
        hs = sorted({float(lv[0]), float(lv[lv.size // 2]), float(lv[-1])})
        tasks = [
            _FastestTask(i, self.crane, x, self.rack.travel.as_tuple(), self.rack.tolerance, hs)
            for i, x in enumerate(todo)
        ]
        for i, prof in session.compute(_fastest_task, tasks, key="fastest-move"):  # type: ignore[attr-defined]
            self._fastest[todo[i]] = prof

    def fastest_known(self) -> dict[float, Profile | None]:
        """The fastest moves computed so far, by distance (m, rounded to 1e-9)."""
        return dict(self._fastest)

    def add_fastest(self, profiles: dict[float, Profile | None]) -> None:
        """Take fastest moves computed elsewhere (:meth:`fastest_known` of the same crane's)."""
        self._fastest.update(profiles)

    def travels(self, strategy: str, distances: object, hoist: Profile) -> list:
        """:class:`~.engine.Travel` of ``strategy`` for each distance (m, >= 0) with ``hoist``."""
        from .engine import Travel

        d = np.abs(np.asarray(distances, dtype=np.float64)).ravel()
        bases = [self.base(float(x)) for x in d]
        if strategy in ("unshaped", "rigid"):
            return bases
        if strategy in ("zv", "zvd", "ei"):
            moving = np.flatnonzero(d > 0.0)
            out = list(bases)
            if moving.size:
                t, a = self.scheduled(strategy, d[moving], hoist)
                for i, j in enumerate(moving):
                    out[j] = bases[j].shaped(t[i], a[i])
            return out
        if strategy == "robust":
            shp = self.robust()
            out = []
            for x, b in zip(d, bases, strict=True):
                key = round(float(x), 9)
                if key not in self._robust_travel:
                    self._robust_travel[key] = b.shaped(shp.times, shp.amplitudes)
                out.append(self._robust_travel[key])
            return out
        if strategy == "fastest":
            return [Travel.from_profile(self.fastest(float(x))) for x in d]
        raise ParameterError("strategy", f"must be among {', '.join(STRATEGIES)}", strategy)

    def profile(self, strategy: str, distance: float, hoist: Profile) -> Profile | None:
        """Travel profile (from t = 0) of ``strategy`` over ``distance`` m (>= 0) with ``hoist``."""
        base = self.unshaped(distance)
        if base is None or strategy in ("unshaped", "rigid"):
            return base
        if strategy in ("zv", "zvd", "ei"):
            return base.shaped(self._scheduled(strategy, base, hoist))
        if strategy == "robust":
            return base.shaped(self.robust())
        if strategy == "fastest":
            return self.fastest(distance)
        raise ParameterError("strategy", f"must be among {', '.join(STRATEGIES)}", strategy)
