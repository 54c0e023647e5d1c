"""Running studies: values equal cranes built one by one, backends and chunking agree bit
for bit, NetCDF round trip, resume after an interruption, Monte Carlo statistics."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy import stats
from scipy.stats import qmc

from stackercrane import Crane, ParameterError
from stackercrane.studies.sweep import open_study, parse_spec, parts_folder, run_study

from reference.beam_fe import beam_static_deflection
from reference.crane_inputs import reference_sections

# a coarse crane (N_d = 16) keeps every test fast
COARSE = Crane().with_elements([2, 4, 8])
GRID = """
[crane]
[[crane.mast.sections]]
length = 3.5
area = 0.02058
second_moment = 0.00177
elements = 2
[[crane.mast.sections]]
length = 11.5
area = 0.02058
second_moment = 0.00177
elements = 4
[[crane.mast.sections]]
length = 30.0
area = 0.01518
second_moment = 0.00106
elements = 8

[study]
chunk_size = 4

[parameters]
"lifting_carriage.position" = "4:44:3"
"mast.sections.3.second_moment" = { factor = [0.8, 1.25] }
"bottom_frame.spring_stiffness" = [1.0e8, 1.0e9, -1.0]

[quantities]
modes = { count = 3 }
held_modes = { count = 2 }
tip_deflection = true
"""


@pytest.fixture(scope="module")
def grid_spec():
    return parse_spec(GRID)


@pytest.fixture(scope="module")
def grid(grid_spec):
    return run_study(grid_spec)


def test_values_equal_cranes_built_one_by_one(grid):
    assert grid.frequency_hz.dims == (
        "carriage_position",
        "section_3_second_moment",
        "frame_spring_stiffness",
        "mode",
    )
    assert grid.frequency_hz.attrs["units"] == "Hz"
    for h in (4.0, 24.0, 44.0):
        for factor in (0.8, 1.25):
            for sb in (1.0e8, 1.0e9):
                top = replace(COARSE.sections[2], second_moment=factor * 0.00106)
                crane = replace(
                    COARSE.with_load_position(h),
                    sections=(*COARSE.sections[:2], top),
                    bottom_frame=replace(COARSE.bottom_frame, spring_stiffness=sb),
                )
                model = crane.model()
                modes = model.modes()
                held = model.modes(base="held")
                point = grid.sel(
                    {
                        "carriage_position": h,
                        "section_3_second_moment": factor * 0.00106,
                        "frame_spring_stiffness": sb,
                    }
                )
                assert bool(point.valid) and str(point.error.values) == ""
                # bit for bit
                np.testing.assert_array_equal(point.frequency_hz, modes.frequencies_hz[1:4])
                np.testing.assert_array_equal(point.damping_ratio, modes.damping_ratios[1:4])
                np.testing.assert_array_equal(point.held_frequency_hz, held.frequencies_hz[:2])
                tip = model.inclination_operator([45.0])[0] @ model.static_deflection(
                    model.node_masses
                )
                assert float(point.tip_deflection_per_acceleration) == tip


def test_invalid_cranes_are_recorded_not_dropped(grid):
    bad = grid.sel({"frame_spring_stiffness": -1.0})
    assert not bad.valid.any()
    assert np.isnan(bad.frequency_hz).all() and np.isnan(bad.tip_deflection_per_acceleration).all()
    assert all("spring_stiffness" in e for e in bad.error.values.ravel())
    assert grid.valid.sum() == 12


def test_tip_deflection_matches_a_beam_reference(grid):
    """The inertia load m_i * 1 m/s^2 on a continuum beam (independent FE reference)."""
    point = grid.isel({"carriage_position": 1, "section_3_second_moment": 0})
    point = point.sel({"frame_spring_stiffness": 1.0e9})
    crane = COARSE.with_load_position(24.0)
    top = replace(crane.sections[2], second_moment=0.8 * 0.00106)
    crane = replace(crane, sections=(*crane.sections[:2], top))
    model = crane.with_elements([8, 24, 60]).model()  # fine lumping for the reference loads
    sections = reference_sections(crane)
    ref = sum(
        m * beam_static_deflection(sections, 2.1e11, 1.0e9, z, 1.0, [45.0])[0]
        for z, m in zip(model.node_heights[1:], model.node_masses[1:], strict=True)
    )
    assert float(point.tip_deflection_per_acceleration) == pytest.approx(ref, rel=0.02)


def test_netcdf_round_trip_is_identical(grid, tmp_path):
    path = tmp_path / "grid.nc"
    from stackercrane.studies.sweep import write_study

    write_study(grid, path)
    back = open_study(path)
    assert back.identical(grid)
    assert back.attrs["spec"] == GRID and "[material]" in back.attrs["crane"]
    for name in grid.data_vars:
        assert back[name].dtype.kind == grid[name].dtype.kind
    assert back.valid.dtype == bool
    # NetCDF4 (HDF5), never NetCDF3
    assert path.read_bytes()[:8] == b"\x89HDF\r\n\x1a\n"


@pytest.fixture(scope="module")
def dask_client():
    """One real Dask LocalCluster of two single-threaded worker processes for this module
    (``backend="dask"`` starting its own cluster is tested in test_study_pool.py)."""
    pytest.importorskip("distributed")
    from stackercrane.studies.sweep.backends import start_local_cluster

    client = start_local_cluster(2)
    yield client
    client.close()
    client.cluster.close()


def test_backends_and_chunking_give_identical_datasets(grid_spec, grid, dask_client):
    """Serial, a process pool and a real Dask LocalCluster with two workers."""
    assert run_study(grid_spec, chunk_size=1).identical(grid)
    assert run_study(grid_spec, backend="processes", workers=2, chunk_size=5).identical(grid)
    assert run_study(grid_spec, client=dask_client, chunk_size=7).identical(grid)


def test_killing_a_worker_loses_no_result(grid_spec, grid, tmp_path, dask_client):
    import os
    import signal

    client = dask_client
    killed = []

    def kill_one(index: int) -> None:
        if not killed:
            pids = client.run(os.getpid)
            pid = next(iter(pids.values()))
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    # six chunks of three points: the killed worker's chunk and the rest go elsewhere
    ds = run_study(grid_spec, tmp_path / "k.zarr", client=client, chunk_size=3, on_chunk=kill_one)
    assert killed
    assert ds.identical(grid)
    assert open_study(tmp_path / "k.zarr").identical(grid)


def test_resume_computes_only_the_missing_chunks(grid_spec, grid, tmp_path):
    out = tmp_path / "study.nc"

    class StopError(Exception):
        pass

    def stop_after_two(index: int) -> None:
        computed.append(index)
        if len(computed) == 2:
            raise StopError

    computed: list[int] = []
    with pytest.raises(StopError):
        run_study(grid_spec, out, chunk_size=3, on_chunk=stop_after_two)
    assert not out.exists()
    import zarr

    done = zarr.open_group(str(parts_folder(out)), mode="r")["chunk_done"][:]
    chunks = replace(grid_spec, chunk_size=3).chunks  # blocks of at most 3 points
    assert done.sum() == 2 and done.size == chunks == 6
    with pytest.raises(ParameterError, match="resume"):
        run_study(grid_spec, out, chunk_size=3)  # refuses to overwrite the parts
    with pytest.raises(ParameterError, match="chunks of"):
        run_study(grid_spec, out, chunk_size=6, resume=True)
    first = list(computed)
    computed.clear()
    ds = run_study(grid_spec, out, chunk_size=3, resume=True, on_chunk=computed.append)
    assert len(computed) == chunks - 2
    assert not set(computed) & set(first)
    assert ds.identical(grid) and open_study(out).identical(grid)
    assert not parts_folder(out).exists()


def test_resume_refuses_parts_of_another_specification(grid_spec, tmp_path):
    out = tmp_path / "study.nc"

    def stop(index: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(grid_spec, out, on_chunk=stop)
    other = parse_spec(GRID.replace('"4:44:3"', '"4:44:4"'))
    with pytest.raises(ParameterError, match="another specification"):
        run_study(other, out, resume=True)


MC = """
[study]
samples = 16
seed = 11
sampling = "latin_hypercube"
chunk_size = 5

[parameters]
"bottom_frame.spring_stiffness" = { distribution = "lognormal", median = 2.0e8, sigma = 0.5 }
"lifting_carriage.payload" = { distribution = "normal", mean = 200.0, std = 400.0 }

[quantities]
modes = { count = 2 }
"""


def test_monte_carlo_statistics_match_a_direct_loop():
    spec = parse_spec(MC)
    crane = Crane().with_elements([2, 4, 8])
    spec = replace(spec, base=crane)
    ds = run_study(spec)
    assert ds.frequency_hz.dims == ("sample", "mode")
    again = run_study(spec, chunk_size=3)
    assert again.identical(ds)
    # independent draw of the same Latin hypercube, mapped with scipy.stats
    u = qmc.LatinHypercube(2, rng=np.random.default_rng(11)).random(16)
    sb = stats.lognorm(s=0.5, scale=2.0e8).ppf(u[:, 0])
    payload = stats.norm(200.0, 400.0).ppf(u[:, 1])
    np.testing.assert_allclose(ds["frame_spring_stiffness"], sb, rtol=1e-12)
    np.testing.assert_allclose(ds["carriage_payload"], payload, rtol=1e-12)
    f1 = []
    for s, p in zip(sb, payload, strict=True):
        try:
            c = replace(
                crane,
                bottom_frame=replace(crane.bottom_frame, spring_stiffness=s),
                lifting_carriage=replace(crane.lifting_carriage, payload=p),
            )
        except ParameterError:
            f1.append(np.nan)
            continue
        f1.append(c.model().modes(2).frequencies_hz[1])
    f1 = np.array(f1)
    # negative payloads are invalid cranes, recorded with their error
    np.testing.assert_array_equal(ds.valid.values, np.isfinite(f1))
    assert 0 < np.isnan(f1).sum() < 16
    assert all("payload" in e for e in ds.error.values[~ds.valid.values])
    got = ds.frequency_hz.sel(mode=1).values
    np.testing.assert_allclose(got, f1, rtol=1e-12, equal_nan=True)
    assert np.nanmean(got) == pytest.approx(np.nanmean(f1), rel=1e-12)
    assert np.nanstd(got) == pytest.approx(np.nanstd(f1), rel=1e-10)
