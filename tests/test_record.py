"""Rerun recordings: read back what `record_trials` and `record_plants` wrote, compare it."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import uuid
from pathlib import Path

import mujoco
import numpy as np
import psutil
import pytest
import rerun.chunk as rc
from numpy.testing import assert_allclose, assert_array_equal
from PIL import Image
from scipy.spatial.transform import Rotation

import ipms_mj.record.series
import ipms_mj.record.viewer
from ipms_mj.record import PlantPart, TrialPaths, check_writable, record_plants, record_trials
from ipms_mj.record.paths import COMMAND_KINDS, SYNERGY_KINDS, TEAM_KINDS
from ipms_mj.trials import AGENT_SIGNALS, Trials

NAMES = ("a_index", "a_middle", "b_index", "b_middle")
DT_S = 0.002
NSTEP = 400
SCREENSHOT = Path(__file__).resolve().parents[1] / "scripts" / "screenshot.py"

# A hinge beam with two pads, each pad carrying the force-sensor sites of two fingers (the
# recorder finds a finger's pad through its `<name>_force` sensor, as in models/seesaw.xml),
# and one finger on a slide joint: nq = 2.
TINY_MJCF = """
<mujoco model="tiny_seesaw">
  <compiler angle="radian"/>
  <worldbody>
    <geom name="stand" type="box" size="0.02 0.03 0.045" pos="0 0 0.045" rgba="0.5 0.5 0.5 1"/>
    <body name="beam" pos="0 0 0.1">
      <joint name="beam_hinge" type="hinge" axis="0 1 0"/>
      <geom name="beam" type="box" size="0.3 0.03 0.01" rgba="0.75 0.75 0.78 1"/>
      <body name="pad_a" pos="-0.25 0 0.01">
        <geom name="pad_a" type="box" size="0.02 0.025 0.005" pos="0 0 0.005" rgba="0.9 0.5 0.1 1"/>
        <site name="a_index_sensor" pos="0 0.011 0.01"/>
        <site name="a_middle_sensor" pos="0 -0.011 0.01" zaxis="0.1 0 1"/>
      </body>
      <body name="pad_b" pos="0.25 0 0.01">
        <geom name="pad_b" type="box" size="0.02 0.025 0.005" pos="0 0 0.005" rgba="0.9 0.5 0.1 1"/>
        <site name="b_index_sensor" pos="0 -0.011 0.01"/>
        <site name="b_middle_sensor" pos="0 0.011 0.01"/>
      </body>
    </body>
    <body name="a_finger" pos="-0.25 0 0.13">
      <joint name="a_slide" type="slide" axis="0 0 -1"/>
      <geom name="a_finger" type="capsule" size="0.008 0.025" rgba="0.9 0.75 0.65 1"/>
    </body>
  </worldbody>
  <sensor>
    <force name="a_index_force" site="a_index_sensor"/>
    <force name="a_middle_force" site="a_middle_sensor"/>
    <force name="b_index_force" site="b_index_sensor"/>
    <force name="b_middle_force" site="b_middle_sensor"/>
  </sensor>
</mujoco>
"""


def make_trials(ntrial: int = 3, *, seed: int = 0, beam: bool = True) -> Trials:
    """A small batch with every signal distinct, so a swapped series cannot pass."""
    rng = np.random.default_rng(seed)
    t = np.arange(NSTEP) * DT_S
    shape = (ntrial, NSTEP, len(NAMES))
    signals = {name: rng.normal(size=shape) for name in AGENT_SIGNALS}
    signals["force"] = 5.0 * (1 - np.exp(-t / 0.1))[None, :, None] + 0.3 * rng.normal(size=shape)
    signals["measured"] = signals["force"] + 1.5 * rng.normal(size=shape)
    extra = {"beam_angle": 0.05 * rng.normal(size=(ntrial, NSTEP))} if beam else {}
    return Trials(
        t=t, signals=signals, shares=rng.dirichlet(np.full(len(NAMES), 50.0), size=ntrial),
        desired=5.0 * (1 - np.exp(-t / 0.1)), desired_rate=50.0 * np.exp(-t / 0.1),
        target_force_n=5.0, agent_names=NAMES, trial_index=np.arange(10, 10 + ntrial),
        failed=np.zeros(ntrial, dtype=bool), extra=extra)


def tiny_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(TINY_MJCF)


def tiny_qpos(model: mujoco.MjModel, trials: Trials) -> np.ndarray:
    qpos = np.zeros((trials.ntrial, trials.nstep, model.nq))
    qpos[..., 0] = trials.extra["beam_angle"]
    qpos[..., 1] = 0.01 * np.sin(2 * np.pi * trials.t)[None]
    return qpos


def ns(t_s: np.ndarray) -> np.ndarray:
    return np.rint(np.asarray(t_s) * 1e9).astype(np.int64)


@dataclasses.dataclass
class Entity:
    """One entity read back: its static components and its temporal rows on sim_time."""

    static: dict[str, list]
    times_ns: np.ndarray
    temporal: dict[str, list]


def read_back(path: Path) -> dict[str, Entity]:
    """Every entity of the file's recording; temporal rows in viewer order (time, then row id).

    Rows logged twice at the same time keep only the later one, as the viewer shows it.
    """
    rows: dict[str, list] = {}
    static: dict[str, dict[str, list]] = {}
    for chunk in rc.RrdReader(path).store().stream():
        batch = chunk.to_record_batch()
        entity = batch.schema.metadata[b"rerun:entity_path"].decode().lstrip("/")
        data = [n for n in batch.schema.names if n not in ("rerun.controls.RowId", "sim_time")]
        if "sim_time" not in batch.schema.names:
            static.setdefault(entity, {}).update({n: batch.column(n).to_pylist()[-1] for n in data})
            continue
        times = batch.column("sim_time").cast("int64").to_pylist()
        ids = batch.column("rerun.controls.RowId").to_pylist()
        columns = {n: batch.column(n).to_pylist() for n in data}
        for k, (time_ns, row_id) in enumerate(zip(times, ids)):
            values = {n: v[k] for n, v in columns.items()}
            rows.setdefault(entity, []).append((time_ns, row_id, values))
    out = {}
    for entity in set(rows) | set(static):
        latest = {}
        for time_ns, _, values in sorted(rows.get(entity, []), key=lambda r: (r[0], r[1])):
            latest[time_ns] = values
        names = sorted({n for values in latest.values() for n in values})
        out[entity] = Entity(
            static=static.get(entity, {}),
            times_ns=np.array(sorted(latest), dtype=np.int64),
            temporal={n: [latest[k][n] for k in sorted(latest)] for n in names})
    return out


def scalars(entity: Entity) -> np.ndarray:
    return np.array([v[0] for v in entity.temporal["Scalars:scalars"]])


def vectors(entity: Entity, component: str) -> np.ndarray:
    return np.array([v[0] for v in entity.temporal[component]])


def apparatus_paths(paths: TrialPaths, model: mujoco.MjModel) -> list[str]:
    """Every documented path of a trial recorded with `model` and a beam angle."""
    expected = list(paths.series(beam_angle=True))
    expected += [paths.pad_force(name) for name in paths.agent_names]
    expected += [f"{paths.apparatus}/bodies/{model.body(b).name}" for b in range(model.nbody)]
    expected += [f"{paths.apparatus}/visual_geometries/{model.body(model.geom_bodyid[g]).name}"
                 f"/{model.geom(g).name}" for g in range(model.ngeom)]
    return expected


def assert_series_equal(entities: dict[str, Entity], paths: TrialPaths, trials: Trials,
                        row: int) -> None:
    """Every scalar series of `paths` holds exactly trial `row` of `trials`, on its time base."""
    for i, name in enumerate(NAMES):
        for kind, signal in (("true", "force"), ("measured", "measured"),
                             ("estimate", "estimate")):
            entity = entities[paths.finger_force(name, kind)]
            assert_array_equal(entity.times_ns, ns(trials.t))
            assert_array_equal(scalars(entity), trials.signals[signal][row, :, i])
        for kind in COMMAND_KINDS:
            assert_array_equal(scalars(entities[paths.command(name, kind)]),
                               trials.signals[kind][row, :, i])
        share = entities[paths.share(name)]
        assert_array_equal(share.times_ns, ns(trials.t[[0, -1]]))
        assert_array_equal(scalars(share), [trials.shares[row, i]] * 2)
    assert_array_equal(scalars(entities[paths.team("average")]), trials.force[row].mean(-1))
    assert_array_equal(scalars(entities[paths.team("desired")]), trials.desired)
    assert_array_equal(scalars(entities[paths.team("target")]), [trials.target_force_n] * 2)
    if "beam_angle" in trials.extra:
        assert_array_equal(scalars(entities[paths.beam_angle]), trials.beam_angle[row])
    for kind in TEAM_KINDS + SYNERGY_KINDS:
        assert entities[paths.team(kind) if kind in TEAM_KINDS else paths.synergy(kind)
                        ].static["SeriesLines:names"]


@dataclasses.dataclass
class Layout:
    """A saved blueprint read back: the root container, its containers and its views."""

    root: str
    containers: dict[str, dict]  # "container/<uuid>" -> kind, contents, name
    views: dict[str, dict]  # "view/<uuid>" -> class, name, origin


_CONTAINER_KINDS = {1: "tabs", 2: "horizontal", 3: "vertical", 4: "grid"}


def read_blueprint(path: Path) -> Layout:
    """The file's one blueprint; each field is the last row's value (a list per component)."""
    reader = rc.RrdReader(path)
    (blueprint,) = reader.blueprints()
    fields: dict[str, dict[str, list]] = {}
    for chunk in reader.store(store=blueprint).stream():
        batch = chunk.to_record_batch()
        entity = batch.schema.metadata[b"rerun:entity_path"].decode().lstrip("/")
        for name in batch.schema.names:
            if (batch.schema.field(name).metadata or {}).get(b"rerun:kind") == b"data":
                fields.setdefault(entity, {})[name.split(":")[-1]] = (
                    batch.column(name).to_pylist()[-1])
    containers = {e: {"kind": _CONTAINER_KINDS[f["container_kind"][0]],
                      "name": f.get("display_name", [None])[0], "contents": f.get("contents", [])}
                  for e, f in fields.items() if e.startswith("container/")}
    views = {e: {"class": f["class_identifier"][0], "name": f["display_name"][0],
                 "origin": f["space_origin"][0]}
             for e, f in fields.items() if e.startswith("view/") and "class_identifier" in f}
    root = f"container/{uuid.UUID(bytes=bytes(fields['viewport']['root_container'][0]))}"
    return Layout(root=root, containers=containers, views=views)


@pytest.fixture(scope="module")
def trials() -> Trials:
    return make_trials()


@pytest.fixture(scope="module")
def apparatus_file(tmp_path_factory, trials) -> Path:
    model = tiny_model()
    path = tmp_path_factory.mktemp("rrd") / "apparatus.rrd"
    record_trials(path, trials, trial_ids=(10, 12), model=model, qpos=tiny_qpos(model, trials),
                  prefix="apparatus/", recording_id="test-recording")
    return path


@pytest.fixture(scope="module")
def apparatus(apparatus_file) -> dict[str, Entity]:
    return read_back(apparatus_file)


@pytest.fixture(scope="module")
def ideal_trials() -> Trials:
    """An ideal-plant-like batch: no beam angle, trial indices from 0, other values."""
    return dataclasses.replace(make_trials(2, seed=1, beam=False), trial_index=np.array([0, 1]))


@pytest.fixture(scope="module")
def plants_file(tmp_path_factory, trials, ideal_trials) -> Path:
    """`compare`'s recording: the ideal plant's trial 0, the apparatus's trials 10 and 12."""
    model = tiny_model()
    path = tmp_path_factory.mktemp("rrd") / "plants.rrd"
    return record_plants(path, [
        PlantPart("ideal/", ideal_trials),
        PlantPart("apparatus/", trials, trial_ids=(10, 12), model=model,
                  qpos=tiny_qpos(model, trials)),
    ], recording_id="test-recording")


@pytest.fixture(scope="module")
def plants(plants_file) -> dict[str, Entity]:
    return read_back(plants_file)


@pytest.fixture(params=["apparatus_file", "plants_file"])
def any_file(request) -> Path:
    """Each recording the module writes: one plant, and two plants in one file."""
    return request.getfixturevalue(request.param)


def test_every_documented_path_is_present(apparatus, trials):
    model = tiny_model()
    for trial_id in (10, 12):
        missing = sorted(set(apparatus_paths(TrialPaths.of("apparatus/", trial_id, NAMES), model))
                         - set(apparatus))
        assert not missing
    assert not any(e.startswith("apparatus/trial_11") for e in apparatus)  # not recorded
    assert TrialPaths.of("apparatus/", 10, NAMES).root == "apparatus/trial_10"


def test_series_equal_the_trials_exactly(apparatus, trials):
    for row, trial_id in ((0, 10), (2, 12)):
        assert_series_equal(apparatus, TrialPaths.of("apparatus", trial_id, NAMES), trials, row)


def test_body_poses_are_the_kinematics_to_float32(apparatus, trials):
    model = tiny_model()
    data = mujoco.MjData(model)
    qpos = tiny_qpos(model, trials)
    frames = np.arange(0, NSTEP, 5)  # 500 Hz samples shown at 100 Hz
    paths = TrialPaths.of("apparatus/", 12, NAMES)
    for body in range(model.nbody):
        entity = apparatus[f"{paths.apparatus}/bodies/{model.body(body).name}"]
        assert_array_equal(entity.times_ns, ns(trials.t[frames]))
        translation = vectors(entity, "Transform3D:translation")
        quaternion_xyzw = vectors(entity, "Transform3D:quaternion")
        for k, frame in enumerate(frames):
            data.qpos[:] = qpos[2, frame]
            mujoco.mj_kinematics(model, data)
            # float32 storage: relative error <= 2^-24 per component.
            assert_allclose(translation[k], data.xpos[body], rtol=2**-23, atol=1e-9)
            # Independent oracle for the xyzw order: scipy's scalar-last quaternions.
            assert_allclose(Rotation.from_quat(quaternion_xyzw[k]).as_matrix(),
                            data.xmat[body].reshape(3, 3), atol=1e-6)


def test_force_arrows_point_into_the_pads_scaled_to_the_sensed_force(apparatus, trials):
    model = tiny_model()
    data = mujoco.MjData(model)
    qpos = tiny_qpos(model, trials)
    frames = np.arange(0, NSTEP, 5)
    scale_m_per_n = 0.2 * model.stat.extent / trials.target_force_n
    paths = TrialPaths.of("apparatus/", 10, NAMES)
    for i, name in enumerate(NAMES):
        entity = apparatus[paths.pad_force(name)]
        origins = vectors(entity, "Arrows3D:origins")
        arrows = vectors(entity, "Arrows3D:vectors")
        site = model.sensor_objid[model.sensor(f"{name}_force").id]
        for k, frame in enumerate(frames):
            data.qpos[:] = qpos[0, frame]
            mujoco.mj_kinematics(model, data)
            normal = data.site_xmat[site].reshape(3, 3)[:, 2]
            force_n = trials.measured[0, frame, i]
            assert_allclose(origins[k] + arrows[k], data.site_xpos[site], atol=1e-6)  # tip on pad
            assert_allclose(arrows[k], -force_n * scale_m_per_n * normal, rtol=1e-6, atol=1e-7)


def test_file_holds_one_recording_with_a_blueprint_and_only_sim_time(any_file):
    reader = rc.RrdReader(any_file)
    assert [(s.application_id, s.recording_id) for s in reader.recordings()] == [
        ("ipms_mj", "test-recording")]
    assert len(reader.blueprints()) == 1
    indexes = {field.name for chunk in reader.store().stream()
               for field in chunk.to_record_batch().schema
               if (field.metadata or {}).get(b"rerun:kind") == b"index"}
    assert indexes == {"sim_time"}  # no log_time, no log_tick


def test_bundled_rerun_verifies_the_file(any_file):
    result = subprocess.run(
        [sys.executable, "-m", "rerun_cli", "rrd", "verify", str(any_file)],
        check=False, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr


def test_ideal_plant_records_the_same_series_without_3d(tmp_path):
    trials = dataclasses.replace(make_trials(2, beam=False), trial_index=np.array([0, 1]))
    path = record_trials(tmp_path / "ideal.rrd", trials, prefix="ideal")  # trial_ids=(0,)
    entities = read_back(path)
    paths = TrialPaths.of("ideal", 0, NAMES)
    assert paths.root == "ideal/trial_0"
    assert not any(e.startswith("ideal/trial_1") for e in entities)
    assert set(paths.series(beam_angle=False)) <= set(entities)
    assert not any("/apparatus" in e for e in entities)
    assert_array_equal(scalars(entities[paths.finger_force("b_middle", "true")]),
                       trials.force[0, :, 3])


def test_two_plants_hold_every_documented_path_of_both_prefixes(plants):
    ideal = TrialPaths.of("ideal/", 0, NAMES)
    expected = set(ideal.series(beam_angle=False))
    for trial_id in (10, 12):
        expected |= set(apparatus_paths(TrialPaths.of("apparatus/", trial_id, NAMES),
                                        tiny_model()))
    assert not sorted(expected - set(plants))
    roots = ("ideal/trial_0/", "apparatus/trial_10/", "apparatus/trial_12/")
    assert all(e.startswith(roots) for e in plants if not e.startswith("__"))  # __properties
    assert not any(e.startswith(ideal.apparatus) for e in plants)  # the ideal plant has no 3D


def test_two_plants_series_equal_the_arrays(plants, trials, ideal_trials):
    assert_series_equal(plants, TrialPaths.of("ideal/", 0, NAMES), ideal_trials, 0)
    for row, trial_id in ((0, 10), (2, 12)):
        assert_series_equal(plants, TrialPaths.of("apparatus/", trial_id, NAMES), trials, row)


def test_each_plant_is_what_record_trials_writes_of_it(plants, apparatus, ideal_trials, tmp_path):
    # The apparatus fixture is record_trials of the same part; so, here, is the ideal file. Equal
    # entities mean each part's synergy reference, frames and arrows come from its own batch.
    ideal = read_back(record_trials(tmp_path / "ideal.rrd", ideal_trials, prefix="ideal/"))
    for single in (ideal, apparatus):
        for path, entity in single.items():
            if path.startswith("__"):  # recording properties
                continue
            assert plants[path].static == entity.static, path
            assert_array_equal(plants[path].times_ns, entity.times_ns)
            assert plants[path].temporal == entity.temporal, path


def test_blueprint_has_a_tab_per_plant_and_3d_beside_the_apparatus_plots(plants_file):
    layout = read_blueprint(plants_file)
    root = layout.containers[layout.root]
    assert root["kind"] == "tabs"
    ideal, apparatus = (layout.containers[c] for c in root["contents"])
    assert (ideal["kind"], ideal["name"]) == ("vertical", "ideal trial_0 signals")
    assert (apparatus["kind"], apparatus["name"]) == ("tabs", "apparatus")
    for trial_id, child in zip((10, 12), apparatus["contents"]):
        paths = TrialPaths.of("apparatus/", trial_id, NAMES)
        trial = layout.containers[child]
        assert (trial["kind"], trial["name"]) == ("horizontal", paths.title)
        view_3d, plots = trial["contents"]
        assert layout.views[view_3d]["class"] == "3D"
        assert layout.views[view_3d]["origin"] == paths.apparatus
        assert layout.containers[plots]["name"] == f"{paths.title} signals"
    origins_3d = [v["origin"] for v in layout.views.values() if v["class"] == "3D"]
    assert sorted(origins_3d) == ["apparatus/trial_10/apparatus", "apparatus/trial_12/apparatus"]
    origins = {v["origin"] for v in layout.views.values()}
    assert {"ideal/trial_0/team", "apparatus/trial_10/team", "apparatus/trial_12/team"} <= origins


@pytest.mark.parametrize("prefixes", [("ideal/", "ideal/"), ("ideal/", "/ideal/"), ("", "/")])
def test_duplicate_prefixes_fail_before_writing(tmp_path, trials, ideal_trials, prefixes):
    parts = [PlantPart(prefixes[0], ideal_trials), PlantPart(prefixes[1], trials, (10,))]
    with pytest.raises(ValueError, match="prefixes of the parts must differ"):
        record_plants(tmp_path / "r.rrd", parts)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kwargs, match", [
    ({"trial_ids": (3,)}, "trial_ids"),
    ({"qpos": np.zeros((3, NSTEP, 1))}, "qpos has shape"),
    ({"pad_force": np.zeros((1, 2, 3))}, "pad_force"),
    ({"pad_sites": {"a_index": "nowhere"}}, "nowhere"),
    ({"ucm": {"ucm": np.zeros((3, NSTEP))}}, "ucm"),
])
def test_a_bad_part_fails_before_writing_and_is_named(tmp_path, trials, ideal_trials, kwargs,
                                                      match):
    model = tiny_model()
    good = {"trial_ids": (10,), "model": model, "qpos": tiny_qpos(model, trials)}
    parts = [PlantPart("ideal/", ideal_trials), PlantPart("apparatus/", trials, **good | kwargs)]
    with pytest.raises(ValueError, match=f"^part 'apparatus/': .*{match}"):
        record_plants(tmp_path / "r.rrd", parts)
    assert list(tmp_path.iterdir()) == []


def test_plant_arguments_are_checked(tmp_path, ideal_trials):
    with pytest.raises(ValueError, match=r"PlantPart.prefix must be '' or end with '/'.*'ideal'"):
        PlantPart("ideal", ideal_trials)
    assert PlantPart("", ideal_trials).prefix == ""
    with pytest.raises(ValueError, match="at least one PlantPart"):
        record_plants(tmp_path / "r.rrd", [])
    with pytest.raises(ValueError, match="display_rate_hz"):
        record_plants(tmp_path / "r.rrd", [PlantPart("ideal/", ideal_trials)], display_rate_hz=-1)
    assert list(tmp_path.iterdir()) == []


def test_default_ucm_ort_are_the_projections_of_planted_deviations(tmp_path):
    # Deviations from the across-trial mean: a_k(t) along 1_N, b_k(t) along v, v orthogonal to 1_N
    # and of unit norm; both sum to zero over the trials, so the mean is the base.
    trials = make_trials(3, beam=False)
    t = trials.t
    a = np.array([1.0, -2.0, 1.0])[:, None] * np.sin(7 * t)[None]
    b = np.array([0.5, 0.5, -1.0])[:, None] * np.cos(3 * t)[None]
    v = np.array([1.0, -1.0, 1.0, -1.0]) / 2
    base = trials.desired[None, :, None]
    force = base + a[..., None] * np.ones(4) + b[..., None] * v
    planted = dataclasses.replace(trials, signals={**trials.signals, "force": force})
    entities = read_back(record_trials(tmp_path / "ucm.rrd", planted, trial_ids=(10, 11, 12)))
    for row, trial_id in enumerate((10, 11, 12)):
        paths = TrialPaths.of("", trial_id, NAMES)
        ort = scalars(entities[paths.synergy("ort")])
        assert_allclose(ort, np.sqrt(4) * a[row], atol=1e-12)
        assert_allclose(scalars(entities[paths.synergy("ucm")]), b[row] ** 2, atol=1e-12)


def test_one_trial_deviates_from_its_own_steady_state_mean(tmp_path):
    trials = make_trials(1, beam=False)
    window = (0.4, 0.8)
    entities = read_back(record_trials(tmp_path / "one.rrd", trials, trial_ids=(10,),
                                       steady_window_s=window))
    inside = (trials.t >= window[0]) & (trials.t <= window[1])
    deviation = trials.force[0] - trials.force[0, inside].mean(axis=0)
    paths = TrialPaths.of("", 10, NAMES)
    ort = scalars(entities[paths.synergy("ort")])
    assert_allclose(ort, deviation.sum(-1) / 2, atol=1e-12)
    assert_allclose(scalars(entities[paths.synergy("ucm")]),
                    np.square(deviation).sum(-1) - ort**2, atol=1e-12)


def test_given_ucm_series_are_logged_as_given(tmp_path):
    trials = make_trials(2, beam=False)
    rng = np.random.default_rng(5)
    ucm = {"ucm": rng.random((2, NSTEP)), "ort": rng.normal(size=(2, NSTEP))}
    entities = read_back(record_trials(tmp_path / "given.rrd", trials, trial_ids=(11,), ucm=ucm))
    paths = TrialPaths.of("", 11, NAMES)
    assert_array_equal(scalars(entities[paths.synergy("ucm")]), ucm["ucm"][1])
    assert_array_equal(scalars(entities[paths.synergy("ort")]), ucm["ort"][1])
    with pytest.raises(ValueError, match="ucm"):
        record_trials(tmp_path / "bad.rrd", trials, trial_ids=(10,), ucm={"ucm": ucm["ucm"]})
    with pytest.raises(ValueError, match=r"ucm\['ort'\] has shape"):
        record_trials(tmp_path / "bad.rrd", trials, trial_ids=(10,),
                      ucm={"ucm": ucm["ucm"], "ort": ucm["ort"][:1]})


@pytest.mark.parametrize("kwargs, match", [
    ({"trial_ids": (3,)}, "trial_ids"),
    ({"trial_ids": (10, 10)}, "distinct"),
    ({"model": "model"}, "qpos"),
    ({"model": "model", "qpos": np.zeros((3, NSTEP, 1))}, "qpos has shape"),
    ({"display_rate_hz": 0.0}, "display_rate_hz"),
    ({"pad_force": np.zeros((1, 2, 3))}, "pad_force"),
    ({"model": "model", "qpos": "qpos", "pad_sites": {"a_index": "nowhere"}}, "nowhere"),
])
def test_bad_arguments_fail_before_writing(tmp_path, trials, kwargs, match):
    model = tiny_model()
    stand_ins = {"model": model, "qpos": tiny_qpos(model, trials)}
    kwargs = {"trial_ids": (10,)} | {
        k: stand_ins[v] if isinstance(v, str) else v for k, v in kwargs.items()}
    with pytest.raises(ValueError, match=match):
        record_trials(tmp_path / "r.rrd", trials, **kwargs)
    assert list(tmp_path.iterdir()) == []


def test_unwritable_paths_fail_fast(tmp_path, trials):
    with pytest.raises(ValueError, match="does not exist") as err:
        check_writable(tmp_path / "missing" / "r.rrd")
    assert str(tmp_path / "missing" / "r.rrd") in str(err.value)
    with pytest.raises(ValueError, match="is a directory"):
        check_writable(tmp_path)
    (tmp_path / "file").write_text("")
    with pytest.raises(ValueError, match="is not a directory"):
        check_writable(tmp_path / "file" / "r.rrd")
    if sys.platform == "linux":  # /proc refuses new files, even to root
        with pytest.raises(ValueError, match="/proc/r.rrd"):
            check_writable("/proc/r.rrd")
    with pytest.raises(ValueError, match="does not exist"):
        record_trials(tmp_path / "missing" / "r.rrd", trials)
    assert check_writable(tmp_path / "r.rrd") == tmp_path / "r.rrd"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]  # the probe is gone


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_a_failure_while_recording_leaves_no_file(tmp_path, trials, monkeypatch, error):
    sends = []
    real_send = ipms_mj.record.series._send

    def failing_send(*args):
        sends.append(args[1])
        if len(sends) == 7:
            raise error("interrupted")
        real_send(*args)

    monkeypatch.setattr(ipms_mj.record.series, "_send", failing_send)
    with pytest.raises(error):
        record_trials(tmp_path / "r.rrd", trials, trial_ids=(10,))
    assert len(sends) == 7
    assert list(tmp_path.iterdir()) == []  # neither the file nor its temporary

    (tmp_path / "old.rrd").write_bytes(b"previous recording")
    sends.clear()
    with pytest.raises(error):
        record_trials(tmp_path / "old.rrd", trials, trial_ids=(10,))
    assert (tmp_path / "old.rrd").read_bytes() == b"previous recording"
    assert [p.name for p in tmp_path.iterdir()] == ["old.rrd"]


def _require_viewer_deps() -> None:
    missing = ipms_mj.record.viewer.missing_system_deps()
    if not missing:
        return
    message = (f"the headless Rerun viewer needs the Debian packages {missing}: "
               "run scripts/ci_system_deps.sh")
    if os.environ.get("CI") == "true":
        pytest.fail(message)
    pytest.skip(message)


@pytest.mark.slow
def test_screenshot_is_a_png_of_the_stated_size_and_not_blank(apparatus_file, tmp_path):
    _require_viewer_deps()
    out = tmp_path / "shot.png"
    result = subprocess.run(
        [sys.executable, str(SCREENSHOT), str(apparatus_file), "--time", "0.5", "--out", str(out),
         "--width", "640", "--height", "400"],
        check=False, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    image = Image.open(out)
    assert image.format == "PNG"
    assert image.size == (640, 400)
    # A blank (one-colour) frame has zero spread; the viewer's dark background with plots,
    # text and the 3D scene has a grey-level standard deviation of tens.
    gray = np.asarray(image.convert("L"), dtype=float)
    assert gray.std() > 10.0


@pytest.mark.slow
@pytest.mark.parametrize("case, match", [("late", "outside"), ("garbage", "cannot open")])
def test_a_screenshot_that_cannot_be_taken_fails_and_stops_the_viewer(
        apparatus_file, tmp_path, monkeypatch, case, match):
    _require_viewer_deps()
    recording = apparatus_file
    if case == "garbage":
        recording = tmp_path / "garbage.rrd"
        recording.write_bytes(apparatus_file.read_bytes()[:5000])  # a truncated file
    started = []
    real_popen = subprocess.Popen

    def recording_popen(command, *args, **kwargs):
        proc = real_popen(command, *args, **kwargs)
        if Path(command[0]).name == "rerun":  # not ctypes' ldconfig
            started.append(proc.pid)
        return proc

    monkeypatch.setattr(ipms_mj.record.viewer.subprocess, "Popen", recording_popen)
    with pytest.raises(ValueError, match=match):
        ipms_mj.record.viewer.screenshot(recording, tmp_path / "shot.png", time_s=99.0,
                                         width=320, height=200, timeout_s=60.0)
    assert len(started) == 1
    assert not psutil.pid_exists(started[0])
    assert not (tmp_path / "shot.png").exists()


@pytest.mark.parametrize("script", ["screenshot.py", "web_viewer_screenshot.py"])
def test_a_screenshot_script_run_by_another_python_says_to_use_the_venvs(tmp_path, script):
    # As its shebang would run it: by a Python without ipms-mj (-I -S: no site-packages).
    path = SCREENSHOT.parent / script
    result = subprocess.run([sys._base_executable, "-I", "-S", str(path), "--help"],
                            capture_output=True, text=True, check=False, timeout=60)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        f"{path}: ipms-mj is not installed in {sys._base_executable}; run it with the "
        f"Python it is installed in: .venv/bin/python scripts/{script} ... (scripts/setup.sh "
        "makes .venv)"]


@pytest.mark.parametrize(("rate_hz", "frames"), [
    (100.0, [0, 10, 20, 30]),  # 1 kHz samples, every 10th
    (1e6, list(range(31))),  # faster than the samples: every sample
    (1e-300, [0]),  # slower than one frame a trial (was: an overflow in the stride)
])
def test_display_frames_at_any_positive_rate(rate_hz, frames):
    from ipms_mj.record.scene3d import display_frames  # noqa: PLC0415

    t = np.arange(31) / 1000.0
    assert display_frames(t, rate_hz).tolist() == frames
