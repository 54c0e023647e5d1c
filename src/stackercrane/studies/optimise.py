"""Design optimisation: the lightest (or best) crane that meets its constraints.

An optimisation is specified in TOML like a design study
(:mod:`stackercrane.studies.sweep`): a base crane, the quantities to compute
for every candidate (the ``[quantities]`` table of a sweep, with the same
registry), and an ``[optimise]`` table::

    crane = "crane_30m.toml"          # base crane (or a [crane] table; default the paper's)
    title = "lightest 30 m mast"

    [optimise]
    method = "slsqp"                  # "slsqp", "differential_evolution" or "nsga2"
    objective = { quantity = "mast_mass", sense = "minimise" }
    # nsga2: objectives = [{ quantity = "mast_mass" }, { quantity = "...", sense = "maximise" }]
    seed = 1                          # differential_evolution and nsga2
    max_iterations = 100              # SLSQP iterations, DE or NSGA-II generations
    population = 16                   # DE (x number of variables) or NSGA-II individuals

    [optimise.variables]              # design variables, each with bounds
    "bottom_frame.spring_stiffness" = { low = 1e8, high = 1e10, scale = "log" }
    [optimise.variables.lower]        # a factor on three numbers of section 1
    paths = ["mast.sections.1.area", "mast.sections.1.second_moment",
             "mast.sections.1.section_modulus"]
    low = 0.5
    high = 2.0

    [[optimise.constraints]]
    quantity = "frequency_hz"
    at = { mode = 1 }                 # a coordinate of each extra dimension (optional)
    min = 0.35                        # quantity >= 0.35 (Hz); or max = ... for <=
    [[optimise.constraints]]
    quantity = "fatigue_life"
    min = 25.0                        # years
    scale = "log"                     # margin ln(q / bound): for values spanning decades

    [quantities]
    mast_mass = true
    modes = { count = 1 }
    [quantities.fatigue_life]
    distance = 20.0
    v_max = 3.0
    a_max = 0.5
    j_max = 1.0
    cycles_per_hour = 60.0
    hours_per_year = 6000.0
    detail_category = 71e6

Design variables
----------------
A variable named by a parameter path (as in a sweep:
``mast.sections.3.second_moment``, ``quantities.move.a_max``) takes values
between ``low`` and ``high`` in the SI unit of that number.  A variable with
``paths = [...]`` is a **factor** between ``low`` and ``high`` that
multiplies the base crane's value of every path: scaling the area, second
moment and section modulus of a thin-walled section together is scaling its
wall thickness (A, I and W are all proportional to it).  ``scale = "log"``
searches ln x instead of x (bounds > 0); ``start`` sets the starting point
of SLSQP and is one design of the first generation of differential
evolution and of NSGA-II (the others random from ``seed``)
(default: the base crane's value, or 1 for a factor, if within the bounds,
else the middle).  Integer numbers (element counts) cannot be design
variables.

Objectives and constraints
--------------------------
``quantity`` names a **variable** of the configured quantities
(``mast_mass``, ``frequency_hz``, ``held_frequency_hz``, ``buckling_factor``,
``peak_stress``, ``fatigue_life``, ``move_residual_sway``, ...), so any
quantity plugged into the registry (``quantities=``) can be optimised or
constrained, e.g. a throughput.  ``at`` picks one coordinate of extra
dimensions (``{ mode = 1 }``, ``{ peak_stress_height = 1 }``); a constraint
over dimensions left open holds for every element (the worst one counts),
an objective must be a single number.  A constraint has ``min`` (quantity
>= bound) or ``max`` (quantity <= bound) and its margin is
(q - bound) / |bound| (``scale = "linear"``) or ln(q / bound) (``"log"``);
an infinite value (a fatigue life without a damaging cycle) counts as
satisfied by a margin of 1e3.  SLSQP is asked for a margin of at least
1e-7 (:data:`SAFETY`), so that a design on an active constraint meets it
when evaluated again, not just within the solver's tolerance.  A candidate
that cannot be built or analysed (invalid in the sweep's sense) violates
every constraint.

Methods
-------
``"slsqp"`` (default): :func:`scipy.optimize.minimize` with SLSQP, a
sequential quadratic programme for smooth problems with a few variables.
Each gradient is a forward finite difference in the normalised variables
(step ``step``, default 1e-6 of the range): the candidate and its d
neighbours are one batch of d + 1 points, computed together on the chosen
backend.  ``"differential_evolution"``: :func:`scipy.optimize.differential_evolution`,
a global search for non-smooth or multi-modal problems; each generation is
one batch, and its best design is refined by SLSQP.  ``"nsga2"``: the
NSGA-II genetic algorithm of pymoo for two or more objectives; each
generation is one batch and the result is the Pareto front of the feasible
designs.  SLSQP is the default because the quantities of a crane (modes,
stresses, mass) are smooth in its numbers and each evaluation costs
milliseconds: it converges in tens of batches to the tolerance, where
the evolutionary methods need thousands of evaluations and stop near, not
at, the optimum.

Every candidate is computed by the sweep's own
:func:`~stackercrane.studies.sweep.run_study` (a batch is a Monte Carlo study
of the candidates, on the ``"serial"``, ``"processes"`` or ``"dask"``
backend), so an optimum's numbers are exactly those of a sweep at that
point.

Module layout
-------------
One module of about 1,300 lines: the TOML specification of an optimisation
(variables, objectives, constraints and their checks), the batched
evaluation on the study backends and the three methods (SLSQP, differential
evolution, NSGA-II) share the specification's private encoding of design
vectors; the public surface is :func:`load_optimise`, :func:`optimise` and
:class:`OptimiseResult`.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np

from ..core.limits import Limits, check_limit
from ..core.reprs import concise_repr
from ..core.validation import ParameterError
from ..crane.parameters import Crane
from .sweep.cf import CONVENTIONS, _identifier, parameter_long_name, parameter_variable
from .sweep.run import variables as quantity_variables
from .sweep.run import with_values
from .sweep.spec import Parameter, StudySpec, _integer, get_value, parameter_units, parse_path

if TYPE_CHECKING:
    import xarray as xr

__all__ = [
    "METHODS",
    "Constraint",
    "DesignVariable",
    "Objective",
    "OptimiseResult",
    "OptimiseSpec",
    "load_optimise",
    "optimise",
    "parse_optimise",
]

#: optimisation methods
METHODS = ("slsqp", "differential_evolution", "nsga2")
#: margin given to a constraint whose value is infinite on the satisfied side
SATISFIED_MARGIN = 1e3
#: margin given to every constraint of a candidate that could not be analysed
INVALID_MARGIN = -1e3
#: normalised margin SLSQP is asked to keep, so that the returned design meets every
#: constraint despite the solver's own tolerance (a relative 1e-7 of the bound)
SAFETY = 1e-7
_TOP_KEYS = {"crane", "title", "optimise", "quantities", "study"}
_OPT_KEYS = {
    "method",
    "objective",
    "objectives",
    "variables",
    "constraints",
    "seed",
    "max_iterations",
    "population",
    "tolerance",
    "step",
}


# ------------------------------------------------------------ the spec
@dataclass(frozen=True)
class DesignVariable:
    """One design variable: a number of the crane (or a factor on several) with bounds.

    Attributes
    ----------
    name : str
        The path (single number) or the table key (a factor on ``paths``).
    variable : str
        Identifier used in the datasets.
    parameters : tuple of Parameter
        The numbers it sets (their keys, units and base values).
    low, high : float
        Bounds (SI unit of the number, or dimensionless for a factor).
    scale : str
        ``"linear"`` or ``"log"``.
    factor : bool
        Whether the value multiplies the base value of every parameter.
    start : float
        Starting value (SLSQP).
    units : str
        SI unit of the value (``"1"`` for a factor).
    long_name : str
        Description.
    """

    name: str
    variable: str
    parameters: tuple[Parameter, ...]
    low: float
    high: float
    scale: str
    factor: bool
    start: float
    units: str
    long_name: str

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Values for normalised coordinates u in [0, 1]."""
        u = np.asarray(u, dtype=np.float64)
        if self.scale == "log":
            return np.exp(math.log(self.low) + u * math.log(self.high / self.low))
        return self.low + u * (self.high - self.low)

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        """Normalised coordinates of values x."""
        x = np.asarray(x, dtype=np.float64)
        if self.scale == "log":
            return np.log(x / self.low) / math.log(self.high / self.low)
        return (x - self.low) / (self.high - self.low)

    def columns(self, x: np.ndarray) -> np.ndarray:
        """The numbers of every parameter for values x, shape (n, len(parameters))."""
        x = np.asarray(x, dtype=np.float64).reshape(-1, 1)
        if not self.factor:
            return x
        return x * np.array([p.base_value for p in self.parameters])


@dataclass(frozen=True)
class Objective:
    """An objective: a quantity variable (at one coordinate of its extra dimensions).

    Attributes
    ----------
    quantity : str
        Variable name of a configured quantity.
    at : tuple of (str, int)
        Coordinates of its extra dimensions.
    sense : str
        ``"minimise"`` or ``"maximise"``.
    units : str
        SI unit of the quantity.
    """

    quantity: str
    at: tuple[tuple[str, int], ...] = ()
    sense: str = "minimise"
    units: str = "1"

    @property
    def label(self) -> str:
        """``quantity`` or ``quantity[dim=value]``, for tables and datasets."""
        return _label(self.quantity, self.at)


@dataclass(frozen=True)
class Constraint:
    """A constraint: quantity >= bound (``kind="min"``) or <= bound (``kind="max"``).

    Attributes
    ----------
    quantity : str
        Variable name of a configured quantity.
    at : tuple of (str, int)
        Coordinates of extra dimensions; the dimensions left open must hold
        everywhere.
    kind : str
        ``"min"`` or ``"max"``.
    bound : float
        The bound in the quantity's SI unit.
    scale : str
        ``"linear"``: margin (q - bound) / |bound|; ``"log"``: ln(q / bound).
    units : str
        SI unit of the quantity.
    elements : int
        Number of elements over the open dimensions (each one a constraint).
    """

    quantity: str
    at: tuple[tuple[str, int], ...]
    kind: str
    bound: float
    scale: str = "linear"
    units: str = "1"
    elements: int = 1

    @property
    def label(self) -> str:
        """``quantity`` or ``quantity[dim=value]``."""
        return _label(self.quantity, self.at)

    def describe(self) -> str:
        """E.g. ``frequency_hz[mode=1] >= 0.35 Hz``."""
        op = ">=" if self.kind == "min" else "<="
        unit = "" if self.units == "1" else f" {self.units}"
        return f"{self.label} {op} {self.bound:g}{unit}"

    def margin(self, values: np.ndarray) -> np.ndarray:
        """Normalised margins (>= 0 where the constraint holds), shape (points, elements).

        ``values`` has the points first and the open dimensions after; every
        element is a constraint of its own (the optimiser sees each one, a
        smooth function, rather than their minimum, which has kinks where
        the governing element changes).
        """
        q = np.asarray(values, dtype=np.float64).reshape(values.shape[0], -1)
        sign = 1.0 if self.kind == "min" else -1.0
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.scale == "log":
                g = sign * np.log(q / self.bound)
            else:
                g = sign * (q - self.bound) / (abs(self.bound) if self.bound != 0.0 else 1.0)
        g = np.where(np.isposinf(g), SATISFIED_MARGIN, g)
        return np.where(np.isnan(g) | np.isneginf(g), INVALID_MARGIN, g)


def _label(quantity: str, at: tuple[tuple[str, int], ...]) -> str:
    if not at:
        return quantity
    return f"{quantity}[{','.join(f'{d}={v}' for d, v in at)}]"


@dataclass(frozen=True, eq=False)
class OptimiseSpec:
    """A parsed, validated optimisation specification (module notes).

    Attributes
    ----------
    text : str
        The TOML text.
    base : Crane
        The base crane.
    variables : tuple of DesignVariable
    objectives : tuple of Objective
        One for SLSQP and differential evolution, two or more for NSGA-II.
    constraints : tuple of Constraint
    quantities : tuple
        Configured quantities (as in a sweep).
    method : str
        One of :data:`METHODS`.
    seed : int
        Seed of the evolutionary methods.
    max_iterations : int
        SLSQP iterations, or generations.
    population : int
        Differential evolution: population per variable; NSGA-II: individuals.
    tolerance : float
        Convergence tolerance on the normalised objective.
    step : float
        Finite-difference step in the normalised variables.
    title : str
    study : StudySpec
        A template study over the expanded parameters, whose points a batch replaces.
    """

    text: str
    base: Crane
    variables: tuple[DesignVariable, ...]
    objectives: tuple[Objective, ...]
    constraints: tuple[Constraint, ...]
    quantities: tuple[Any, ...]
    method: str
    seed: int
    max_iterations: int
    population: int
    tolerance: float
    step: float
    title: str
    study: StudySpec = field(repr=False)

    def points(self, x: np.ndarray) -> np.ndarray:
        """Parameter values of the study for design values x of shape (n, d)."""
        x = np.atleast_2d(np.asarray(x, dtype=np.float64))
        return np.column_stack([v.columns(x[:, i]) for i, v in enumerate(self.variables)])

    def crane(self, x: Sequence[float]) -> Crane:
        """The crane of design values x (one value per variable)."""
        params = self.study.parameters
        values = self.points(np.asarray(x, dtype=np.float64).reshape(1, -1))[0]
        crane_params = [(p, v) for p, v in zip(params, values, strict=True)]
        keep = [(p, v) for p, v in crane_params if p.keys[0] != "quantities"]
        if not keep:
            return self.base
        return with_values(
            self.base,
            tuple(p.keys for p, _ in keep),
            tuple(p.integer for p, _ in keep),
            np.array([v for _, v in keep]),
        )

    @property
    def start(self) -> np.ndarray:
        """The starting design values."""
        return np.array([v.start for v in self.variables])


def _number(where: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(where, "must be a number", value)
    out = float(value)
    if not math.isfinite(out):
        raise ParameterError(where, "must be finite", value)
    return out


def _table(where: str, raw: object, allowed: set[str]) -> dict[str, Any]:
    if not isinstance(raw, Mapping):
        raise ParameterError(where, "must be a table", raw)
    unknown = sorted(set(raw) - allowed)
    if unknown:
        raise ParameterError(
            f"{where}.{unknown[0]}", f"is not a known key (allowed: {', '.join(sorted(allowed))})"
        )
    return dict(raw)


def _parameter(path: str, where: str, base_dict: Mapping[str, Any], units: dict) -> Parameter:
    try:
        keys, name = parse_path(path, base_dict)
    except ParameterError as err:
        raise ParameterError(where, err.requirement) from None
    value = get_value(base_dict, keys)
    if isinstance(value, int):
        raise ParameterError(where, f"{name} is an integer; it cannot be a design variable")
    unit = units[str(keys[1])][str(keys[2])][1] if keys[0] == "quantities" else None
    return Parameter(
        name=name,
        keys=keys,
        units=unit or parameter_units(keys),
        base_value=float(value),
        integer=False,
        distribution="uniform",
        arguments=(0.0, 1.0),
    )


def _variable(key: str, raw: object, base_dict: Mapping[str, Any], units: dict) -> DesignVariable:
    where = f'optimise.variables."{key}"'
    opts = _table(where, raw, {"low", "high", "scale", "start", "paths"})
    for name in ("low", "high"):
        if name not in opts:
            raise ParameterError(f"{where}.{name}", "is required (the bound of the variable)")
    low = _number(f"{where}.low", opts["low"])
    high = _number(f"{where}.high", opts["high"])
    if not low < high:
        raise ParameterError(f"{where}.high", f"must be > low ({low:g})", high)
    scale = opts.get("scale", "linear")
    if scale not in ("linear", "log"):
        raise ParameterError(f"{where}.scale", 'must be "linear" or "log"', scale)
    if scale == "log" and low <= 0.0:
        raise ParameterError(f"{where}.low", 'must be > 0 with scale = "log"', low)
    factor = "paths" in opts
    if factor:
        paths = opts["paths"]
        if not isinstance(paths, list) or not paths or not all(isinstance(p, str) for p in paths):
            raise ParameterError(f"{where}.paths", "must be a list of parameter paths", paths)
        params = tuple(
            _parameter(p, f"{where}.paths[{i}]", base_dict, units) for i, p in enumerate(paths)
        )
        variable = _identifier(key)
        units_ = "1"
        long_name = "factor on " + ", ".join(parameter_long_name(p.keys) for p in params)
        natural = 1.0
    else:
        params = (_parameter(key, where, base_dict, units),)
        variable = parameter_variable(params[0].keys)
        units_ = params[0].units
        long_name = parameter_long_name(params[0].keys)
        natural = params[0].base_value
    if "start" in opts:
        start = _number(f"{where}.start", opts["start"])
        if not low <= start <= high:
            raise ParameterError(f"{where}.start", f"must be within [{low:g}, {high:g}]", start)
    else:
        mid = math.sqrt(low * high) if scale == "log" else 0.5 * (low + high)
        start = natural if low <= natural <= high else mid
    return DesignVariable(
        name=key,
        variable=variable,
        parameters=params,
        low=low,
        high=high,
        scale=scale,
        factor=factor,
        start=start,
        units=units_,
        long_name=long_name,
    )


def _target(where: str, raw: Mapping[str, Any], available: Mapping[str, Any]) -> tuple:
    """(quantity, at, units) of an objective or a constraint, checked against the variables."""
    if "quantity" not in raw:
        raise ParameterError(f"{where}.quantity", "is required (a variable of [quantities])")
    name = raw["quantity"]
    if name not in available:
        known = ", ".join(sorted(available))
        raise ParameterError(
            f"{where}.quantity",
            f"is not a variable of the configured quantities (available: {known}; "
            "configure its quantity in [quantities])",
            name,
        )
    var = available[name]
    at_raw = raw.get("at", {})
    if not isinstance(at_raw, Mapping):
        raise ParameterError(f"{where}.at", "must be a table of dimension = coordinate", at_raw)
    at = []
    for dim, value in at_raw.items():
        if dim not in var.dims:
            dims = ", ".join(var.dims) or "none"
            raise ParameterError(f"{where}.at.{dim}", f"is not a dimension of {name} ({dims})")
        coords = var.coords[var.dims.index(dim)]
        if isinstance(value, bool) or value not in coords:
            raise ParameterError(
                f"{where}.at.{dim}", f"must be one of {', '.join(map(str, coords))}", value
            )
        at.append((str(dim), int(value)))
    return name, tuple(at), var.units, var


def _objective(where: str, raw: object, available: Mapping[str, Any]) -> Objective:
    opts = _table(where, raw, {"quantity", "at", "sense"})
    name, at, units, var = _target(where, opts, available)
    open_dims = [d for d in var.dims if d not in dict(at)]
    if open_dims:
        raise ParameterError(
            f"{where}.at",
            f"must pick one coordinate of {', '.join(open_dims)} (an objective is one number)",
        )
    sense = opts.get("sense", "minimise")
    if sense not in ("minimise", "maximise"):
        raise ParameterError(f"{where}.sense", 'must be "minimise" or "maximise"', sense)
    return Objective(name, at, sense, units)


def _constraint(where: str, raw: object, available: Mapping[str, Any]) -> Constraint:
    opts = _table(where, raw, {"quantity", "at", "min", "max", "scale"})
    name, at, units, var = _target(where, opts, available)
    fixed = dict(at)
    elements = math.prod(
        len(c) for d, c in zip(var.dims, var.coords, strict=True) if d not in fixed
    )
    kinds = [k for k in ("min", "max") if k in opts]
    if len(kinds) != 1:
        raise ParameterError(where, "needs exactly one of min (quantity >= bound) or max (<=)")
    kind = kinds[0]
    bound = _number(f"{where}.{kind}", opts[kind])
    scale = opts.get("scale", "linear")
    if scale not in ("linear", "log"):
        raise ParameterError(f"{where}.scale", 'must be "linear" or "log"', scale)
    if scale == "log" and bound <= 0.0:
        raise ParameterError(f"{where}.{kind}", 'must be > 0 with scale = "log"', bound)
    return Constraint(name, at, kind, bound, scale, units, elements)


def parse_optimise(
    text: str,
    base_dir: str | os.PathLike[str] | None = None,
    *,
    quantities: Mapping[str, Any] | None = None,
    limits: Limits | None = None,
) -> OptimiseSpec:
    """Parse and validate an optimisation specification (module notes).

    Parameters
    ----------
    text : str
        TOML text.
    base_dir : path, optional
        Folder that a relative ``crane = "file.toml"`` is resolved against.
    quantities : mapping, optional
        Quantity registry (default
        :data:`stackercrane.studies.sweep.quantities.QUANTITIES`); pass an
        extended copy to optimise quantities of your own.
    limits : Limits, optional
        Bounds on the work (``max_samples`` bounds the evaluations of one
        batch, ``max_dof`` the model).

    Raises
    ------
    ParameterError
        Naming the entry that is not admissible.
    """
    from .sweep.spec import _check_dof, _sweepable, read_header

    data, base, title, configured = read_header(text, base_dir, quantities, _TOP_KEYS)
    study = _table("study", data.get("study", {}), {"chunk_size"})
    chunk = _integer("study.chunk_size", study.get("chunk_size", 256), 1)
    if "optimise" not in data:
        raise ParameterError("optimise", "is required (the table of the optimisation)")
    opt = _table("optimise", data["optimise"], _OPT_KEYS)
    method = opt.get("method", "slsqp")
    if method not in METHODS:
        raise ParameterError("optimise.method", f"must be one of {', '.join(METHODS)}", method)

    base_dict = base.to_dict()
    sweepable = _sweepable(configured)
    if sweepable:
        base_dict["quantities"] = {
            k: {n: v for n, (v, _) in o.items()} for k, o in sweepable.items()
        }
    raw_vars = opt.get("variables")
    if not isinstance(raw_vars, Mapping) or not raw_vars:
        raise ParameterError(
            "optimise.variables", "must be a table with at least one design variable"
        )
    design = tuple(_variable(k, v, base_dict, sweepable) for k, v in raw_vars.items())
    names = [p.name for v in design for p in v.parameters]
    for i, n in enumerate(names):
        if n in names[:i]:
            raise ParameterError(f'optimise.variables."{n}"', "is set by two design variables")

    available = {v.name: v for v in quantity_variables(configured) if not v.coordinate}
    if ("objective" in opt) == ("objectives" in opt):
        raise ParameterError("optimise", "needs exactly one of objective or objectives")
    if "objective" in opt:
        objectives = (_objective("optimise.objective", opt["objective"], available),)
    else:
        raw = opt["objectives"]
        if not isinstance(raw, list) or not raw:
            raise ParameterError("optimise.objectives", "must be a list of objectives", raw)
        objectives = tuple(
            _objective(f"optimise.objectives[{i}]", o, available) for i, o in enumerate(raw)
        )
    if method == "nsga2" and len(objectives) < 2:
        raise ParameterError("optimise.objectives", "nsga2 needs at least two objectives")
    if method != "nsga2" and len(objectives) != 1:
        raise ParameterError(
            "optimise.objectives", f'{method} takes one objective; use method = "nsga2"'
        )
    raw_cons = opt.get("constraints", [])
    if not isinstance(raw_cons, list):
        raise ParameterError("optimise.constraints", "must be a list of tables", raw_cons)
    constraints = tuple(
        _constraint(f"optimise.constraints[{i}]", c, available) for i, c in enumerate(raw_cons)
    )
    seed = _integer("optimise.seed", opt.get("seed", 0), 0)
    default_iterations = 100 if method == "slsqp" else 50
    iterations = _integer(
        "optimise.max_iterations", opt.get("max_iterations", default_iterations), 1
    )
    population = _integer(
        "optimise.population", opt.get("population", 15 if method != "nsga2" else 40), 4
    )
    tolerance = _number("optimise.tolerance", opt.get("tolerance", 1e-9))
    step = _number("optimise.step", opt.get("step", 1e-6))
    if not 0 < tolerance < 1:
        raise ParameterError("optimise.tolerance", "must be in (0, 1)", tolerance)
    if not 0 < step <= 0.1:
        raise ParameterError("optimise.step", "must be in (0, 0.1]", step)
    batch = population * (len(design) if method == "differential_evolution" else 1)
    check_limit("optimise.population", max(batch, len(design) + 1), limits, "max_samples")

    params = tuple(p for v in design for p in v.parameters)
    template = StudySpec(
        text=text,
        base=base,
        parameters=params,
        quantities=configured,
        kind="monte_carlo",
        sampling="random",
        samples=1,
        seed=0,
        chunk_size=chunk,
        title=title,
        _points=np.array([[p.base_value for p in params]]),
    )
    _check_dof(template, limits)
    return OptimiseSpec(
        text=text,
        base=base,
        variables=design,
        objectives=objectives,
        constraints=constraints,
        quantities=configured,
        method=method,
        seed=seed,
        max_iterations=iterations,
        population=population,
        tolerance=tolerance,
        step=step,
        title=title,
        study=template,
    )


def load_optimise(
    path: str | os.PathLike[str],
    *,
    quantities: Mapping[str, Any] | None = None,
    limits: Limits | None = None,
) -> OptimiseSpec:
    """Read an optimisation specification from a TOML file (see :func:`parse_optimise`)."""
    from ..core.limits import DEFAULT_LIMITS

    path = Path(path)
    check_limit(str(path), path.stat().st_size, limits or DEFAULT_LIMITS, "max_file_size")
    text = path.read_text(encoding="utf-8")
    return parse_optimise(text, path.parent, quantities=quantities, limits=limits)


# ------------------------------------------------------------- evaluation
@dataclass
class _Batches:
    """Evaluates batches of designs on a backend and records every evaluation."""

    spec: OptimiseSpec
    run: Callable[[StudySpec], xr.Dataset]
    on_batch: Callable[[int, int], None] | None = None
    records: list[dict[str, np.ndarray]] = field(default_factory=list)
    cache: dict[bytes, tuple[np.ndarray, np.ndarray, bool]] = field(default_factory=dict)
    batches: int = 0
    evaluations: int = 0
    scale: np.ndarray | None = None

    def evaluate(self, u: np.ndarray) -> None:
        """Compute the designs of normalised coordinates ``u`` (n, d) not computed yet."""
        u = np.atleast_2d(np.asarray(u, dtype=np.float64))
        todo = []
        for row in u:
            key = row.tobytes()
            if key not in self.cache and all(key != r.tobytes() for r in todo):
                todo.append(row)
        if not todo:
            return
        uu = np.array(todo)
        x = np.column_stack([v.from_unit(uu[:, i]) for i, v in enumerate(self.spec.variables)])
        study = replace(self.spec.study, samples=len(todo), _points=self.spec.points(x))
        ds = self.run(study)
        objectives = np.column_stack([_values(ds, o) for o in self.spec.objectives])
        margins = np.column_stack(
            [c.margin(_values(ds, c)) for c in self.spec.constraints] or [np.zeros((len(todo), 0))]
        ).reshape(len(todo), -1)
        valid = np.asarray(ds["valid"].values, dtype=bool)
        self.batches += 1
        for i, row in enumerate(uu):
            self.cache[row.tobytes()] = (objectives[i], margins[i], bool(valid[i]))
        self.evaluations += len(todo)
        self.records.append(
            {
                "x": x,
                "objectives": objectives,
                "margins": margins,
                "valid": valid,
                "batch": np.full(len(todo), self.batches, dtype=np.int32),
                "constraint_values": np.column_stack(
                    [_worst(ds, c) for c in self.spec.constraints] or [np.zeros((len(todo), 0))]
                ).reshape(len(todo), -1),
            }
        )
        if self.on_batch is not None:
            self.on_batch(self.batches, self.evaluations)

    def values(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        """(objectives, margins, valid) of one design (computed if needed)."""
        u = np.asarray(u, dtype=np.float64)
        key = u.tobytes()
        if key not in self.cache:
            self.evaluate(u.reshape(1, -1))
        return self.cache[key]

    def history(self) -> dict[str, np.ndarray]:
        """Every evaluation in order, as arrays."""
        if not self.records:
            raise ParameterError("optimise", "evaluated no design")
        return {k: np.concatenate([r[k] for r in self.records]) for k in self.records[0]}


def _select(ds: xr.Dataset, target: Objective | Constraint) -> np.ndarray:
    da = ds[target.quantity]
    if target.at:
        da = da.sel(dict(target.at))
    return np.asarray(da.values, dtype=np.float64)


def _values(ds: xr.Dataset, target: Objective | Constraint) -> np.ndarray:
    """The objective's number per point, or a constraint's values (points first)."""
    return _select(ds, target)


def _worst(ds: xr.Dataset, c: Constraint) -> np.ndarray:
    """The constraint's worst value per point (the smallest for min, the largest for max)."""
    q = _select(ds, c).reshape(ds.sizes["sample"], -1)
    with np.errstate(invalid="ignore"):
        return np.min(q, axis=1) if c.kind == "min" else np.max(q, axis=1)


# --------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class OptimiseResult:
    """The outcome of :func:`optimise`.

    Attributes
    ----------
    spec : OptimiseSpec
    x : ndarray, shape (d,)
        The best feasible design (values of the design variables), or the
        least infeasible one if none is feasible (``feasible`` False).
    crane : Crane
        The crane of ``x``.
    objectives : ndarray, shape (k,)
        Its objective values (SI units of the quantities).
    constraint_values : ndarray, shape (m,)
        Its worst value of every constraint's quantity.
    feasible : bool
        Whether every constraint holds at ``x``.
    success : bool
        Whether the optimiser reports convergence.
    message : str
        The optimiser's message.
    evaluations : int
        Designs computed.
    batches : int
        Batches sent to the backend.
    seconds : float
        Wall time.
    history : xarray.Dataset
        Every evaluation (dimension ``evaluation``).
    front : xarray.Dataset or None
        NSGA-II: the Pareto front of the feasible designs (dimension ``design``).
    """

    spec: OptimiseSpec
    x: np.ndarray
    crane: Crane
    objectives: np.ndarray
    constraint_values: np.ndarray
    feasible: bool
    success: bool
    message: str
    evaluations: int
    batches: int
    seconds: float
    history: xr.Dataset
    front: xr.Dataset | None = None

    def __repr__(self) -> str:
        return concise_repr(self, "feasible", "success", "evaluations", "objectives")

    def metrics(self) -> dict[str, object]:
        """JSON-ready summary (SI units; non-finite numbers as None)."""

        def num(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        return {
            "method": self.spec.method,
            "success": self.success,
            "feasible": self.feasible,
            "message": self.message,
            "evaluations": self.evaluations,
            "batches": self.batches,
            "seconds": self.seconds,
            "design": {v.name: num(x) for v, x in zip(self.spec.variables, self.x, strict=True)},
            "objectives": {
                o.label: num(v) for o, v in zip(self.spec.objectives, self.objectives, strict=True)
            },
            "constraints": {
                c.describe(): num(v)
                for c, v in zip(self.spec.constraints, self.constraint_values, strict=True)
            },
            "front_designs": None if self.front is None else int(self.front.sizes["design"]),
        }

    def dataset(self) -> xr.Dataset:
        """The front (NSGA-II) or the history, to write as NetCDF."""
        return self.front if self.front is not None else self.history


def _attrs(spec: OptimiseSpec) -> dict[str, Any]:
    from .. import __version__

    return {
        "Conventions": CONVENTIONS,
        "title": spec.title or "stackercrane design optimisation",
        "source": f"stackercrane {__version__}",
        "references": "multi-body model of single-mast stacker cranes (Hajdu & Gaspar)",
        "method": spec.method,
        "spec": spec.text,
        "crane": spec.base.to_toml(),
    }


def _dataset(
    spec: OptimiseSpec, h: Mapping[str, np.ndarray], dim: str, extra: Mapping[str, Any]
) -> xr.Dataset:
    import xarray as xr

    n = h["x"].shape[0]
    coords: dict[str, Any] = {
        dim: (dim, np.arange(n, dtype=np.int32), {"long_name": f"{dim} number", "units": "1"})
    }
    data: dict[str, Any] = {}
    for i, v in enumerate(spec.variables):
        attrs = {
            "units": v.units,
            "long_name": v.long_name,
            "toml_path": ", ".join(p.name for p in v.parameters),
            "bounds_low": v.low,
            "bounds_high": v.high,
            "scale": v.scale,
        }
        coords[v.variable] = (dim, h["x"][:, i].copy(), attrs)
    for i, o in enumerate(spec.objectives):
        name = _identifier(f"objective_{o.label}")
        data[name] = (
            dim,
            h["objectives"][:, i].copy(),
            {"units": o.units, "long_name": f"{o.sense} {o.label}", "quantity": o.label},
        )
    for j, c in enumerate(spec.constraints):
        name = _identifier(f"constraint_{j + 1}_{c.label}")
        data[name] = (
            dim,
            h["constraint_values"][:, j].copy(),
            {
                "units": c.units,
                "long_name": f"worst {c.label}, {c.describe()}",
                "bound": c.bound,
                "quantity": c.label,
            },
        )
    feasible = np.all(h["margins"] >= 0.0, axis=1) & h["valid"]
    data["feasible"] = (
        dim,
        feasible.astype(np.int8),
        {"long_name": "every constraint holds", "units": "1", "flag_values": [0, 1]},
    )
    data["valid"] = (dim, h["valid"].astype(np.int8), {"long_name": "analysed", "units": "1"})
    for k, (values, attrs) in extra.items():
        data[k] = (dim, values, attrs)
    return xr.Dataset(data, coords=coords, attrs=_attrs(spec))


def _best(spec: OptimiseSpec, h: Mapping[str, np.ndarray]) -> int:
    """Index of the best feasible evaluation, else the least infeasible one."""
    margins = h["margins"]
    feasible = np.all(margins >= 0.0, axis=1) & h["valid"]
    sign = -1.0 if spec.objectives[0].sense == "maximise" else 1.0
    f = sign * h["objectives"][:, 0]
    if feasible.any():
        f = np.where(feasible, f, np.inf)
        return int(np.nanargmin(f))
    worst = np.min(margins, axis=1) if margins.shape[1] else np.zeros(len(f))
    return int(np.argmax(np.where(h["valid"], worst, -np.inf)))


# ---------------------------------------------------------------- drivers
def _normalised(spec: OptimiseSpec, batches: _Batches, u0: np.ndarray) -> tuple:
    """Objective and constraint functions of normalised u for scipy (minimisation)."""
    batches.evaluate(u0.reshape(1, -1))
    f0 = batches.values(u0)[0][0]
    scale = abs(f0) if math.isfinite(f0) and f0 != 0.0 else 1.0
    sign = -1.0 if spec.objectives[0].sense == "maximise" else 1.0
    invalid = 1e3

    def fun(u: np.ndarray) -> float:
        f, _, valid = batches.values(u)
        return float(sign * f[0] / scale) if valid and math.isfinite(f[0]) else invalid

    def cons(u: np.ndarray) -> np.ndarray:
        return batches.values(u)[1]

    return fun, cons


def _stencil(u: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Forward-difference neighbours of u inside [0, 1] (backward at the upper bound)."""
    h = np.where(u + step <= 1.0, step, -step)
    return u + np.diag(h), h


def _slsqp(spec: OptimiseSpec, batches: _Batches, u0: np.ndarray) -> tuple[np.ndarray, bool, str]:
    from scipy.optimize import minimize

    fun, cons = _normalised(spec, batches, u0)

    def gradients(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        nbrs, h = _stencil(u, spec.step)
        batches.evaluate(np.vstack((u, nbrs)))  # one batch: the design and its neighbours
        f = fun(u)
        g = cons(u)
        jf = np.array([(fun(n) - f) / hi for n, hi in zip(nbrs, h, strict=True)])
        jg = np.array([(cons(n) - g) / hi for n, hi in zip(nbrs, h, strict=True)]).T
        return jf, jg.reshape(-1, u.size)

    constraints = []
    if spec.constraints:  # asked with a small safety margin: SLSQP ends on active bounds
        constraints.append(
            {"type": "ineq", "fun": lambda u: cons(u) - SAFETY, "jac": lambda u: gradients(u)[1]}
        )
    res = minimize(
        fun,
        u0,
        jac=lambda u: gradients(u)[0],
        method="SLSQP",
        bounds=[(0.0, 1.0)] * u0.size,
        constraints=constraints,
        options={"maxiter": spec.max_iterations, "ftol": spec.tolerance},
    )
    return np.clip(res.x, 0.0, 1.0), bool(res.success), str(res.message)


def _differential_evolution(
    spec: OptimiseSpec, batches: _Batches, u0: np.ndarray
) -> tuple[np.ndarray, bool, str]:
    from scipy.optimize import NonlinearConstraint, differential_evolution

    fun, cons = _normalised(spec, batches, u0)

    def vfun(u: np.ndarray) -> np.ndarray:
        cols = np.atleast_2d(u.T) if u.ndim == 2 else u.reshape(1, -1)
        batches.evaluate(cols)  # a generation: one batch
        return np.array([fun(c) for c in cols])

    def vcons(u: np.ndarray) -> np.ndarray:
        cols = np.atleast_2d(u.T) if u.ndim == 2 else u.reshape(1, -1)
        batches.evaluate(cols)
        out = np.array([cons(c) for c in cols]).T
        return out if u.ndim == 2 else out[:, 0]

    constraints = [NonlinearConstraint(vcons, 0.0, np.inf)] if spec.constraints else []
    res = differential_evolution(
        vfun,
        [(0.0, 1.0)] * u0.size,
        constraints=constraints,
        vectorized=True,
        updating="deferred",
        popsize=spec.population,
        maxiter=spec.max_iterations,
        rng=np.random.default_rng(spec.seed),
        polish=False,
        x0=u0,
        tol=1e-6,
    )
    u, ok, msg = _slsqp(spec, batches, np.clip(res.x, 0.0, 1.0))
    return u, bool(ok), f"differential evolution: {res.message}; SLSQP refinement: {msg}"


def _nsga2(spec: OptimiseSpec, batches: _Batches) -> tuple[np.ndarray, bool, str]:
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize

    signs = np.array([-1.0 if o.sense == "maximise" else 1.0 for o in spec.objectives])
    d = len(spec.variables)
    m = sum(c.elements for c in spec.constraints)

    class _Problem(Problem):
        def _evaluate(self, x: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any):
            batches.evaluate(x)
            vals = [batches.values(row) for row in x]
            f = np.array([v[0] * signs if v[2] else np.full(signs.size, np.inf) for v in vals])
            out["F"] = np.where(np.isfinite(f), f, 1e300)
            if m:
                out["G"] = -np.array([v[1] for v in vals])

    problem = _Problem(n_var=d, n_obj=len(spec.objectives), n_ieq_constr=m, xl=0.0, xu=1.0)
    # the first generation: the starting design and uniform random designs (seeded), so
    # that a known good design (e.g. a single-objective optimum) is part of the search
    rng = np.random.default_rng(spec.seed)
    u0 = np.clip([v.to_unit(np.array(v.start)) for v in spec.variables], 0.0, 1.0)
    first = np.vstack((np.asarray(u0, dtype=np.float64), rng.random((spec.population - 1, d))))
    res = minimize(
        problem,
        NSGA2(pop_size=spec.population, sampling=first),
        ("n_gen", spec.max_iterations),
        seed=spec.seed,
        verbose=False,
    )
    if res.X is None:
        return np.zeros((0, d)), False, "NSGA-II found no feasible design"
    return np.atleast_2d(res.X), True, f"NSGA-II: {spec.max_iterations} generations"


def _pareto(f: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated rows of f (all minimised), in order of the first column."""
    keep = []
    for i in range(f.shape[0]):
        dominated = np.all(f <= f[i], axis=1) & np.any(f < f[i], axis=1)
        if not dominated.any():
            keep.append(i)
    idx = np.array(keep, dtype=int)
    _, first = np.unique(f[idx], axis=0, return_index=True)  # one of equal designs
    idx = idx[np.sort(first)]
    return idx[np.argsort(f[idx, 0], kind="stable")]


def optimise(
    spec: OptimiseSpec,
    *,
    backend: str = "serial",
    workers: int | None = None,
    scheduler: str | None = None,
    client: Any = None,
    progress: bool | IO[str] | None = False,
    on_note: Callable[[str], None] | None = None,
) -> OptimiseResult:
    """Solve an optimisation specification.

    Parameters
    ----------
    spec : OptimiseSpec
        From :func:`load_optimise` or :func:`parse_optimise`.
    backend, workers, scheduler, client
        Where the batches are computed, as for
        :func:`~stackercrane.studies.sweep.run_study`; one worker pool
        (``"processes"``) or one Dask client computes every batch of the run.
    progress : bool or file
        Write one line per batch (designs so far, best feasible objective) to
        stderr (``True``) or a stream.
    on_note : callable, optional
        Called with the notes of the backend.

    Returns
    -------
    OptimiseResult
    """
    import sys

    from .sweep.backends import Session
    from .sweep.run import evaluate_chunk, run_study

    if not isinstance(spec, OptimiseSpec):
        raise ParameterError("spec", "must be an OptimiseSpec (see load_optimise)", spec)
    stream = None if not progress else (sys.stderr if progress is True else progress)
    t0 = time.perf_counter()

    session = Session(backend, workers, scheduler, client, on_note)

    def run(study: StudySpec) -> xr.Dataset:
        return run_study(study, on_note=on_note, **session.options(evaluate_chunk))

    def report(batch: int, evaluations: int) -> None:
        if stream is not None:
            stream.write(
                f"\roptimise: batch {batch}, {evaluations} designs, "
                f"{time.perf_counter() - t0:.1f} s"
            )
            stream.flush()

    batches = _Batches(spec, run, report)
    u0 = np.array([v.to_unit(np.array(v.start)) for v in spec.variables], dtype=np.float64)
    u0 = np.clip(u0, 0.0, 1.0)
    front = None
    try:
        if spec.method == "slsqp":
            u, success, message = _slsqp(spec, batches, u0)
        elif spec.method == "differential_evolution":
            u, success, message = _differential_evolution(spec, batches, u0)
        else:
            U, success, message = _nsga2(spec, batches)
            u = U[0] if U.size else u0
    finally:
        session.close()
        if stream is not None:
            stream.write("\n")
            stream.flush()
    h = batches.history()
    history = _dataset(
        spec, h, "evaluation", {"batch": (h["batch"], {"long_name": "batch", "units": "1"})}
    )
    if spec.method == "nsga2":
        signs = np.array([-1.0 if o.sense == "maximise" else 1.0 for o in spec.objectives])
        ok = np.all(h["margins"] >= 0.0, axis=1) & h["valid"]
        ok &= np.all(np.isfinite(h["objectives"]), axis=1)
        where = np.flatnonzero(ok)
        if where.size:
            idx = where[_pareto(h["objectives"][where] * signs)]
            sub = {k: v[idx] for k, v in h.items()}
            front = _dataset(spec, sub, "design", {})
            best = int(idx[0])
        else:
            best = _best(spec, h)
    else:
        # the final design is the optimiser's; it is re-evaluated (cached) with the rest
        batches.values(u)
        h = batches.history()
        best = _best(spec, h)
    feasible = bool(np.all(h["margins"][best] >= 0.0) and h["valid"][best])
    x = h["x"][best]
    return OptimiseResult(
        spec=spec,
        x=x.copy(),
        crane=spec.crane(x),
        objectives=h["objectives"][best].copy(),
        constraint_values=h["constraint_values"][best].copy(),
        feasible=feasible,
        success=success,
        message=message,
        evaluations=batches.evaluations,
        batches=batches.batches,
        seconds=time.perf_counter() - t0,
        history=history
        if spec.method == "nsga2"
        else _dataset(
            spec, h, "evaluation", {"batch": (h["batch"], {"long_name": "batch", "units": "1"})}
        ),
        front=front,
    )
