"""A worked design study: the lightest mast of a 30 m crane for a throughput and a life.

    python examples/design_study.py [OUT_DIR] [--quick]

From the first sizing (examples/design_study_crane.toml) to the lightest mast
that meets examples/design_study.toml (80 single-command cycles per hour in
the rack examples/design_study_rack.toml, 25 years of fatigue life at the foot
and the joint, 150 MPa, buckling factor 10): SLSQP over the wall thickness of
both hollow sections and the travel acceleration, the optimum re-checked on a
plant 3 % softer than the model, the Pareto front of mast mass against
throughput (NSGA-II) and a Morris screening of the optimum.  Writes
crane.toml, optimisation.nc, front.nc, morris.nc and the figures
optimisation.png, front.png, morris.png to OUT_DIR (default: the current
folder).  ``--quick`` (for the tests) runs the same steps on one sample
compartment, from a start near the optimum, with tiny NSGA-II and Morris runs.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from stackercrane.output.plotting import save_figure
from stackercrane.output.plotting.optimise import plot_morris, plot_optimisation, plot_pareto
from stackercrane.studies.optimise import optimise, parse_optimise
from stackercrane.studies.sensitivity import parse_sensitivity, sensitivity
from stackercrane.studies.sweep.dataset import write_netcdf
from stackercrane.studies.sweep.quantities import Point, with_swept_options

HERE = Path(__file__).resolve().parent
#: --quick: one near compartment (6 m along, 3 m up: short, cheap moves) instead of the grid
QUICK_RACK = (
    "rack = { rack = { column_positions = [6.0], level_positions = [3.0] }, "
    "handling = { pick = 5.0, drop = 5.0 }, hoist = { v_max = 1.5 } }"
)


def evaluate(spec, crane, drive: float = 1.0) -> dict[str, float]:
    """The worst value of every constraint's quantity and the mass, for one crane.

    ``drive`` is the acceleration factor (the options it scales are set as the
    optimisation sets them); the quantities are computed here, not by the optimiser.
    """
    keys = [p.keys for v in spec.variables if v.factor for p in v.parameters]
    values = [drive * p.base_value for v in spec.variables if v.factor for p in v.parameters]
    point = Point(crane.model())
    out: dict[str, np.ndarray] = {}
    for q in with_swept_options(spec.quantities, keys, values):
        out.update(q.compute(point))
    result = {"mast_mass": float(out["mast_mass"])}
    for c in spec.constraints:
        v = np.asarray(out[c.quantity], dtype=np.float64)
        result[c.describe()] = float(v.min() if c.kind == "min" else v.max())
    return result


def show(title: str, values: dict[str, float]) -> None:
    print(title)
    for k, v in values.items():
        print(f"  {k}: {v:.5g}")


def specification(quick: bool) -> str:
    """The optimisation of examples/design_study.toml (smaller with --quick)."""
    text = (HERE / "design_study.toml").read_text(encoding="utf-8")
    if quick:
        text = text.replace('rack = "design_study_rack.toml"', QUICK_RACK)
        text = text.replace("min = 80.0", "min = 150.0")
        text = text.replace(
            "low = 0.006, high = 0.028 }", "low = 0.006, high = 0.028, start = 0.0085 }"
        )
        text = text.replace(
            "low = 0.005, high = 0.020 }", "low = 0.005, high = 0.020, start = 0.0063 }"
        )
        text = text.replace("low = 0.5\nhigh = 2.0", "low = 0.5\nhigh = 2.0\nstart = 0.8")

    return text


def with_start(text: str, spec, x) -> str:
    """The specification ``text`` with the design variables starting at ``x``."""
    import re

    for v, value in zip(spec.variables, x, strict=True):
        inline = re.compile(rf'^("{re.escape(v.name)}" = {{[^}}]*?)(, start = [^,}}]+)? }}', re.M)
        if inline.search(text):
            text = inline.sub(rf"\g<1>, start = {value:.6g} }}", text)
        else:  # a table of its own: [optimise.variables.<name>]
            head = f"[optimise.variables.{v.name}]\n"
            body = text.split(head, 1)[1].split("\n\n", 1)[0]
            new = "\n".join(ln for ln in body.splitlines() if not ln.startswith("start ="))
            text = text.replace(head + body, f"{head}{new}\nstart = {value:.6g}")
    return text


def main(argv: list[str]) -> int:
    quick = "--quick" in argv
    args = [a for a in argv if a != "--quick"]
    out = Path(args[0]) if args else Path(".")
    out.mkdir(parents=True, exist_ok=True)
    text = specification(quick)
    spec = parse_optimise(text, HERE)
    backend = {"backend": "serial"} if quick else {"backend": "processes", "workers": 2}

    show(f"first sizing ({spec.base.name}), acceleration 1.0 m/s^2:", evaluate(spec, spec.base))

    result = optimise(spec, **backend)
    print(f"SLSQP: {result.message}; {result.evaluations} designs, {result.seconds:.1f} s")
    for v, x in zip(spec.variables, result.x, strict=True):
        print(f"  {v.name} = {x:.5g}")
    drive = float(result.x[-1])
    optimum = replace(result.crane, name="30 m stacker crane, lightest mast")
    optimum.write_toml(out / "crane.toml")
    show("lightest mast, every constraint (re-evaluated):", evaluate(spec, optimum, drive))
    write_netcdf(result.history, out / "optimisation.nc")
    save_figure(plot_optimisation(result.history), out / "optimisation.png")

    # a plant that differs from the model: Young's modulus (every stiffness) 3 % lower
    softer = replace(optimum, material=replace(optimum.material, youngs_modulus=0.97 * 2.1e11))
    show("the same mast with every stiffness 3 % lower:", evaluate(spec, softer, drive))

    # mast mass against throughput: the Pareto front (the other constraints kept)
    front_text = text.replace('method = "slsqp"', 'method = "nsga2"').replace(
        'objective = { quantity = "mast_mass" }',
        'objectives = [{ quantity = "mast_mass" }, '
        '{ quantity = "throughput", sense = "maximise" }]\n'
        f"population = {4 if quick else 24}\nmax_iterations = {1 if quick else 12}\nseed = 1",
    )
    first, rest = front_text.split('[[optimise.constraints]]\nquantity = "throughput"', 1)
    front_text = first + rest.split("\n\n", 1)[1]  # without the throughput constraint
    # the lightest mast found above is one design of the first generation
    front_text = with_start(front_text, spec, result.x)
    front = optimise(parse_optimise(front_text, HERE), **backend)
    assert front.front is not None
    write_netcdf(front.front, out / "front.nc")
    save_figure(plot_pareto(front.history, front.front), out / "front.png")
    f = front.front
    print(f"Pareto front: {f.sizes['design']} designs of {front.evaluations} evaluated")
    for m, n, a in zip(
        f.objective_mast_mass.values,
        f.objective_throughput.values,
        f.acceleration.values,
        strict=True,
    ):
        print(f"  {m:8.1f} kg  {n:6.2f} per hour  a = {a:.3f} m/s^2")

    # which inputs matter at the optimum: Morris screening
    a = drive * 1.0
    morris = f"""
crane = "{(out / "crane.toml").resolve().as_posix()}"
[sensitivity]
method = "morris"
samples = {2 if quick else 8}
seed = 2
[sensitivity.parameters]
"material.youngs_modulus" = {{ low = 2.0e11, high = 2.2e11 }}
"lifting_carriage.payload" = {{ low = 0.0, high = 1000.0 }}
"bottom_frame.spring_stiffness" = {{ low = 4e8, high = 1.6e9, scale = "log" }}
"quantities.throughput.travel_a_max" = {{ low = {0.9 * a:.4f}, high = {1.1 * a:.4f} }}
"quantities.fatigue_life.a_max" = {{ low = {0.9 * a:.4f}, high = {1.1 * a:.4f} }}
[quantities]
throughput = {{ {QUICK_RACK if quick else 'rack = "design_study_rack.toml"'} }}
[quantities.fatigue_life]
distance = 25.0
v_max = 3.0
a_max = {a:.4f}
j_max = 2.0
shaper = "zvd"
heights = [0.0, 10.0]
cycles_per_hour = 60.0
hours_per_year = 6000.0
detail_category = 71e6
"""
    screening = sensitivity(parse_sensitivity(morris, HERE), **backend)
    write_netcdf(screening.dataset, out / "morris.nc")
    shown = [
        "throughput",
        "fatigue_damage_per_year[fatigue_height=1]",
        "fatigue_damage_per_year[fatigue_height=2]",
    ]
    titles = {
        shown[1]: "fatigue damage per year at the foot",
        shown[2]: "fatigue damage per year at 10 m",
    }
    save_figure(plot_morris(screening.dataset, shown, titles), out / "morris.png")
    ds = screening.dataset
    print(f"Morris screening ({screening.spec.evaluations} cranes), mu* per input range:")
    for o in shown[:2]:
        row = ds.mu_star.sel(output=o)
        print(
            f"  {o}: "
            + ", ".join(
                f"{p} {v:.3g}" for p, v in zip(ds.parameter.values, row.values, strict=True)
            )
        )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
