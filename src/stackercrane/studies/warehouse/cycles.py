"""Cycles, mean cycle times, throughput and energy of a crane in its rack.

A **leg** is one move between two points (the I/O point, a compartment, a
FEM 9.851 reference point): travel and hoist start together, each
time-optimal within its limits (the travel by the strategy,
:mod:`~stackercrane.studies.warehouse.strategies`), and the leg ends when
the fork may extend (the fork-ready time,
:mod:`~stackercrane.studies.warehouse.engine`).  Unit loads are carried on the legs where
the cycle carries them (the crane's payload), the other legs run empty
(payload 0).  Each leg starts with the mast at rest.

Cycles (handling times t_pick, t_drop of the rack):

* single command, storage: pick at I/O, I/O → c laden, drop, c → I/O empty;
  retrieval: I/O → c empty, pick, c → I/O laden, drop.  The **single-command
  cycle time** of compartment c is the mean of the two.
* dual command: pick at I/O, I/O → A laden, drop, A → B empty, pick,
  B → I/O laden, drop.
* FEM 9.851: the single cycle is the mean of the storage cycles to P1 and to
  P2, the double cycle I/O → P1 → P2 → I/O (points of :meth:`Rack.fem_targets`).

Under random storage every compartment is equally likely: the mean single
cycle is the exact mean over the grid; the mean dual cycle is estimated by
a two-stage Monte Carlo (``level_pairs`` pairs of levels drawn uniformly,
``column_pairs`` pairs of columns within each; A ≠ B), whose 95 %
confidence half-width is 1.96 times the standard error of the level-pair
means.  Throughput is 3600 s/h over the mean cycle time.

The ``fastest`` strategy's profile depends on the travel distance only; with
``fastest_samples`` its legs are computed exactly at that many distances
spread over the rack and every leg quantity is interpolated along the
distance (PCHIP) for each hoist.  The ``cascade`` strategy runs the
closed loops of every distance of one hoist together
(:class:`.loop_engine.CascadeBatch`).

The mast's loads per leg (:data:`LEG_FIELDS`): the largest bending moment,
shear and stress at the foot (and at ``heights``), the smallest wheel loads
and lift margin and the largest traction utilisation, over the move and its
decay up to the fork-ready time (:mod:`~stackercrane.studies.warehouse.engine`);
a cycle's are the worst of its legs, the summary's the worst over the rack.
With ``traction`` the legs whose drive force exceeds μ × the driven wheel
load are counted per strategy.

Energy per leg (J): the mechanical work of the travel drive ∫ F v dt split
into motoring (F v > 0) and braking (F v < 0), of the hoist the same with
its power m_c (g + ḧ) ḣ + N ḣ ∂w/∂h; electrical energy
W⁺/η - η ρ |W⁻| with the drive's efficiency η and recovered fraction ρ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from ...core.reprs import concise_repr
from ...core.validation import ParameterError, check_integer
from . import engine
from .strategies import SHAPED, Planner, check_strategies, default_cascade

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    from ...crane.parameters import Crane
    from .rack import Rack

__all__ = [
    "LEG_FIELDS",
    "Legs",
    "RackCycles",
    "dual_draws",
    "fastest_distances",
    "mean_cycle_time",
    "rack_cycles",
    "throughput",
]

#: quantities of a leg, arrays of one shape
LEG_FIELDS = (
    "time",  # fork-ready time, s
    "motion_end",  # end of both axes, s
    "waiting",  # fork waiting for the mast, s
    "energy",  # electrical energy (travel + hoist), J
    "travel_energy",  # electrical, J
    "hoist_energy",  # electrical, J
    "peak_force",  # N
    "rms_force",  # N
    "peak_power",  # travel drive, W
    "peak_foot_moment",  # |bending moment| at the mast foot, N·m
    "peak_foot_shear",  # |shear force| at the mast foot, N
    "peak_foot_stress",  # |extreme-fibre stress| M/W at the mast foot, Pa (nan without W)
    "min_lift_margin",  # min over the wheels of load / static load (<= 0: a wheel lifts)
    "peak_traction",  # |F| / (μ N_drive) (inf: the driven wheels lift)
    "peak_moments",  # (..., k) |bending moment| at every height of the rack's loads, N·m
    "peak_stresses",  # (..., k) |stress| there, Pa
    "min_front_wheel_load",  # smallest load of the front wheel block, N
    "min_rear_wheel_load",  # smallest load of the rear wheel block, N
)
#: leg quantities that are the worst of a cycle's legs by their minimum (the others by maximum)
_SMALLEST = ("min_lift_margin", "min_front_wheel_load", "min_rear_wheel_load")
#: leg quantities whose cycle value is the worst of its legs
WORST_FIELDS = (
    "peak_force",
    "peak_power",
    "peak_foot_moment",
    "peak_foot_shear",
    "peak_foot_stress",
    "min_lift_margin",
    "peak_traction",
    "peak_moments",
    "peak_stresses",
    "min_front_wheel_load",
    "min_rear_wheel_load",
)


@dataclass(frozen=True, eq=False)
class Legs:
    """Quantities of many legs (arrays of one shape, module :data:`LEG_FIELDS`).

    The structural peaks are those of :class:`.engine.MoveBatch` (during the
    move and its free decay up to the fork-ready time); ``peak_moments`` and
    ``peak_stresses`` have a trailing axis over the heights of the rack's
    loads (the mast foot first).  Legs that are not simulated on the mast
    (the ``cascade`` loop) carry nan there.
    """

    time: np.ndarray
    motion_end: np.ndarray
    waiting: np.ndarray
    energy: np.ndarray
    travel_energy: np.ndarray
    hoist_energy: np.ndarray
    peak_force: np.ndarray
    rms_force: np.ndarray
    peak_power: np.ndarray
    peak_foot_moment: np.ndarray
    peak_foot_shear: np.ndarray
    peak_foot_stress: np.ndarray
    min_lift_margin: np.ndarray
    peak_traction: np.ndarray
    peak_moments: np.ndarray
    peak_stresses: np.ndarray
    min_front_wheel_load: np.ndarray
    min_rear_wheel_load: np.ndarray

    def __repr__(self) -> str:
        return concise_repr(self, shape=self.time.shape)


def _electric(positive: np.ndarray, negative: np.ndarray, eff: float, rec: float) -> np.ndarray:
    return positive / eff + eff * rec * negative


def fastest_distances(rack: Rack, samples: int) -> np.ndarray:
    """Travel distances (m) at which ``fastest_samples`` computes the fastest strategy exactly.

    ``samples`` distances evenly spread from the shortest to the longest travel
    of the rack (I/O to a compartment or FEM point and between two of them);
    a travel of zero length is no travel, and those legs are computed exactly.
    """
    xs = np.concatenate((rack.column_positions, rack.fem_targets()[:, 0]))
    pts = np.concatenate((xs, [float(rack.io[0])]))
    gaps = np.abs(pts[:, None] - pts[None, :]).ravel()
    gaps = gaps[gaps > 1e-9 * max(float(np.max(gaps)), 1.0)]
    lo, hi = float(np.min(gaps)), float(np.max(gaps))
    return np.linspace(lo, max(hi, lo * (1.0 + 1e-6)), int(samples))


class _Context:
    """The crane laden and empty, their mechanics and planners (built once)."""

    def __init__(
        self,
        crane: Crane,
        rack: Rack,
        modes: int,
        cascade: object = None,
        fastest_samples: int | None = None,
        heights: object = (),
        wheels: object = None,
    ) -> None:
        rack.for_crane(crane)
        self.modes = modes
        self.cascade_given = cascade
        self.fastest_samples = fastest_samples
        self.heights_given = heights
        self.wheels = wheels
        self.fastest_grid = (
            None if fastest_samples is None else fastest_distances(rack, fastest_samples)
        )
        lc = crane.lifting_carriage
        self.rack = rack
        self.crane = {True: crane, False: replace(crane, lifting_carriage=replace(lc, payload=0.0))}
        self.mech = {
            k: engine.mechanics(c, modes, (0.0, *np.atleast_1d(heights)), wheels)
            for k, c in self.crane.items()
        }
        self.heights = self.mech[True].loads.heights
        shared: dict = {}  # the unit shaper designs, shared by the two planners
        self.plan = {k: Planner(c, rack, shapers=shared) for k, c in self.crane.items()}
        spans = [p.zeta_range() for p in self.plan.values()]
        for p in self.plan.values():  # one design range whatever the order of the legs
            p.design_span = (min(a for a, _ in spans), max(b for _, b in spans))
        self._rigid_travel: dict[tuple[bool, float], tuple[float, ...]] = {}
        self.cascade = {
            k: default_cascade(crane) if cascade is None else cascade for k in self.crane
        }

    def hoist(self, h0: float, h1: float):
        from ...motion import point_to_point

        v, a, j = self.rack.hoist.as_tuple()
        return point_to_point(float(h1 - h0), v_max=v, a_max=a, j_max=j, start=float(h0))

    def legs(
        self,
        strategies: Sequence[str],
        h0: float,
        h1: float,
        distances: np.ndarray,
        laden: bool,
        *,
        hoist=None,
        exact: bool = False,
    ) -> dict[str, Legs]:
        """Legs with the hoist h0 → h1 over the travel ``distances`` (m), per strategy."""
        dist = np.abs(np.asarray(distances, dtype=np.float64))
        hoist = self.hoist(h0, h1) if hoist is None else hoist
        plan = self.plan[laden]
        drive = self.rack.drive
        out: dict[str, Legs] = {}
        run = [s for s in strategies if s not in ("rigid", "cascade")]
        grid = self.fastest_grid
        interpolate = "fastest" in run and grid is not None and not exact
        if interpolate:
            run.remove("fastest")
        profiles = [tr for s in run for tr in plan.travels(s, dist, hoist)]
        if run:
            b = engine.propagate(self.mech[laden], hoist, profiles, self.rack.tolerance)
        n = dist.size
        for i, s in enumerate(run):
            sl = slice(i * n, (i + 1) * n)
            te = _electric(
                b.travel_positive[sl],
                b.travel_negative[sl],
                drive.travel_efficiency,
                drive.recovery,
            )
            he = _electric(
                b.hoist_positive[sl], b.hoist_negative[sl], drive.hoist_efficiency, drive.recovery
            )
            out[s] = Legs(
                time=b.fork_ready[sl],
                motion_end=b.motion_end[sl],
                waiting=b.waiting[sl],
                energy=te + he,
                travel_energy=te,
                hoist_energy=he,
                peak_force=b.peak_force[sl],
                rms_force=b.rms_force[sl],
                peak_power=b.peak_power[sl],
                **_structure_fields(b, sl),
            )
        if interpolate:
            out["fastest"] = self._interpolated(hoist, dist, laden)
        if "rigid" in strategies:
            out["rigid"] = self._rigid(hoist, dist, laden)
        if "cascade" in strategies:
            out["cascade"] = self._cascade(hoist, dist, laden)
        return out

    def _interpolated(self, hoist, dist: np.ndarray, laden: bool) -> Legs:
        """The fastest strategy at the grid's distances, interpolated (PCHIP) at ``dist``.

        The motion ends when the later axis ends: the travel's duration (smooth
        in the distance) is interpolated and the hoist's is exact, so the kink
        of max(travel, hoist) is not smoothed over; the waiting, energies and
        forces are interpolated.
        """
        from scipy.interpolate import PchipInterpolator

        grid = self.fastest_grid
        zero = dist <= 0.0
        both = np.concatenate((grid, dist[zero]))
        exact = self.legs(("fastest",), 0.0, 0.0, both, laden, hoist=hoist, exact=True)
        legs = Legs(**{f: getattr(exact["fastest"], f)[: grid.size] for f in LEG_FIELDS})
        rest = {f: getattr(exact["fastest"], f)[grid.size :] for f in LEG_FIELDS}
        t_h = hoist.duration if hoist.n_segments else 0.0
        travel = np.array([tr.end_time for tr in self.plan[laden].travels("fastest", grid, hoist)])

        def at(values: np.ndarray) -> np.ndarray:
            finite = np.isfinite(values)
            if np.all(finite):
                return PchipInterpolator(grid, values)(dist)
            # a lifted drive wheel (inf) or no section modulus (nan) at a grid distance:
            # interpolated between finite values, and not finite where a bracketing one is not
            out = PchipInterpolator(grid, np.where(finite, values, 0.0))(dist)
            i = np.clip(np.searchsorted(grid, dist), 1, grid.size - 1)
            bad = ~(finite[i] & finite[i - 1])
            return np.where(bad, np.maximum(values[i], values[i - 1]), out)

        out = {f: at(getattr(legs, f)) for f in LEG_FIELDS}
        out["motion_end"] = np.maximum(np.maximum(at(travel), 0.0), t_h)
        out["waiting"] = np.maximum(out["waiting"], 0.0)
        out["time"] = out["motion_end"] + out["waiting"]
        for f in LEG_FIELDS:
            out[f][zero] = rest[f]
        return Legs(**out)

    def _cascade(self, hoist, dist: np.ndarray, laden: bool) -> Legs:
        """The cascaded drive loop, every distance of one hoist at once (strategies notes).

        The batched closed loop of :mod:`.loop_engine`; where its closed form
        of the feedforward does not apply (module notes there), one closed-loop
        move per distance (:func:`.engine.closed_loop_leg`).
        """
        from .loop_engine import CascadeBatch

        plan = self.plan[laden]
        drive = self.rack.drive
        k = self.heights.size
        if dist.size == 0:
            return Legs(**{f: np.zeros((0, k) if f in _PER_HEIGHT else 0) for f in LEG_FIELDS})
        batches = self.__dict__.setdefault("_cascade_batches", {})
        if laden not in batches:
            batches[laden] = CascadeBatch(self.crane[laden], self.mech[laden], self.cascade[laden])
        batch = batches[laden]
        if batch.applies(hoist):
            b = batch.run(hoist, [plan.base(float(d)) for d in dist], self.rack.tolerance)
            col = {
                "fork_ready": b.fork_ready,
                "motion_end": b.motion_end,
                "peak_force": b.peak_force,
                "rms_force": b.rms_force,
                "peak_power": b.peak_power,
                "travel_positive": b.travel_positive,
                "travel_negative": b.travel_negative,
                "hoist_positive": b.hoist_positive,
                "hoist_negative": b.hoist_negative,
            }
        else:
            rows = [
                engine.closed_loop_leg(
                    self.crane[laden],
                    plan.unshaped(float(d)),
                    hoist,
                    self.cascade[laden],
                    self.rack.tolerance,
                    self.modes,
                )
                for d in dist
            ]
            col = {q: np.array([r[q] for r in rows]) for q in rows[0]}
        te = _electric(
            col["travel_positive"],
            col["travel_negative"],
            drive.travel_efficiency,
            drive.recovery,
        )
        he = _electric(
            col["hoist_positive"], col["hoist_negative"], drive.hoist_efficiency, drive.recovery
        )
        return Legs(
            time=col["fork_ready"],
            motion_end=col["motion_end"],
            waiting=col["fork_ready"] - col["motion_end"],
            energy=te + he,
            travel_energy=te,
            hoist_energy=he,
            peak_force=col["peak_force"],
            rms_force=col["rms_force"],
            peak_power=col["peak_power"],
            # the closed loop's structure is not part of the leg (not simulated on the mast)
            **{
                f: np.full((dist.size, k) if f in _PER_HEIGHT else dist.size, np.nan)
                for f in _STRUCTURE
            },
        )

    def _rigid(self, hoist, dist: np.ndarray, laden: bool) -> Legs:
        """A rigid mast: unshaped profiles, no waiting, rigid-body work (4001 samples per axis)."""
        plan = self.plan[laden]
        crane = self.crane[laden]
        m = crane.total_mass
        mc = crane.lifting_carriage.total_mass
        g = float(crane.model_options.gravity_acceleration)
        drive = self.rack.drive
        t_h = hoist.duration if hoist.n_segments else 0.0
        lr = self.mech[laden].loads
        k = lr.count
        res = {f: np.zeros((dist.size, k) if f in _PER_HEIGHT else dist.size) for f in LEG_FIELDS}
        res["min_lift_margin"][:] = 1.0
        res["min_front_wheel_load"][:], res["min_rear_wheel_load"][:] = lr.static(mc)
        if t_h > 0:
            th = np.linspace(0.0, t_h, 4001)
            ph = mc * (g + hoist.acceleration(th)) * hoist.velocity(th)
            hp, hn = _trapz(np.maximum(ph, 0), th), _trapz(np.minimum(ph, 0), th)
        else:
            hp = hn = 0.0
        tp = np.zeros(dist.size)
        tn = np.zeros(dist.size)
        for j, d in enumerate(dist):
            tr = plan.base(float(d))
            tt = tr.end_time
            res["time"][j] = res["motion_end"][j] = max(tt, t_h)
            if tr.moves:
                key = (laden, round(float(d), 9))
                if key not in self._rigid_travel:
                    t = np.linspace(0.0, tt, 4001)
                    a, v = tr.kinematics(t)
                    F = m * a
                    P = F * v
                    self._rigid_travel[key] = (
                        _trapz(np.maximum(P, 0), t),
                        _trapz(np.minimum(P, 0), t),
                        float(np.max(np.abs(F))),
                        _trapz(F**2, t),
                        float(np.max(P)),
                    )
                tp[j], tn[j], peak, f2, pp = self._rigid_travel[key]
                res["peak_force"][j] = peak
                res["rms_force"][j] = math.sqrt(f2 / max(res["time"][j], 1e-300))
                res["peak_power"][j] = pp
                for f, v in _rigid_structure(lr, mc, m, tr, hoist, tt).items():
                    res[f][j] = v
        res["peak_stresses"] = res["peak_moments"] / lr.section_modulus[None, :]
        res["peak_foot_stress"] = res["peak_stresses"][:, 0].copy()
        res["travel_energy"] = _electric(tp, tn, drive.travel_efficiency, drive.recovery)
        res["hoist_energy"] = np.full(
            dist.size, _electric(hp, hn, drive.hoist_efficiency, drive.recovery)
        )
        res["energy"] = res["travel_energy"] + res["hoist_energy"]
        return Legs(**res)


def _trapz(y: np.ndarray, x: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


#: the structural leg quantities, and those with a trailing axis over the heights
_STRUCTURE = LEG_FIELDS[9:]
_PER_HEIGHT = ("peak_moments", "peak_stresses")


def _structure_fields(b: engine.MoveBatch, sl: slice) -> dict[str, np.ndarray]:
    """The structural leg quantities of the moves ``sl`` of a batch."""
    return {
        "peak_foot_moment": b.peak_moment[sl, 0],
        "peak_foot_shear": b.peak_shear[sl, 0],
        "peak_foot_stress": b.peak_stress[sl, 0],
        "min_lift_margin": b.min_lift_margin[sl],
        "peak_traction": b.peak_traction[sl],
        "peak_moments": b.peak_moment[sl],
        "peak_stresses": b.peak_stress[sl],
        "min_front_wheel_load": b.min_wheel_load[sl, 0],
        "min_rear_wheel_load": b.min_wheel_load[sl, 1],
    }


def _rigid_structure(lr, mc: float, m: float, tr, hoist, tt: float) -> dict[str, object]:
    """Peaks of a rigid mast's loads on 4001 samples of its travel (the move's maps, η = 0).

    With the mast rigid every node and the carriage accelerate with the
    frame: M(z) = moment_frame a - [h > z] m_c (h - z) a and the wheel loads
    likewise (:class:`.engine.LoadRows`), the drive force m a.
    """
    t = np.linspace(0.0, tt, 4001)
    a, _v = tr.kinematics(t)
    h = np.asarray(hoist.position(t), dtype=np.float64) if hoist.n_segments else None
    if h is None:
        h = np.full(t.size, float(hoist.rest_position))
    z = lr.heights
    on = h[:, None] > z[None, :]
    moment = a[:, None] * (lr.moment_frame[None] - np.where(on, mc * (h[:, None] - z), 0.0))
    shear = a[:, None] * (lr.shear_frame[None] - np.where(on, mc, 0.0))
    front0, rear0 = lr.static(mc)
    df = a * (lr.front_frame - mc * (lr.lever_offset + h) / lr.wheelbase)
    front, rear = front0 + df, rear0 - df
    n_drive = lr.drive[0] * front + lr.drive[1] * rear
    with np.errstate(divide="ignore", invalid="ignore"):
        util = np.where(n_drive > 0.0, np.abs(m * a) / (lr.friction * n_drive), np.inf)
    pm = np.max(np.abs(moment), axis=0)
    ps = pm / lr.section_modulus
    return {
        "peak_foot_moment": pm[0],
        "peak_foot_shear": float(np.max(np.abs(shear[:, 0]))),
        "peak_foot_stress": ps[0],
        "min_lift_margin": float(min(np.min(front) / front0, np.min(rear) / rear0)),
        "peak_traction": float(np.max(util)),
        "peak_moments": pm,
        "peak_stresses": ps,
        "min_front_wheel_load": float(np.min(front)),
        "min_rear_wheel_load": float(np.min(rear)),
    }


def _worst(field_name: str, values: Sequence[np.ndarray]) -> np.ndarray:
    """The worst of a cycle's legs for a quantity of :data:`WORST_FIELDS`."""
    if field_name in _SMALLEST:
        return np.minimum.reduce(list(values))
    return np.maximum.reduce(list(values))


def _combine(legs: Sequence[Legs], handling: float) -> dict[str, np.ndarray]:
    """A cycle from its legs: times and energies add, peaks are the largest, RMS over the cycle."""
    t = sum(leg.time for leg in legs) + handling
    out = {
        "time": t,
        "waiting": sum(leg.waiting for leg in legs),
        "energy": sum(leg.energy for leg in legs),
        "travel_energy": sum(leg.travel_energy for leg in legs),
        "hoist_energy": sum(leg.hoist_energy for leg in legs),
        **{f: _worst(f, [getattr(leg, f) for leg in legs]) for f in WORST_FIELDS},
        "worst_waiting": np.maximum.reduce([leg.waiting for leg in legs]),
    }
    sq = sum(leg.rms_force**2 * leg.time for leg in legs)
    out["rms_force"] = np.sqrt(sq / np.maximum(t, 1e-300))
    return out


@dataclass(frozen=True, eq=False)
class RackCycles:
    """Cycle times, throughput and energy of a crane in its rack, per strategy (all SI).

    Attributes
    ----------
    strategies : tuple of str
    single : dict of str to dict of str to ndarray, shape (levels, columns)
        Per strategy the single-command cycle per compartment: ``time`` (s,
        the mean of storage and retrieval), ``waiting`` (s, fork waiting in
        the cycle), ``worst_waiting`` (s, the longest wait of one leg),
        ``energy`` (J electrical), ``travel_energy``, ``hoist_energy``,
        ``peak_force``, ``rms_force`` (N), ``peak_power`` (W).
    dual : dict of str to dict of str to float
        Per strategy the Monte Carlo estimate of the dual-command cycle:
        ``time`` (s), ``time_ci`` (95 % half-width, s), ``energy`` (J),
        ``energy_ci`` (J), ``worst_waiting`` (s, over the sample); empty
        without dual cycles.
    fem : dict of str to dict of str to float
        Per strategy the FEM 9.851 ``single`` and ``double`` cycle times (s)
        and their energies ``single_energy``, ``double_energy`` (J).
    rack : Rack
    samples : int
        Pairs of compartments of the dual-command estimate.
    heights : ndarray
        Heights of the internal forces in m (the mast foot first): the
        trailing axis of ``peak_moments`` and ``peak_stresses``.
    traction : bool
        Whether the traction is checked as a constraint of the cycles
        (:func:`rack_cycles`'s ``traction``; the summary then counts the
        compartments whose single cycle slips).
    """

    strategies: tuple[str, ...]
    single: dict[str, dict[str, np.ndarray]]
    dual: dict[str, dict[str, float]] = field(default_factory=dict)
    fem: dict[str, dict[str, float]] = field(default_factory=dict)
    rack: object = None
    samples: int = 0
    heights: np.ndarray = field(default_factory=lambda: np.zeros(1))
    traction: bool = False

    def mean_single(self, strategy: str) -> float:
        """Mean single-command cycle time over all compartments, s."""
        return float(np.mean(self.single[strategy]["time"]))

    def throughput(self, strategy: str, cycle: str = "single") -> float:
        """Cycles per hour of ``single``, ``dual``, ``fem_single`` or ``fem_double``."""
        if cycle == "single":
            t = self.mean_single(strategy)
        elif cycle == "dual":
            t = self.dual[strategy]["time"]
        elif cycle in ("fem_single", "fem_double"):
            t = self.fem[strategy][cycle.removeprefix("fem_")]
        else:
            raise ParameterError("cycle", "must be single, dual, fem_single or fem_double", cycle)
        return 3600.0 / t

    def summary(self) -> dict[str, dict[str, float]]:
        """Per strategy the numbers a planner reads (JSON-ready, SI and per hour)."""
        out: dict[str, dict[str, float]] = {}
        for s in self.strategies:
            single = self.single[s]
            row = {
                "mean_single_cycle_s": self.mean_single(s),
                "single_throughput_per_h": self.throughput(s),
                "single_energy_kwh": float(np.mean(single["energy"])) / 3.6e6,
                "single_energy_per_1000_kwh": float(np.mean(single["energy"])) / 3.6e3,
                "worst_fork_waiting_s": float(np.max(single["worst_waiting"])),
                "mean_fork_waiting_s": float(np.mean(single["waiting"])),
                "peak_drive_force_n": float(np.max(single["peak_force"])),
                "rms_drive_force_n": float(np.sqrt(np.mean(single["rms_force"] ** 2))),
                "peak_drive_power_w": float(np.max(single["peak_power"])),
            }
            row.update(self._structure_summary(single))
            if s in self.dual:
                d = self.dual[s]
                row.update(
                    {
                        "mean_dual_cycle_s": d["time"],
                        "mean_dual_cycle_ci_s": d["time_ci"],
                        "dual_throughput_per_h": 3600.0 / d["time"],
                        "dual_energy_kwh": d["energy"] / 3.6e6,
                    }
                )
            if s in self.fem:
                f = self.fem[s]
                row.update(
                    {
                        "fem_single_cycle_s": f["single"],
                        "fem_double_cycle_s": f["double"],
                        "fem_single_throughput_per_h": 3600.0 / f["single"],
                        "fem_double_throughput_per_h": 3600.0 / f["double"],
                        "fem_single_energy_kwh": f["single_energy"] / 3.6e6,
                    }
                )
            out[s] = row
        if "rigid" in out:
            for row in out.values():
                row["sway_cost_single_s"] = (
                    row["mean_single_cycle_s"] - out["rigid"]["mean_single_cycle_s"]
                )
                row["sway_cost_throughput_per_h"] = (
                    out["rigid"]["single_throughput_per_h"] - row["single_throughput_per_h"]
                )
        return out

    def _structure_summary(self, single: dict[str, np.ndarray]) -> dict[str, float]:
        """The structure's worst values over the rack (only finite numbers are given)."""
        from ...core.signals import signal_label

        out: dict[str, float] = {}

        def put(key: str, value: float) -> None:
            if math.isfinite(value):
                out[key] = float(value)

        if "peak_foot_moment" not in single:
            return out
        put("peak_foot_moment_nm", float(np.max(single["peak_foot_moment"])))
        put("peak_foot_shear_n", float(np.max(single["peak_foot_shear"])))
        put("peak_foot_stress_pa", float(np.max(single["peak_foot_stress"])))
        for i, h in enumerate(self.heights[1:], start=1):
            label = signal_label(float(h))
            put(f"peak_moment_{label}_nm", float(np.max(single["peak_moments"][..., i])))
            put(f"peak_stress_{label}_pa", float(np.max(single["peak_stresses"][..., i])))
        margin = single["min_lift_margin"]
        put("min_lift_margin", float(np.min(margin)))
        put("min_front_wheel_load_n", float(np.min(single["min_front_wheel_load"])))
        put("min_rear_wheel_load_n", float(np.min(single["min_rear_wheel_load"])))
        if np.all(np.isfinite(margin)):
            out["wheel_lift_compartments"] = float(np.sum(margin <= 0.0))
        util = single["peak_traction"]
        if not np.any(np.isnan(util)):
            # inf: the driven wheels lift in a leg (the utilisation is undefined there)
            lifted = np.isinf(util)
            if not np.all(lifted):
                out["peak_traction_utilisation"] = float(np.max(util[~lifted]))
            out["drive_lift_compartments"] = float(np.sum(lifted))
        if self.traction and not np.any(np.isnan(util)):
            slips = util > 1.0  # inf: the driven wheels lift
            out["traction_violation_compartments"] = float(np.sum(slips))
            out["traction_violation_fraction"] = float(np.mean(slips))
        return out

    def __repr__(self) -> str:
        return concise_repr(
            self,
            "strategies",
            "samples",
            mean_single={s: round(self.mean_single(s), 3) for s in self.strategies},
        )


@dataclass(frozen=True)
class _LegJob:
    """A batch of legs: one hoist ``h0`` → ``h1`` (m) with many travel ``distances`` (m)."""

    h0: float
    h1: float
    distances: np.ndarray
    laden: bool


@dataclass(frozen=True)
class _LegTask:
    """Batches of legs for a worker: the crane, the rack and everything to rebuild the context."""

    index: int
    crane: Crane
    rack: Rack
    modes: int
    cascade: object
    fastest_samples: int | None
    fastest: dict[bool, dict]
    strategies: tuple[str, ...]
    jobs: tuple[_LegJob, ...]
    heights: object = ()
    wheels: object = None


def _leg_task(task: _LegTask) -> list[dict[str, Legs]]:
    """The legs of every job of ``task`` (in a worker, with one BLAS thread)."""
    from ..sweep.run import single_blas_thread

    with single_blas_thread():
        ctx = _Context(
            task.crane,
            task.rack,
            task.modes,
            task.cascade,
            task.fastest_samples,
            task.heights,
            task.wheels,
        )
        for laden, known in task.fastest.items():
            ctx.plan[laden].add_fastest(known)
        return [ctx.legs(task.strategies, j.h0, j.h1, j.distances, j.laden) for j in task.jobs]


#: batches of legs per task sent to a worker: about this many tasks per worker
_TASKS_PER_WORKER = 3


def dual_draws(
    rack: Rack, level_pairs: int, column_pairs: int, seed: int
) -> list[tuple[int, int, np.ndarray, np.ndarray]]:
    """The two-stage Monte Carlo sample of dual-command cycles (module notes).

    ``level_pairs`` pairs of levels (a, b) drawn uniformly, ``column_pairs``
    pairs of columns within each, A ≠ B (a column drawn again where it would
    be the same compartment); the same seed gives the same draws.

    Returns
    -------
    list of (int, int, ndarray, ndarray)
        Per level pair: the level indices a, b and the column indices of A
        and of B, shape (column_pairs,).
    """
    rng = np.random.default_rng(seed)
    nl, nx = rack.level_positions.size, rack.column_positions.size
    draws = []
    for _ in range(level_pairs):
        la, lb = (int(v) for v in rng.integers(0, nl, size=2))
        ca = rng.integers(0, nx, size=column_pairs)
        cb = rng.integers(0, nx, size=column_pairs)
        if la == lb and nx > 1:  # A ≠ B: redraw the same compartment
            same = ca == cb
            while np.any(same):
                cb[same] = rng.integers(0, nx, size=int(np.sum(same)))
                same = ca == cb
        draws.append((la, lb, ca, cb))
    return draws


def _run_jobs(
    ctx: _Context,
    strategies: tuple[str, ...],
    jobs: list[_LegJob],
    session,
    progress: Callable[[int, int], None] | None,
) -> list[dict[str, Legs]]:
    """The legs of every job, in order, computed here or on the session's workers."""
    known = {laden: ctx.plan[laden].fastest_known() for laden in (True, False)}

    def make_task(index: int, run: tuple) -> _LegTask:
        return _LegTask(
            index,
            ctx.crane[True],
            ctx.rack,
            ctx.modes,
            ctx.cascade_given,
            ctx.fastest_samples,
            known,
            strategies,
            run,
            ctx.heights_given,
            ctx.wheels,
        )

    return session.map_in_order(
        jobs,
        lambda j: ctx.legs(strategies, j.h0, j.h1, j.distances, j.laden),
        make_task,
        _leg_task,
        key="rack-legs",
        tasks_per_worker=_TASKS_PER_WORKER,
        progress=progress,
    )


def rack_cycles(
    crane: Crane,
    rack: Rack,
    strategies: object = SHAPED,
    *,
    cycles: object = ("single", "dual", "fem"),
    rigid: bool = True,
    level_pairs: int = 16,
    column_pairs: int = 12,
    seed: int = 0,
    modes: int = engine.DEFAULT_MODES,
    progress: Callable[[int, int], None] | None = None,
    cascade: object = None,
    fastest_samples: int | None = None,
    backend: str = "serial",
    workers: int | None = None,
    scheduler: str | None = None,
    client: object = None,
    heights: object = (),
    traction: object = False,
) -> RackCycles:
    """Every cycle of ``crane`` in ``rack`` for each strategy (module notes).

    Parameters
    ----------
    crane : Crane
        The crane; its payload is the unit load carried.
    rack : Rack
    strategies : sequence of str or comma-separated str
        Among :data:`~.strategies.STRATEGIES` (default the shaped ones);
        empty with ``rigid``: the rigid mast alone.
    cycles : sequence of {"single", "dual", "fem"}
        Which cycles to compute (the single-command cycles always).
    rigid : bool
        Add the rigid-mast reference ``"rigid"``.
    level_pairs, column_pairs : int
        Size of the two-stage Monte Carlo of the dual-command cycle.
    seed : int
        Seed of its random generator (the same seed gives the same result).
    modes : int
        Modes of the mast without the carriage kept (default 3).
    progress : callable, optional
        Called as progress(done, total) after each batch of moves.
    cascade : CascadeLoop, optional
        The drive loop of the ``cascade`` strategy (default
        :func:`~.strategies.default_cascade` of each crane, laden and empty).
    fastest_samples : int, optional
        Compute the ``fastest`` strategy exactly at this many travel
        distances spread over the rack (>= 4; one linear program each, per
        crane laden and empty) and interpolate every leg quantity between them
        along the distance (monotone cubic, PCHIP); None: exactly at every
        distance.
    backend : {"serial", "processes", "dask"}
        Where the legs (batches of moves of one hoist) and the fastest
        moves' linear programs are computed, as for
        :func:`~stackercrane.studies.sweep.run_study`
        (:mod:`~stackercrane.studies.sweep.backends`); every backend gives
        the same numbers (one BLAS thread in the workers).
    workers : int, optional
        Local processes or Dask workers (default the number of CPUs).
    scheduler : str, optional
        Address of a running Dask scheduler (implies ``"dask"``).
    client : distributed.Client, optional
        A Dask client to use (not closed here).
    heights : sequence of float
        Heights in m of the internal forces besides the mast foot (default
        none: the foot only).
    traction : bool or WheelLoads
        Check the traction as a constraint: every leg whose drive force
        exceeds μ × the driven wheel load (:mod:`stackercrane.structure.wheel_loads`)
        is counted in the summary (``traction_violation_compartments``); True:
        the crane's ``[bottom_frame]``, a WheelLoads: that geometry and μ
        (also for the wheel loads).  The moves are not changed.

    Returns
    -------
    RackCycles
    """
    names = () if (rigid and not strategies) else check_strategies(strategies)
    if isinstance(cycles, str):
        cycles = [c.strip() for c in cycles.split(",") if c.strip()]
    cyc = tuple(cycles)  # type: ignore[arg-type]
    for c in cyc:
        if c not in ("single", "dual", "fem"):
            raise ParameterError("cycles", "must be among single, dual, fem", c)
    lp = check_integer("level_pairs", level_pairs, 2)
    cp = check_integer("column_pairs", column_pairs, 1)
    all_names = (*names, "rigid") if rigid else names
    if cascade is not None and not engine.is_linear_cascade(cascade):
        raise ParameterError(
            "cascade", "must be a continuous CascadeLoop (no force limit, no sample time)", cascade
        )
    samples_f = (
        None if fastest_samples is None else check_integer("fastest_samples", fastest_samples, 4)
    )
    from ..sweep.backends import Session
    from ..sweep.run import single_blas_thread

    m = check_integer("modes", modes, 1)
    wheels, check_traction = _traction_option(traction)
    session = Session(backend, workers, scheduler, client)  # checks the options, starts nothing
    with single_blas_thread():  # as in the workers: the same numbers on every backend
        ctx = _Context(crane, rack, m, cascade, samples_f, heights, wheels)
    x0, h0 = (float(v) for v in rack.io)
    xs, hs = rack.column_positions, rack.level_positions
    dist = np.abs(xs - x0)
    # every batch of legs (one hoist, many travels), in the order of the serial computation
    jobs: list[_LegJob] = [
        _LegJob(*((h0, float(h)) if direction == "out" else (float(h), h0)), dist, laden)
        for direction in ("out", "back")
        for laden in (True, False)
        for h in hs
    ]
    draws = dual_draws(rack, lp, cp, seed) if "dual" in cyc else []
    for la, lb, ca, cb in draws:
        jobs.append(_LegJob(float(hs[la]), float(hs[lb]), np.abs(xs[ca] - xs[cb]), False))
    if "fem" in cyc:
        (p1x, p1h), (p2x, p2h) = rack.fem_targets()
        jobs += [
            _LegJob(h0, p1h, np.array([p1x - x0]), True),
            _LegJob(p1h, h0, np.array([p1x - x0]), False),
            _LegJob(h0, p2h, np.array([p2x - x0]), True),
            _LegJob(p2h, h0, np.array([p2x - x0]), False),
            _LegJob(p1h, p2h, np.array([p2x - p1x]), False),
            _LegJob(p2h, h0, np.array([p2x - x0]), True),
        ]
    with session:
        if "fastest" in names:
            if ctx.fastest_grid is not None:
                need = {True: ctx.fastest_grid, False: ctx.fastest_grid}
            else:
                need = {
                    laden: np.concatenate([j.distances for j in jobs if j.laden == laden])
                    for laden in (True, False)
                }
            with single_blas_thread():
                for laden, d in need.items():
                    ctx.plan[laden].prefetch_fastest(
                        d, None if session.backend == "serial" else session
                    )
        results = _run_jobs(ctx, all_names, jobs, session, progress)
    legs: dict[tuple[str, bool], dict[str, list[Legs]]] = {}
    nxt = 0  # the next batch of results
    for direction in ("out", "back"):
        for laden in (True, False):
            rows: dict[str, list[Legs]] = {s: [] for s in all_names}
            for _ in hs:
                for s in all_names:
                    rows[s].append(results[nxt][s])
                nxt += 1
            legs[(direction, laden)] = rows
    hand = rack.pick_time + rack.drop_time
    single: dict[str, dict[str, np.ndarray]] = {}
    for s in all_names:
        grid = {}
        for key in ("out", "back"):
            for laden in (True, False):
                grid[(key, laden)] = Legs(
                    **{
                        f: np.array([getattr(r, f) for r in legs[(key, laden)][s]])
                        for f in LEG_FIELDS
                    }
                )
        storage = _combine([grid[("out", True)], grid[("back", False)]], hand)
        retrieval = _combine([grid[("out", False)], grid[("back", True)]], hand)
        single[s] = {
            k: 0.5 * (storage[k] + retrieval[k])
            if k not in (*WORST_FIELDS, "worst_waiting")
            else _worst(k, (storage[k], retrieval[k]))
            for k in storage
        }
    dual: dict[str, dict[str, float]] = {}
    samples = 0
    if "dual" in cyc:
        means_t = {s: [] for s in all_names}
        means_e = {s: [] for s in all_names}
        worst = dict.fromkeys(all_names, 0.0)
        for la, lb, ca, cb in draws:
            between = results[nxt]
            nxt += 1
            for s in all_names:
                out_l = legs[("out", True)][s][la]
                back_l = legs[("back", True)][s][lb]
                first = Legs(**{f: getattr(out_l, f)[ca] for f in LEG_FIELDS})
                last = Legs(**{f: getattr(back_l, f)[cb] for f in LEG_FIELDS})
                cyc_s = _combine([first, between[s], last], 2.0 * hand)
                means_t[s].append(float(np.mean(cyc_s["time"])))
                means_e[s].append(float(np.mean(cyc_s["energy"])))
                worst[s] = max(worst[s], float(np.max(cyc_s["worst_waiting"])))
            samples += cp
        for s in all_names:
            t = np.array(means_t[s])
            e = np.array(means_e[s])
            dual[s] = {
                "time": float(np.mean(t)),
                "time_ci": 1.96 * float(np.std(t, ddof=1)) / math.sqrt(t.size),
                "energy": float(np.mean(e)),
                "energy_ci": 1.96 * float(np.std(e, ddof=1)) / math.sqrt(e.size),
                "worst_waiting": worst[s],
            }
    fem: dict[str, dict[str, float]] = {}
    if "fem" in cyc:
        o1, b1, o2, b2, m12, b2l = results[nxt : nxt + 6]
        for s in all_names:
            c1 = _combine([o1[s], b1[s]], hand)
            c2 = _combine([o2[s], b2[s]], hand)
            dd = _combine([o1[s], m12[s], b2l[s]], 2.0 * hand)
            fem[s] = {
                "single": float(0.5 * (c1["time"][0] + c2["time"][0])),
                "double": float(dd["time"][0]),
                "single_energy": float(0.5 * (c1["energy"][0] + c2["energy"][0])),
                "double_energy": float(dd["energy"][0]),
            }
    return RackCycles(all_names, single, dual, fem, rack, samples, ctx.heights, check_traction)


def _traction_option(traction: object) -> tuple[object, bool]:
    """(wheel geometry or None for the crane's, whether to check) of ``traction=``."""
    from ...structure.wheel_loads import WheelLoads

    if traction is True or traction is False:
        return None, bool(traction)
    if isinstance(traction, WheelLoads):
        return traction, True
    raise ParameterError("traction", "must be True, False or a WheelLoads", traction)


def mean_cycle_time(
    crane: Crane, rack: Rack, strategy: str = "zv", cycle: str = "single", **options: object
) -> float:
    """Mean cycle time in s of ``cycle`` (single, dual, fem_single, fem_double) under ``strategy``.

    A plain function of (crane, rack, strategy) for studies; ``options`` go
    to :func:`rack_cycles`.
    """
    need = {
        "single": ("single",),
        "dual": ("single", "dual"),
        "fem_single": ("fem",),
        "fem_double": ("fem",),
    }
    if cycle not in need:
        raise ParameterError("cycle", "must be single, dual, fem_single or fem_double", cycle)
    res = rack_cycles(crane, rack, (strategy,), cycles=need[cycle], rigid=False, **options)
    return 3600.0 / res.throughput(strategy, cycle)


def throughput(
    crane: Crane, rack: Rack, strategy: str = "zv", cycle: str = "single", **options: object
) -> float:
    """Cycles per hour of ``cycle`` under ``strategy`` (3600 s / :func:`mean_cycle_time`)."""
    return 3600.0 / mean_cycle_time(crane, rack, strategy, cycle, **options)
