"""The compiled control callback: struct offsets, and simulations that are not its own."""

from __future__ import annotations

import ctypes

import mujoco
import numpy as np
import pytest
from conftest import make_config

from ipms_mj._native import callback, mjlayout
from ipms_mj._native.mjlib import library
from ipms_mj.plants import mjcf

_FOREIGN = """
<mujoco>
  <size nuserdata="{nuser}"/>
  <worldbody>
    <body><joint name="slide" type="slide" axis="0 0 1"/><geom size=".1" mass="1"/></body>
  </worldbody>
  <actuator><motor joint="slide"/></actuator>
  <sensor><jointpos joint="slide"/></sensor>
</mujoco>
"""


def test_offsets_read_the_fields_of_a_live_model():
    model = mjcf.build_model(make_config().apparatus)
    mjlayout.check(model)  # raises if any offset is wrong
    data = mujoco.MjData(model)
    address = data._address + mjlayout.data_offsets()["ctrl"]
    assert ctypes.c_void_p.from_address(address).value == data.ctrl.ctypes.data


def test_a_wrong_offset_is_refused(monkeypatch):
    model = mjcf.build_model(make_config().apparatus)
    offsets = dict(mjlayout.data_offsets())
    offsets["sensordata"] += 8
    monkeypatch.setattr(mjlayout, "data_offsets", lambda: offsets)
    with pytest.raises(mjlayout.LayoutError, match="sensordata"):
        mjlayout.check(model)


def test_check_needs_the_arrays_the_callback_reads():
    with pytest.raises(ValueError, match="userdata"):
        mjlayout.check(mujoco.MjModel.from_xml_string(_FOREIGN.format(nuser=0)))


@pytest.mark.parametrize("nuser", [0, 3])
def test_other_simulations_are_left_alone(nuser):
    # A model without userdata, and one whose userdata does not hold the tag,
    # step exactly as without the callback.
    model = mujoco.MjModel.from_xml_string(_FOREIGN.format(nuser=nuser))
    runs = []
    for install in (False, True):
        data = mujoco.MjData(model)
        data.ctrl[0] = 3.0
        if nuser:
            data.userdata[:] = [1.0, 2.0, 3.0]
        previous = mujoco.get_mjcb_control()
        if install:
            mujoco.set_mjcb_control(callback.control_function())
        try:
            mujoco.mj_step(model, data, nstep=50)
        finally:
            mujoco.set_mjcb_control(previous)
        runs.append((data.qpos.copy(), data.ctrl.copy(), data.userdata.copy()))
    for before, after in zip(*runs, strict=True):
        np.testing.assert_array_equal(before, after)


def test_installed_restores_the_previous_callback():
    previous = mujoco.get_mjcb_control()
    with callback.installed():
        assert mujoco.get_mjcb_control() is callback.control_function()
    assert mujoco.get_mjcb_control() is previous


def test_timers_are_off_inside_and_restored_after():
    model = mujoco.MjModel.from_xml_string(_FOREIGN.format(nuser=0))
    data = mujoco.MjData(model)  # the bindings' first MjData installs their timer
    step_timer = data.timer[mujoco.mjtTimer.mjTIMER_STEP]
    timer = ctypes.c_void_p.in_dll(library(), "mjcb_time")
    before = timer.value
    assert before is not None
    with callback.installed():
        assert timer.value is None
        mujoco.mj_step(model, data, nstep=5)
        assert step_timer.duration == 0.0  # MuJoCo counted the steps but read no clock
    assert timer.value == before
    mujoco.mj_step(model, data, nstep=5)
    assert step_timer.duration > 0.0
