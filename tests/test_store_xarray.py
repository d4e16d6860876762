"""trials.zarr in xarray: opened without a warning, labelled, selected by seconds."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
import xarray as xr

from ipms_mj import cli, load_trials, open_store, store
from ipms_mj.analysis.signals import window_slice
from ipms_mj.config import presets
from ipms_mj.runner import Plant
from ipms_mj.store import cf

# 0.5 s trials at 200 Hz: the analysis windows must lie within them.
ARGS = ["--set", "trial.duration_s=0.5", "trial.control_rate_hz=200",
        "analysis.steady_s=[0.3,0.5]", "analysis.transient_s=[0.1,0.3]", "analysis.filter_hz=0"]
STEADY_S = (0.3, 0.5)


def batch(out, *argv) -> int:
    return cli.main(["batch", "--out", str(out), "--trials", "5", "--chunk", "2", *argv, *ARGS])


def open_quietly(out) -> xr.Dataset:
    """``xr.open_zarr`` as docs/scaling.md shows it, every warning an error."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return xr.open_zarr(out / "trials.zarr")


def test_xarray_opens_a_labelled_store_and_selects_the_steady_window_by_seconds(tmp_path):
    assert batch(tmp_path) == 0
    ds = open_quietly(tmp_path)
    trials = load_trials(tmp_path)
    assert ds["force"].dims == ("trial", "time", "finger")
    assert list(ds["finger"].values) == list(trials.agent_names)
    np.testing.assert_array_equal(ds["trial"].values, trials.trial_index)
    assert ds["time"].attrs["units"] == "s"
    # time is k / rate, t is k * dt: the same sample times to within rounding of the product.
    np.testing.assert_allclose(ds["time"].values, trials.t, rtol=0, atol=1e-14)
    steady = window_slice(trials.t, STEADY_S, name="steady")
    np.testing.assert_array_equal(ds["force"].sel(time=slice(*STEADY_S)).values,
                                  trials.force[:, steady])
    one = ds["force"].sel(time=0.3, finger=trials.agent_names[2]).values
    np.testing.assert_array_equal(one, trials.force[:, steady.start, 2])
    # The signal task keeps its name and is data, not a coordinate on its own axis.
    assert "task" in ds.data_vars and ds["task"].dims == ("trial", "time", "task_variable")
    assert set(ds.coords) == {"time", "finger", "trial"}
    for name, var in ds.variables.items():
        assert var.attrs.get("long_name"), name
        assert var.dtype.kind in "OUT" or var.attrs.get("units"), name  # strings have none
    assert ds["force"].attrs["units"] == "N" and ds["u"].attrs["units"] == "N/s^2"


def test_a_resumed_store_opens_without_a_warning_and_complete(tmp_path):
    assert batch(tmp_path) == 0
    # Back to the state of a killed run: its last chunk unmarked, its metadata not consolidated.
    st = open_store(tmp_path)
    st.group["done"][st.nchunk - 1] = False
    meta = tmp_path / "trials.zarr" / "zarr.json"
    group_meta = json.loads(meta.read_text())
    assert group_meta.pop("consolidated_metadata")  # written when the run completed
    meta.write_text(json.dumps(group_meta))
    with pytest.warns(RuntimeWarning, match="consolidated metadata"):
        xr.open_zarr(tmp_path / "trials.zarr")
    assert batch(tmp_path, "--resume") == 0
    ds = open_quietly(tmp_path)
    assert bool(ds["done"].all())
    np.testing.assert_array_equal(ds["force"].values, load_trials(tmp_path).force)


@pytest.mark.parametrize(("preset", "plant"), [("paper", Plant.IDEAL), ("paper", Plant.APPARATUS),
                                               ("moving-level", Plant.APPARATUS)])
def test_every_signal_a_plant_returns_has_units_and_a_long_name(preset, plant):
    cfg = presets.preset(preset)
    specs = store.plant_signals(cfg, plant)  # a 2-sample probe: what the store will hold
    assert plant is Plant.IDEAL or {"qpos", "beam_angle"} <= set(specs)
    assert preset != "moving-level" or "moment_target" in specs
    for name in specs:
        assert {"units", "long_name"} <= set(cf.attrs(name, cfg)), name
