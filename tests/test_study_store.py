"""Study files: Zarr written by region, NetCDF4 through h5netcdf, CF-style names and
attributes, resume of a damaged store, and runs that fail leaving nothing behind."""

from __future__ import annotations

import sys

import numpy as np
import pytest
import xarray as xr

from stackercrane import ParameterError
from stackercrane.cli import main
from stackercrane.studies.sweep import backends as study_backends
from stackercrane.studies.sweep import open_study, parse_spec, parts_folder, run_study
from stackercrane.studies.sweep.spec import chunk_shape

SPEC = """
[crane.mast]
[[crane.mast.sections]]
length = 15.0
area = 0.02058
second_moment = 0.00177
elements = 3
[[crane.mast.sections]]
length = 30.0
area = 0.01518
second_moment = 0.00106
elements = 5

[parameters]
"lifting_carriage.position" = "5:40:3"
"bottom_frame.spring_stiffness" = { range = "1e8:1e10:2", scale = "log" }

[quantities]
modes = { count = 2 }
tip_deflection = true
move = { distance = 5.0, v_max = 2.0, a_max = 0.5, j_max = 1.0, heights = [45.0] }
"""


@pytest.fixture(scope="module")
def spec():
    return parse_spec(SPEC)


@pytest.fixture(scope="module")
def memory(spec):
    return run_study(spec)


def test_cf_names_units_and_conventions(memory):
    ds = memory
    assert bool(ds.valid.all())
    assert ds.attrs["Conventions"] == "CF-1.10"
    assert ds.frequency_hz.dims == ("carriage_position", "frame_spring_stiffness", "mode")
    pos = ds.carriage_position
    assert pos.attrs["toml_path"] == "lifting_carriage.position"
    assert pos.attrs["standard_name"] == "height" and pos.attrs["units"] == "m"
    assert ds.frame_spring_stiffness.attrs["scale"] == "log"
    for name, var in ds.variables.items():
        assert str(name).isidentifier()
        assert "long_name" in var.attrs, name
        if var.dtype.kind in "fiub":
            assert "units" in var.attrs, name
    assert ds.valid.dtype == bool
    # where the sway is measured is a coordinate, not a result
    assert "move_height_m" in ds.coords and "move_height_m" not in ds.data_vars


def test_zarr_output_opens_with_xarray_lazily_and_equals_memory(spec, memory, tmp_path):
    out = tmp_path / "s.zarr"
    ds = run_study(spec, out, chunk_size=5)
    assert ds.chunks  # Dask-backed, opened lazily
    opened = xr.open_zarr(out)
    assert opened.identical(memory)
    assert "chunk_done" not in opened and not parts_folder(out).exists()
    # one Zarr chunk per chunk of work
    assert opened.frequency_hz.encoding["chunks"][:2] == chunk_shape(spec.shape, 5)
    assert open_study(out, chunks={}).frequency_hz.chunks is not None
    # an existing store is replaced whole
    again = run_study(spec, out)
    assert again.identical(memory)


def test_netcdf_output_is_hdf5_and_equal(spec, memory, tmp_path):
    out = tmp_path / "s.nc"
    run_study(spec, out, backend="serial", chunk_size=4)
    assert out.read_bytes()[:4] == b"\x89HDF"
    assert open_study(out).identical(memory)
    assert xr.open_dataset(out, engine="h5netcdf").valid.dtype == bool
    assert not parts_folder(out).exists()


def _interrupted(spec, out, after: int) -> None:
    def stop(index: int) -> None:
        if index >= 0 and stop.count >= after:
            raise KeyboardInterrupt
        stop.count += 1

    stop.count = 0
    with pytest.raises(KeyboardInterrupt):
        run_study(spec, out, chunk_size=2, on_chunk=stop)


def test_damaged_chunk_is_reported_and_computed_again(spec, memory, tmp_path):
    out = tmp_path / "d.zarr"
    _interrupted(spec, out, 1)  # 2 of the 3 chunks finished
    store = parts_folder(out)
    chunk_files = [p for p in (store / "frequency_hz" / "c").rglob("*") if p.is_file()]
    assert chunk_files
    for p in chunk_files:
        p.write_bytes(b"\x00garbage")
    notes: list[str] = []
    ds = run_study(spec, out, resume=True, on_note=notes.append)
    assert any("cannot be read" in n for n in notes)
    assert ds.identical(memory)


@pytest.mark.parametrize("damage", ["metadata", "npz"])
def test_damaged_or_old_store_is_computed_anew(spec, memory, tmp_path, damage):
    out = tmp_path / "m.zarr"
    store = parts_folder(out)
    if damage == "metadata":
        _interrupted(spec, out, 1)
        (store / "zarr.json").write_text("{ not json")
    else:  # the .npz parts of an earlier version
        store.mkdir()
        (store / "manifest.json").write_text("{ broken")
        (store / "chunk_000000.npz").write_bytes(b"PK\x03\x04 broken")
    notes: list[str] = []
    ds = run_study(spec, out, resume=True, on_note=notes.append)
    assert len(notes) == 1 and "computing every chunk again" in notes[0]
    assert ds.identical(memory)


def test_a_run_that_fails_before_a_chunk_leaves_nothing(spec, tmp_path, monkeypatch):
    out = tmp_path / "f.nc"
    with pytest.raises(ParameterError, match="scheduler"):
        run_study(spec, out, scheduler="")
    monkeypatch.setattr(study_backends, "CONNECT_TIMEOUT_S", 0.5)  # nothing listens on port 9
    with pytest.raises(ParameterError, match="cannot reach"):
        run_study(spec, out, scheduler="tcp://127.0.0.1:9")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ParameterError, match=r"\.nc"):
        run_study(spec, tmp_path / "f.txt")
    assert list(tmp_path.iterdir()) == []


def test_missing_engine_is_refused_before_any_work(tmp_path, capsys, monkeypatch):
    """Only the declared engine: without h5py, one line and exit 2, nothing written."""
    (tmp_path / "s.toml").write_text(SPEC)
    monkeypatch.setitem(sys.modules, "h5py", None)  # import h5py raises ImportError
    code = main(["sweep", str(tmp_path / "s.toml"), "--out", str(tmp_path / "x.nc")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "h5py" in err and "NetCDF4" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


def test_modes_beyond_the_model_are_refused_not_nan():
    text = SPEC.replace("modes = { count = 2 }", "modes = { count = 1000 }")
    with pytest.raises(ParameterError, match="at most 9") as err:
        parse_spec(text)
    assert err.value.parameter == "quantities.modes.count"
    ok = parse_spec(text.replace("count = 1000", "count = 9"))
    ds = run_study(ok)
    assert bool(ds.valid.all()) and np.isfinite(ds.frequency_hz).all()


@pytest.mark.parametrize(
    "value",
    ['"2.5:6.5:3"', '{ range = "2:8:3", scale = "log" }', "[2.5, 4]", "[1e300]", '"1:1e300:2"'],
)
def test_integer_parameters_refuse_non_integer_values(value):
    with pytest.raises(ParameterError) as err:
        parse_spec(f'[parameters]\n"mast.sections.1.elements" = {value}\n')
    assert "mast.sections.1.elements" in err.value.parameter
    assert len(str(err.value)) < 300


def test_integer_parameters_given_as_float_integers_run():
    ds = run_study(parse_spec('[parameters]\n"mast.sections.1.elements" = "2:4:2"\n'))
    assert ds.section_1_elements.dtype == np.int32 and bool(ds.valid.all())
