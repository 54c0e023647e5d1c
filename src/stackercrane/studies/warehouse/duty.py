"""Fatigue of the mast under the rack's duty: damage per cycle and life per strategy.

Every leg of the cycles of :mod:`~stackercrane.studies.warehouse.cycles` is
simulated by the batched engine
(:func:`~stackercrane.studies.warehouse.engine.propagate`) with the bending
moment kept at the mast foot and at the chosen heights; the stress is
σ = M/W with the section modulus W there
(:mod:`stackercrane.structure.internal_forces`; the moving-mass free body
of :func:`stackercrane.structure.loads.moving_mass_signals`).

Histories
---------
Per leg the reversals of σ(t) (turning points of the samples on the
engine's grid, :func:`stackercrane.structure.fatigue.reversals`) from the
start of the move, with the mast at rest, through the move and its free
decay after the motion end (the closed form E^j y_end, exact at the
samples).  The decay is kept until the envelope Σ_i |a_i| e^{-σ_i t} of
its stress is below ``decay_fraction`` (default 0.5) of half the cut-off
limit, Δσ_L / (2 γ_Ff γ_Mf): from there on no range of the decay reaches
the cut-off, so none does damage; or until the next leg starts, the
fork-ready time plus the handling at the leg's end (drop after a laden
leg, pick after an empty one), whichever is first.  As in
:mod:`~stackercrane.studies.warehouse.cycles` every leg starts with the
mast at rest: the sway left when the next leg starts is dropped.  Between
two legs the stress pauses at its static value, 0 (the straight mast
carries no bending moment at rest), so a cycle's history is its legs'
reversals joined by zeros.

Counting and damage
-------------------
A cycle's history is counted by rainflow as a repeated history
(:func:`stackercrane.structure.fatigue.rainflow_cycles`, ``repeated=True``):
each cycle is closed on itself, its own largest range included; ranges
spanning two different consecutive cycles are not counted (each cycle
starts and ends at the static stress, so the residue closes within the
cycle).  The damage is the Palmgren-Miner sum on the
:class:`~stackercrane.structure.fatigue.SNCurve`.

Under random storage every compartment is equally likely: the damage of a
single-command cycle is the exact mean over the grid of the mean of its
storage and retrieval cycles; that of a dual-command cycle the mean over
the same two-stage Monte Carlo pairs as
:func:`~stackercrane.studies.warehouse.cycles.rack_cycles` (same ``seed``,
``level_pairs``, ``column_pairs``).  The life in years is
1 / (hours_per_year × cycles_per_hour × D_cycle); the cycles per hour
default to the strategy's throughput (3600 s over the mean cycle time).
SI units: Pa, N·m, s; lives in years.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ...core.reprs import concise_repr
from ...core.validation import ParameterError, ParameterTypeError, check_integer, check_positive
from . import engine
from .cycles import _Context, dual_draws
from .strategies import SHAPED, check_strategies

if TYPE_CHECKING:
    from collections.abc import Callable

    from ...crane.parameters import Crane
    from ...structure.fatigue import SNCurve
    from .rack import Rack

__all__ = ["DEFAULT_DECAY_FRACTION", "RackFatigue", "cycle_damage", "rack_fatigue"]

#: the decay is kept until its stress envelope is below this fraction of half the cut-off
DEFAULT_DECAY_FRACTION = 0.5
#: default operating hours per year
DEFAULT_HOURS_PER_YEAR = 6000.0


def cycle_damage(legs: object, curve: SNCurve) -> float:
    """Miner damage of one cycle from its legs' stress reversals (Pa), module notes.

    Parameters
    ----------
    legs : sequence of array_like
        Per leg the stress reversals in Pa, in the order of the cycle.
    curve : SNCurve

    Returns
    -------
    float
        The damage of the cycle counted as a repeated rainflow history, the
        legs joined by the static stress 0.
    """
    from ...structure.fatigue import rainflow_cycles

    parts: list[np.ndarray] = []
    for leg in legs:  # type: ignore[attr-defined]
        parts += [np.zeros(1), np.asarray(leg, dtype=np.float64).ravel()]
    parts.append(np.zeros(1))
    cycles = rainflow_cycles(np.concatenate(parts), repeated=True)
    return curve.damage(cycles.ranges, cycles.counts)


@dataclass(frozen=True, eq=False)
class RackFatigue:
    """Fatigue damage and life of the mast under the rack's duty, per strategy (SI units).

    Attributes
    ----------
    strategies : tuple of str
    heights : ndarray, shape (k,)
        Heights of the stress in m (the mast foot first).
    section_modulus : ndarray, shape (k,)
        W there, m³.
    curve : SNCurve
    hours_per_year : float
    single_damage : dict of str to ndarray, shape (levels, columns, k)
        Damage of the single-command cycle of each compartment (the mean of
        storage and retrieval).
    single_range : dict of str to ndarray, shape (levels, columns, k)
        Largest stress range counted in that cycle, Pa.
    mean_single_damage : dict of str to ndarray, shape (k,)
        Mean over the rack (random storage), per cycle.
    mean_single_cycle : dict of str to float
        Mean single-command cycle time, s.
    dual_damage : dict of str to ndarray, shape (k,)
        Monte Carlo mean damage of a dual-command cycle (empty without).
    dual_damage_ci : dict of str to ndarray, shape (k,)
        Its 95 % confidence half-width (1.96 standard errors of the level-pair means).
    mean_dual_cycle : dict of str to float
        Mean dual-command cycle time over the same sample, s.
    cycles_per_hour : float or None
        The given rate (None: each strategy's throughput).
    samples : int
        Pairs of compartments of the dual estimate.
    """

    strategies: tuple[str, ...]
    heights: np.ndarray
    section_modulus: np.ndarray
    curve: SNCurve
    hours_per_year: float
    single_damage: dict[str, np.ndarray]
    single_range: dict[str, np.ndarray]
    mean_single_damage: dict[str, np.ndarray]
    mean_single_cycle: dict[str, float]
    dual_damage: dict[str, np.ndarray] = field(default_factory=dict)
    dual_damage_ci: dict[str, np.ndarray] = field(default_factory=dict)
    mean_dual_cycle: dict[str, float] = field(default_factory=dict)
    cycles_per_hour: float | None = None
    samples: int = 0

    def rate(self, strategy: str, cycle: str = "single") -> float:
        """Cycles per hour of ``cycle`` (single or dual) under ``strategy``."""
        if self.cycles_per_hour is not None:
            return float(self.cycles_per_hour)
        t = (
            self.mean_single_cycle[strategy]
            if cycle == "single"
            else self.mean_dual_cycle[strategy]
        )
        return 3600.0 / t

    def life_years(self, strategy: str, cycle: str = "single") -> np.ndarray:
        """Life in years at each height (inf: nothing reaches the cut-off), shape (k,)."""
        if cycle not in ("single", "dual"):
            raise ParameterError("cycle", "must be single or dual", cycle)
        if cycle == "dual" and strategy not in self.dual_damage:
            raise ParameterError("cycle", "dual needs the dual-command cycles computed", cycle)
        d = self.mean_single_damage[strategy] if cycle == "single" else self.dual_damage[strategy]
        per_year = self.hours_per_year * self.rate(strategy, cycle) * d
        with np.errstate(divide="ignore"):
            return np.where(per_year > 0.0, 1.0 / per_year, np.inf)

    def summary(self) -> dict[str, dict[str, object]]:
        """Per strategy the damages, rates and lives (JSON-ready; an infinite life is None)."""
        from ...core.signals import signal_label

        def life(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        out: dict[str, dict[str, object]] = {}
        for s in self.strategies:
            row: dict[str, object] = {
                "single_cycles_per_h": self.rate(s, "single"),
                "heights_m": [float(h) for h in self.heights],
            }
            for i, h in enumerate(self.heights):
                lab = signal_label(float(h))
                row[f"single_damage_{lab}"] = float(self.mean_single_damage[s][i])
                row[f"single_life_{lab}_years"] = life(self.life_years(s, "single")[i])
                row[f"max_stress_range_{lab}_pa"] = float(np.max(self.single_range[s][..., i]))
                if s in self.dual_damage:
                    row[f"dual_damage_{lab}"] = float(self.dual_damage[s][i])
                    row[f"dual_damage_ci_{lab}"] = float(self.dual_damage_ci[s][i])
                    row[f"dual_life_{lab}_years"] = life(self.life_years(s, "dual")[i])
            if s in self.dual_damage:
                row["dual_cycles_per_h"] = self.rate(s, "dual")
            out[s] = row
        return out

    def __repr__(self) -> str:
        return concise_repr(self, "strategies", "heights", "hours_per_year")


def _check_curve(curve: object) -> SNCurve:
    from ...structure.fatigue import SNCurve

    if not isinstance(curve, SNCurve):
        raise ParameterTypeError("curve", "must be a stackercrane.structure.fatigue.SNCurve", curve)
    return curve


def rack_fatigue(
    crane: Crane,
    rack: Rack,
    strategies: object = SHAPED,
    *,
    curve: SNCurve | None = None,
    heights: object = (),
    cycles_per_hour: float | None = None,
    hours_per_year: float = DEFAULT_HOURS_PER_YEAR,
    cycles: object = ("single", "dual"),
    level_pairs: int = 16,
    column_pairs: int = 12,
    seed: int = 0,
    modes: int = engine.DEFAULT_MODES,
    decay_fraction: float = DEFAULT_DECAY_FRACTION,
    rigid: bool = False,
    plant: Crane | None = None,
    progress: Callable[[int, int], None] | None = None,
    backend: str = "serial",
    workers: int | None = None,
    scheduler: str | None = None,
    client: object = None,
) -> RackFatigue:
    """Fatigue damage per cycle and life in years of the mast in ``rack`` (module notes).

    Parameters
    ----------
    crane : Crane
        The crane (its payload the unit load); every section at ``heights``
        needs a section modulus.
    rack : Rack
    strategies : sequence of str or comma-separated str
        Strategies of the batched engine (not ``cascade``); default the shaped ones.
    curve : SNCurve, optional
        Default detail category 71 MPa with the EN 1993-1-9 defaults
        (γ_Ff = 1.0, γ_Mf = 1.35).
    heights : sequence of float
        Heights in m besides the mast foot (default none).
    cycles_per_hour : float, optional
        The rate of cycles (> 0, 1/h) for every strategy and cycle; default
        each strategy's throughput of the cycle.
    hours_per_year : float
        Operating hours per year (> 0, at most 8784; default 6000).
    cycles : sequence of {"single", "dual"}
        Cycles whose damage is computed (single always).
    level_pairs, column_pairs, seed : int
        The Monte Carlo of the dual-command cycle, as
        :func:`~stackercrane.studies.warehouse.cycles.rack_cycles`.
    modes : int
        Modes of the mast without the carriage kept (default 3).
    decay_fraction : float
        The decay is kept until its stress envelope is below this fraction
        of half the cut-off range (0 < f <= 1; default 0.5).
    rigid : bool
        Add the rigid-mast reference ``"rigid"`` (unshaped moves, no sway:
        the quasi-static stress of the frame's acceleration, M(z) = a(t)
        (Σ_{z_i > z} -m_i (z_i - z) - [h > z] m_c (h - z)), on 2001 samples
        of the travel; no waiting).
    plant : Crane, optional
        The crane the moves run on, when it differs from the model ``crane``
        the strategies are designed for (e.g. a stiffness a few percent off):
        the profiles and shapers are those of ``crane``, the mast's response,
        fork-ready times and stresses those of ``plant`` (its payload is the
        unit load).  Default: ``crane`` itself.
    progress : callable, optional
        Called as progress(done, total) after each batch of moves.
    backend, workers, scheduler, client
        Where the batches of legs are computed, as for
        :func:`~stackercrane.studies.warehouse.cycles.rack_cycles` (every
        backend gives the same numbers).

    Returns
    -------
    RackFatigue
    """
    from ...structure.fatigue import SNCurve

    names = () if (rigid and not strategies) else check_strategies(strategies)
    if "cascade" in names:
        raise ParameterError(
            "strategies", "must be strategies of the batched engine (not cascade)", "cascade"
        )
    curve = SNCurve(detail_category=71e6) if curve is None else _check_curve(curve)
    if isinstance(cycles, str):
        cycles = [c.strip() for c in cycles.split(",") if c.strip()]
    cyc = tuple(cycles)  # type: ignore[arg-type]
    for c in cyc:
        if c not in ("single", "dual"):
            raise ParameterError("cycles", "must be among single, dual", c)
    if cycles_per_hour is not None:
        cycles_per_hour = check_positive("cycles_per_hour", cycles_per_hour)
    hours = check_positive("hours_per_year", hours_per_year)
    if hours > 8784.0:
        raise ParameterError("hours_per_year", "must be at most 8784 (a leap year)", hours)
    frac = check_positive("decay_fraction", decay_fraction)
    if frac > 1.0:
        raise ParameterError("decay_fraction", "must be in (0, 1]", frac)
    lp = check_integer("level_pairs", level_pairs, 2)
    cp = check_integer("column_pairs", column_pairs, 1)
    n_modes = check_integer("modes", modes, 1)
    if plant is not None:
        from ...crane.parameters import Crane

        if not isinstance(plant, Crane):
            raise ParameterTypeError("plant", "must be a stackercrane.Crane", plant)
    from ..sweep.backends import Session
    from ..sweep.run import single_blas_thread

    session = Session(backend, workers, scheduler, client)  # checks the options, starts nothing
    with single_blas_thread():  # as in the workers: the same numbers on every backend
        ctx = _context(crane, rack, n_modes, heights, plant)
    W = ctx.mech[True].loads.section_modulus
    z = ctx.heights
    if not np.all(np.isfinite(W)):
        bad = [float(h) for h, w in zip(z, W, strict=True) if not np.isfinite(w)]
        raise ParameterError(
            "crane",
            "needs a section modulus (mast.sections[i].section_modulus or a shape) "
            f"at the heights of the stress {bad} m",
        )
    # the moment amplitude below which the decay can do no damage, per height
    threshold = frac * 0.5 * curve.cut_off_limit / (curve.load_factor * curve.resistance_factor)
    thr = threshold * W
    x0, h0 = (float(v) for v in rack.io)
    xs, hs = rack.column_positions, rack.level_positions
    dist = np.abs(xs - x0)
    nl, nc = hs.size, xs.size
    sim = names
    names = (*names, "rigid") if rigid else names
    # every batch of legs (one hoist, many travels), in the order of rack_cycles
    jobs: list[tuple[float, float, np.ndarray, bool]] = [
        ((h0, float(h)) if direction == "out" else (float(h), h0)) + (dist, laden)
        for direction in ("out", "back")
        for laden in (True, False)
        for h in hs
    ]
    draws = dual_draws(rack, lp, cp, seed) if "dual" in cyc else []  # those of rack_cycles
    for la, lb, ca, cb in draws:
        jobs.append((float(hs[la]), float(hs[lb]), np.abs(xs[ca] - xs[cb]), False))
    spec = _Spec(crane, rack, n_modes, tuple(np.atleast_1d(heights)), plant, sim, rigid, thr)
    with session:
        results = _run_jobs(ctx, spec, jobs, session, progress)
    legs: dict[tuple[str, bool], list[dict]] = {}
    nxt = 0
    for direction in ("out", "back"):
        for laden in (True, False):
            legs[(direction, laden)] = results[nxt : nxt + nl]
            nxt += nl
    hand = rack.pick_time + rack.drop_time
    k = z.size
    single_damage: dict[str, np.ndarray] = {}
    single_range: dict[str, np.ndarray] = {}
    mean_damage: dict[str, np.ndarray] = {}
    mean_time: dict[str, float] = {}
    for s in names:
        dmg = np.zeros((nl, nc, k))
        rng_max = np.zeros((nl, nc, k))
        times = np.zeros((nl, nc))
        for li in range(nl):
            t_ol, r_ol = legs[("out", True)][li][s]
            t_be, r_be = legs[("back", False)][li][s]
            t_oe, r_oe = legs[("out", False)][li][s]
            t_bl, r_bl = legs[("back", True)][li][s]
            times[li] = 0.5 * ((t_ol + t_be) + (t_oe + t_bl)) + hand
            for ci in range(nc):
                for i in range(k):
                    storage = (r_ol[ci][i], r_be[ci][i])
                    retrieval = (r_oe[ci][i], r_bl[ci][i])
                    dmg[li, ci, i] = 0.5 * (
                        cycle_damage(storage, curve) + cycle_damage(retrieval, curve)
                    )
                    rng_max[li, ci, i] = max(_largest_range(storage), _largest_range(retrieval))
        single_damage[s] = dmg
        single_range[s] = rng_max
        mean_damage[s] = dmg.reshape(-1, k).mean(axis=0)
        mean_time[s] = float(np.mean(times))
    dual: dict[str, np.ndarray] = {}
    dual_ci: dict[str, np.ndarray] = {}
    dual_time: dict[str, float] = {}
    samples = 0
    if "dual" in cyc:
        means = {s: [] for s in names}
        mtimes = {s: [] for s in names}
        for la, lb, ca, cb in draws:
            between = results[nxt]
            nxt += 1
            for s in names:
                t_o, r_o = legs[("out", True)][la][s]
                t_b, r_b = legs[("back", True)][lb][s]
                t_m, r_m = between[s]
                d_pair = np.array(
                    [
                        [
                            cycle_damage((r_o[ca[j]][i], r_m[j][i], r_b[cb[j]][i]), curve)
                            for i in range(k)
                        ]
                        for j in range(cp)
                    ]
                )
                means[s].append(d_pair.mean(axis=0))
                mtimes[s].append(float(np.mean(t_o[ca] + t_m + t_b[cb])) + 2.0 * hand)
            samples += cp
        for s in names:
            m = np.array(means[s])
            dual[s] = m.mean(axis=0)
            dual_ci[s] = 1.96 * m.std(axis=0, ddof=1) / math.sqrt(m.shape[0])
            dual_time[s] = float(np.mean(mtimes[s]))
    return RackFatigue(
        strategies=names,
        heights=z,
        section_modulus=W,
        curve=curve,
        hours_per_year=hours,
        single_damage=single_damage,
        single_range=single_range,
        mean_single_damage=mean_damage,
        mean_single_cycle=mean_time,
        dual_damage=dual,
        dual_damage_ci=dual_ci,
        mean_dual_cycle=dual_time,
        cycles_per_hour=cycles_per_hour,
        samples=samples,
    )


def _context(crane, rack, modes: int, heights, plant) -> _Context:
    """The cycles' context of ``crane``, its mechanics those of ``plant`` when given."""
    ctx = _Context(crane, rack, modes, heights=heights)
    if plant is not None:
        from dataclasses import replace

        lc = plant.lifting_carriage
        variants = {True: plant, False: replace(plant, lifting_carriage=replace(lc, payload=0.0))}
        ctx.mech = {
            k: engine.mechanics(c, modes, (0.0, *np.atleast_1d(heights)))
            for k, c in variants.items()
        }
        ctx.heights = ctx.mech[True].loads.heights
    return ctx


@dataclass(frozen=True, eq=False)
class _Spec:
    """What a worker needs to rebuild the context and run batches of legs (picklable)."""

    crane: Crane
    rack: Rack
    modes: int
    heights: tuple
    plant: Crane | None
    strategies: tuple[str, ...]  # on the batched engine
    rigid: bool
    threshold: np.ndarray  # the decay's moment amplitude of no damage per height, N·m


@dataclass(frozen=True, eq=False)
class _Task:
    index: int
    spec: _Spec
    jobs: tuple


def _legs(ctx: _Context, spec: _Spec, job: tuple) -> dict[str, tuple]:
    """Per strategy (fork-ready times, stress reversals per move and height) of a batch."""
    a, b, d, laden = job
    hoist = ctx.hoist(a, b)
    plan = ctx.plan[laden]
    W = ctx.mech[laden].loads.section_modulus
    rack = ctx.rack
    out = {}
    n = d.size
    if spec.strategies:
        profiles = [tr for s in spec.strategies for tr in plan.travels(s, d, hoist)]
        after = rack.drop_time if laden else rack.pick_time
        batch = engine.propagate(
            ctx.mech[laden], hoist, profiles, rack.tolerance, history=(after, spec.threshold)
        )
        for i, s in enumerate(spec.strategies):
            sl = slice(i * n, (i + 1) * n)
            rev = [tuple(r / w for r, w in zip(hh, W, strict=True)) for hh in batch.histories[sl]]
            out[s] = (batch.fork_ready[sl], rev)
    if spec.rigid:
        out["rigid"] = _rigid_histories(ctx, laden, hoist, d)
    return out


def _task(task: _Task) -> list[dict[str, tuple]]:
    """The batches of legs of ``task`` (in a worker, with one BLAS thread)."""
    from ..sweep.run import single_blas_thread

    sp = task.spec
    with single_blas_thread():
        ctx = _context(sp.crane, sp.rack, sp.modes, sp.heights, sp.plant)
        return [_legs(ctx, sp, job) for job in task.jobs]


#: batches of legs per task sent to a worker: about this many tasks per worker
_TASKS_PER_WORKER = 3


def _run_jobs(ctx: _Context, spec: _Spec, jobs: list, session, progress) -> list[dict]:
    """The legs of every batch, in order, here or on the session's workers."""
    return session.map_in_order(
        jobs,
        lambda job: _legs(ctx, spec, job),
        lambda index, run: _Task(index, spec, run),
        _task,
        key="rack-fatigue",
        tasks_per_worker=_TASKS_PER_WORKER,
        progress=progress,
    )


def _rigid_histories(ctx, laden: bool, hoist, dist: np.ndarray):
    """(leg times, stress reversals per move and height) of the rigid mast (``rigid`` notes)."""
    from ...structure.fatigue import reversals

    lr = ctx.mech[laden].loads
    mc = ctx.mech[laden].mc
    z, W = lr.heights, lr.section_modulus
    t_h = float(hoist.duration) if hoist.n_segments else 0.0
    times = np.zeros(dist.size)
    out = []
    for j, d in enumerate(dist):
        tr = ctx.plan[laden].base(float(d))
        times[j] = max(tr.end_time, t_h)
        if not tr.moves:
            out.append(tuple(np.zeros(1) for _ in z))
            continue
        t = np.linspace(0.0, tr.end_time, 2001)
        a, _v = tr.kinematics(t)
        if hoist.n_segments:
            h = np.asarray(hoist.position(t), dtype=np.float64)
        else:
            h = np.full(t.size, float(hoist.rest_position))
        arm = np.where(h[:, None] > z[None, :], mc * (h[:, None] - z[None, :]), 0.0)
        sigma = a[:, None] * (lr.moment_frame[None, :] - arm) / W[None, :]
        out.append(tuple(reversals(sigma[:, i]) for i in range(z.size)))
    return times, out


def _largest_range(legs: tuple) -> float:
    """The largest stress range of a cycle (Pa): its extremes, the static 0 included."""
    x = np.concatenate([np.zeros(1), *(np.asarray(v, dtype=np.float64) for v in legs)])
    return float(np.max(x) - np.min(x))
