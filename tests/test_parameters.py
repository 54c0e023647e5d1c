"""Crane description: defaults from Table 1, TOML schema, refusal of bad input."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import pytest

from stackercrane import Crane, DampingSpec, MastSection, ParameterError

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "paper_crane.toml"


def test_defaults_are_table_1(paper_crane):
    c = paper_crane
    assert c.lifting_carriage.payload == 1200.0
    assert c.lifting_carriage.mass == 410.0
    assert c.hoist_unit.mass == 470.0
    assert c.top_guide_frame.mass == 70.0
    assert c.bottom_frame.mass == 2418.0
    assert c.lifting_carriage.position_range == (1.0, 44.0)
    assert [s.length for s in c.sections] == [3.5, 11.5, 30.0]
    assert [s.area for s in c.sections] == [0.02058, 0.02058, 0.01518]
    assert [s.second_moment for s in c.sections] == [0.00177, 0.00177, 0.00106]
    # documented defaults that the paper does not give
    assert c.material.youngs_modulus == 2.1e11
    assert c.material.density == 7850.0
    assert c.bottom_frame.spring_stiffness == 1.0e9
    assert c.hoist_unit.height == 3.5
    assert c.height == 45.0


def test_total_mass_is_sum_of_components(paper_crane):
    mast = 7850.0 * (0.02058 * 15.0 + 0.01518 * 30.0)
    assert math.isclose(paper_crane.mast_mass, mast, rel_tol=1e-14)
    expected = mast + 1200 + 410 + 470 + 70 + 2418
    assert math.isclose(paper_crane.total_mass, expected, rel_tol=1e-14)


def test_example_file_equals_defaults():
    assert Crane.from_toml(EXAMPLE) == Crane()


def test_toml_round_trip(tmp_path, paper_crane):
    crane = paper_crane.with_elements([2, 5, 9]).with_load_position(12.5)
    path = tmp_path / "c.toml"
    crane.write_toml(path)
    assert Crane.from_toml(path) == crane
    assert tomllib.loads(path.read_text())["lifting_carriage"]["position"] == 12.5


def test_damping_coefficients_in_toml(tmp_path):
    text = EXAMPLE.read_text().replace("pairs = [[0.5, 0.02], [2.5, 0.02]]", "a = 0.1\nb = 0.002")
    path = tmp_path / "c.toml"
    path.write_text(text)
    crane = Crane.from_toml(path)
    assert crane.damping.pairs is None
    assert (crane.damping.a, crane.damping.b) == (0.1, 0.002)


def _data() -> dict:
    return tomllib.loads(EXAMPLE.read_text())


@pytest.mark.parametrize(
    ("mutate", "key"),
    [
        (lambda d: d["mast"]["sections"][0].__setitem__("length", 0.0), "mast.sections[0].length"),
        (lambda d: d["mast"]["sections"][1].__setitem__("area", -1.0), "mast.sections[1].area"),
        (
            lambda d: d["mast"]["sections"][2].__setitem__("second_moment", 0),
            "mast.sections[2].second_moment",
        ),
        (lambda d: d["mast"]["sections"][0].__setitem__("elements", 0), "elements"),
        (lambda d: d["mast"]["sections"][0].__setitem__("elements", 2.5), "elements"),
        (lambda d: d["mast"]["sections"][0].__setitem__("elements", 4.0), "elements"),
        (lambda d: d["material"].__setitem__("youngs_modulus", -2e11), "youngs_modulus"),
        (lambda d: d["material"].__setitem__("density", 0.0), "density"),
        (lambda d: d["material"].__setitem__("density", math.nan), "density"),
        (lambda d: d["bottom_frame"].__setitem__("mass", math.inf), "bottom_frame.mass"),
        (lambda d: d["bottom_frame"].__setitem__("spring_stiffness", 0.0), "spring_stiffness"),
        (lambda d: d["hoist_unit"].__setitem__("mass", -1.0), "hoist_unit.mass"),
        (lambda d: d["hoist_unit"].__setitem__("height", 46.0), "hoist_unit.height"),
        (lambda d: d["top_guide_frame"].__setitem__("mass", 0.0), "top_guide_frame.mass"),
        (lambda d: d["lifting_carriage"].__setitem__("mass", 0.0), "lifting_carriage.mass"),
        (lambda d: d["lifting_carriage"].__setitem__("payload", -5.0), "payload"),
        (lambda d: d["lifting_carriage"].__setitem__("position", 44.5), "position"),
        (lambda d: d["lifting_carriage"].__setitem__("position", 0.5), "position"),
        (lambda d: d["lifting_carriage"].__setitem__("position_range", [1.0, 50.0]), "range"),
        (lambda d: d["lifting_carriage"].__setitem__("position_range", [30.0, 10.0]), "range"),
        (lambda d: d["lifting_carriage"].__setitem__("paylod", 5.0), "lifting_carriage.paylod"),
        (lambda d: d.__setitem__("matrial", {}), "matrial"),
        (lambda d: d["mast"]["sections"][0].__setitem__("lenght", 1.0), "lenght"),
        (lambda d: d["material"].__setitem__("density", "7850"), "density"),
        (lambda d: d["material"].__setitem__("density", True), "density"),
        (lambda d: d["damping"].__setitem__("pairs", [[0.5, 0.02]]), "pairs"),
        (lambda d: d["damping"].__setitem__("pairs", [[0.5, 0.02], [0.5, 0.03]]), "pairs"),
        (lambda d: d["damping"].__setitem__("pairs", [[-0.5, 0.02], [2, 0.03]]), "pairs[0]"),
        (lambda d: d["damping"].__setitem__("a", 0.1), "damping"),
        (lambda d: d["damping"].__setitem__("rigid_body", "no"), "rigid_body"),
        (lambda d: d["mast"].__setitem__("sections", []), "mast.sections"),
    ],
)
def test_bad_input_names_the_key(mutate, key):
    data = _data()
    mutate(data)
    with pytest.raises(ParameterError) as info:
        Crane.from_dict(data)
    assert key in str(info.value)


def test_payload_zero_is_admissible():
    data = _data()
    data["lifting_carriage"]["payload"] = 0
    assert Crane.from_dict(data).lifting_carriage.payload == 0.0


def test_invalid_toml_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[material\nyoungs_modulus = 1")
    with pytest.raises(ParameterError, match="not valid TOML"):
        Crane.from_toml(path)


def test_load_position_outside_mast_or_range(paper_crane):
    with pytest.raises(ParameterError, match=r"lifting_carriage\.position"):
        paper_crane.model(load_position=0.2)
    with pytest.raises(ParameterError, match=r"lifting_carriage\.position"):
        paper_crane.model(load_position=math.nan)


def test_element_override_validation(paper_crane):
    with pytest.raises(ParameterError, match="elements"):
        paper_crane.with_elements([1, 2])
    with pytest.raises(ParameterError, match=r"elements\[1\]"):
        paper_crane.with_elements([1, 0, 3])


def test_python_constructors_validate():
    with pytest.raises(ParameterError, match="second_moment"):
        MastSection(length=1.0, area=0.01, second_moment=-1.0)
    with pytest.raises(ParameterError, match="pairs"):
        DampingSpec(pairs=((1.0, 0.02),))
    spec = DampingSpec.from_coefficients(0.1, 0.01)
    assert (spec.a, spec.b, spec.pairs) == (0.1, 0.01, None)
