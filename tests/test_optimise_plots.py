"""Figures of the design studies: the Morris screening's labels and titles."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from stackercrane import ParameterError
from stackercrane.output.plotting.optimise import plot_morris


def _morris(mu_star: np.ndarray, sigma: np.ndarray) -> xr.Dataset:
    outputs = ["throughput", "damage"]
    params = ["a", "b", "c", "d"]
    dims = ("output", "parameter")
    return xr.Dataset(
        {
            "mu_star": (dims, mu_star),
            "mu_star_conf": (dims, 0.1 * mu_star),
            "mu": (dims, mu_star),
            "sigma": (dims, sigma),
        },
        coords={
            "output": outputs,
            "parameter": params,
            "output_units": ("output", ["1/h", "1/year"]),
        },
    )


def test_inputs_at_one_point_share_a_label_and_titles_are_given():
    mu = np.array([[1.0, 0.0, 0.0, 0.5], [2e-2, 1e-6, 0.0, 1e-2]])
    sd = np.array([[0.5, 0.0, 1e-3, 0.2], [1e-2, 0.0, 1e-7, 5e-3]])
    fig = plot_morris(_morris(mu, sd), titles={"damage": "damage per year at the foot"})
    first, second = fig.axes[:2]
    labels = [t.get_text() for t in first.texts]
    # b and c lie at the origin (within 4 % of the spans): one label; a and d alone
    assert sorted(labels) == ["a", "b\nc", "d"]
    assert sorted(t.get_text() for t in second.texts) == ["a", "b\nc", "d"]
    assert first.get_title() == "throughput"
    assert second.get_title() == "damage per year at the foot"


def test_points_apart_keep_their_own_labels():
    mu = np.array([[1.0, 0.0, 0.5, 0.25], [1.0, 0.75, 0.5, 0.25]])
    sd = np.array([[0.0, 1.0, 0.5, 0.25], [1.0, 0.0, 0.5, 0.75]])
    fig = plot_morris(_morris(mu, sd))
    for ax in fig.axes[:2]:
        assert sorted(t.get_text() for t in ax.texts) == ["a", "b", "c", "d"]


def test_unknown_output_is_refused():
    mu = np.ones((2, 4))
    with pytest.raises(ParameterError, match="outputs"):
        plot_morris(_morris(mu, mu), ["warp"])
