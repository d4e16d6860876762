"""Loading forces from trials.npz, plain NPZ and long-form CSV; bad files error."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from ipms_mj.analysis import AnalysisError, load_forces, summarize
from ipms_mj.trials import AGENT_SIGNALS, Trials

FINGERS = ("a_index", "a_middle", "b_index", "b_middle")
FS_HZ = 100.0
WINDOWS = {"steady": (1.6, 2.3), "transient": (0.2, 1.6), "step_window": (0.0, 1.0)}


def _batch(ntrial=5, nstep=231, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(nstep) / FS_HZ
    rise = 1.0 - np.exp(-4.0 * t) * (1.0 + 4.0 * t)
    force = 5.0 * rise[None, :, None] + rng.normal(0.0, 0.2, (ntrial, nstep, len(FINGERS)))
    return t, force


def _write_csv(path, t, force, *, ids=None, order=None, header=None, fmt="%.17g"):
    ntrial, nstep, nagent = force.shape
    ids = np.arange(ntrial) if ids is None else np.asarray(ids)
    rows = np.column_stack([np.repeat(ids, nstep), np.tile(t, ntrial),
                            force.reshape(-1, nagent)])
    if order is not None:
        rows = rows[order]
    header = ",".join(["trial", "time", *FINGERS]) if header is None else header
    np.savetxt(path, rows, delimiter=",", header=header, comments="", fmt=fmt)


def _write_trials_npz(path, t, force):
    ntrial, nstep, nagent = force.shape
    signals = {name: np.zeros_like(force) for name in AGENT_SIGNALS}
    signals["force"] = force
    Trials(t=t, signals=signals, shares=np.full((ntrial, nagent), 1 / nagent),
           desired=np.zeros(nstep), desired_rate=np.zeros(nstep), target_force_n=5.0,
           agent_names=FINGERS, trial_index=np.arange(ntrial) + 100,
           failed=np.zeros(ntrial, dtype=bool)).save(path)


def test_csv_and_npz_give_the_same_data_and_results(tmp_path):
    t, force = _batch()
    np.savez(tmp_path / "plain.npz", t=t, force=force)
    _write_csv(tmp_path / "long.csv", t, force)
    # Trials interleaved row by row: grouping must not depend on the row order.
    interleaved = np.arange(force.shape[0] * force.shape[1]).reshape(5, -1).T.ravel()
    _write_csv(tmp_path / "interleaved.csv", t, force, order=interleaved)
    loaded = [load_forces(tmp_path / name) for name in ("plain.npz", "long.csv",
                                                         "interleaved.csv")]
    for data in loaded:
        assert_array_equal(data.force, force)  # %.17g round-trips float64 exactly
        assert_array_equal(data.t, t)
        assert data.fs_hz == pytest.approx(FS_HZ)
    assert loaded[1].agent_names == FINGERS and loaded[1].trial_ids == (0, 1, 2, 3, 4)
    summaries = [summarize(d.t, d.force, target_force_n=5.0, **WINDOWS) for d in loaded]
    summaries = [{k: s[k] for k in ("n_trials", "rmse", "pca", "ucm", "step_fit", "estimates")}
                 for s in summaries]
    assert summaries[0] == summaries[1] == summaries[2]


def test_rounded_csv_gives_close_results(tmp_path):
    """A CSV written with 6 decimals (as a recording might be) is accepted."""
    t, force = _batch()
    _write_csv(tmp_path / "rounded.csv", t, force, fmt="%.6f")
    data = load_forces(tmp_path / "rounded.csv")
    assert_allclose(data.force, force, atol=5e-7)


def test_trials_npz_reads_metadata_and_chosen_signal(tmp_path):
    t, force = _batch()
    _write_trials_npz(tmp_path / "trials.npz", t, force)
    data = load_forces(tmp_path / "trials.npz")
    assert_array_equal(data.force, force)
    assert data.agent_names == FINGERS
    assert data.target_force_n == 5.0
    assert data.trial_ids == (100, 101, 102, 103, 104)
    measured = load_forces(tmp_path / "trials.npz", signal="measured")
    assert_array_equal(measured.force, 0.0)


def _raises(path, match):
    with pytest.raises(AnalysisError, match=match):
        load_forces(path)


def test_bad_csv_files_error(tmp_path):
    t, force = _batch(ntrial=3, nstep=50)
    p = tmp_path / "x.csv"
    _write_csv(p, t, force, header="trial,clock,a_index,a_middle,b_index,b_middle")
    _raises(p, r"x.csv: missing column 'time' \(or another spelling: time_s, t, t_s, time "
               r"\(s\), time \[s\]; any case\); the header is \['trial', 'clock', 'a_index'.*\]; "
               r"name it with --time-column COL")
    _write_csv(p, t, force, header="run,time,a_index,a_middle,b_index,b_middle")
    _raises(p, r"x.csv: missing column 'trial' \(or another spelling: trial_index, "
               r".*--trial-column COL")
    np.savetxt(p, np.column_stack([np.repeat([0, 1], 50), np.tile(t, 2)]), delimiter=",",
               header="trial,time", comments="")
    _raises(p, r"x.csv: no finger columns besides 'trial' and 'time'")
    _write_csv(p, t, force, header="trial,time,a_index,a_index,b_index,b_middle")
    _raises(p, r"x.csv: repeated column names")


def test_nan_and_unparseable_csv_values_error(tmp_path):
    t, force = _batch(ntrial=3, nstep=50)
    p = tmp_path / "nan.csv"
    force[1, 7, 2] = np.nan
    _write_csv(p, t, force)
    _raises(p, r"nan.csv: column 'b_index' must be finite, got nan at line 59")  # 1 + 50 + 8
    _write_csv(p, t, _batch(ntrial=3, nstep=50)[1])
    lines = p.read_text().splitlines()
    fields = lines[3].split(",")
    fields[3] = ""  # an empty a_middle cell
    lines[3] = ",".join(fields)
    p.write_text("\n".join(lines) + "\n")
    _raises(p, r"nan.csv: column 'a_middle' must hold numbers, got '' at line 4")
    lines[3] = "0,0.02,1.0,2.0"  # a short row
    p.write_text("\n".join(lines) + "\n")
    _raises(p, r"nan.csv: line 4 has 4 fields, the header 6")
    lines[3] = "0,0.02,1.0,2.0,x,4"
    p.write_text("\n".join(lines) + "\n")
    _raises(p, r"nan.csv: column 'b_index' must hold numbers, got 'x' at line 4")


def test_time_bases_that_differ_or_are_not_uniform_error(tmp_path):
    t, force = _batch(ntrial=3, nstep=50)
    p = tmp_path / "t.csv"
    t_bad = t.copy()
    t_bad[20:] += 0.005  # half a sample late from sample 20 on
    _write_csv(p, t_bad, force)
    _raises(p, r"t.csv: column 'time' of trial 0 must be increasing and uniform .* step 19")
    ntrial, nstep, nagent = force.shape
    rows = np.column_stack([np.repeat(np.arange(3), nstep), np.tile(t, 3),
                            force.reshape(-1, nagent)])
    rows[nstep:2 * nstep, 1] += 0.004  # trial 1 starts 4 ms later: a different time base
    np.savetxt(p, rows, delimiter=",", header="trial,time," + ",".join(FINGERS), comments="")
    _raises(p, r"t.csv: every trial must share one time base .* trial 1 has time 0.004 s "
               r"at its sample 0, trial 0 has 0 s")
    np.savetxt(p, rows[:-1], delimiter=",", header="trial,time," + ",".join(FINGERS),
               comments="")
    _raises(p, r"t.csv: every trial must have the same samples; trial 0 has 50 rows, "
               r"trial 2 has 49")
    rows[:, 0] = np.repeat([0.0, 1.5, 2.0], nstep)
    np.savetxt(p, rows, delimiter=",", header="trial,time," + ",".join(FINGERS), comments="")
    _raises(p, r"t.csv: column 'trial' must hold integers, got 1.5 at line 52")


def test_bad_npz_files_error(tmp_path):
    t, force = _batch(ntrial=3, nstep=50)
    p = tmp_path / "x.npz"
    np.savez(p, t=t, forces=force)
    _raises(p, r"x.npz: missing arrays \['force'\]; it has \['forces', 't'\]")
    np.savez(p, t=t, force=force[0])
    _raises(p, r"x.npz: array 'force' must have shape \(ntrial, nstep, nagent\), got \(50, 4\)")
    bad = force.copy()
    bad[2, 10, 1] = np.nan
    np.savez(p, t=t, force=bad)
    _raises(p, r"x.npz \[force\]: force must be finite; 1 samples are not, the first at "
               r"trial 2, sample 10, finger 1: nan")
    np.savez(p, t=t[:-1], force=force)
    _raises(p, r"x.npz: array 'force' must have shape \(ntrial, nstep, nagent\) with nstep = "
               r"49, the length of 't'; got \(3, 50, 4\): no axis has the 49 samples of 't'")
    _write_trials_npz(p, t, force)
    with np.load(p) as npz:
        arrays = dict(npz)
    arrays["failed"][1] = True
    np.savez(p, **arrays)
    kept = load_forces(p)
    assert kept.force.shape[0] == force.shape[0] - 1 and 101 not in kept.trial_ids
    assert kept.excluded == ("trial 101 failed in simulation (array 'failed'): left out",)
    arrays["failed"][:] = True
    np.savez(p, **arrays)
    _raises(p, r"x.npz: every trial failed in simulation")
    p.write_bytes(b"not a zip archive")
    _raises(p, r"x.npz: not a readable NPZ file")
    with p.open("wb") as handle:
        np.save(handle, force)
    _raises(p, r"x.npz: not an NPZ archive")


def test_missing_file_and_unknown_extension_error(tmp_path):
    _raises(tmp_path / "none.npz", r"none.npz: no such file")
    _raises(tmp_path, r"is a directory, expected a .npz, .mat or .csv file")
    p = tmp_path / "x.txt"
    p.write_text("trial,time,a\n")
    _raises(p, r"x.txt: unknown extension '.txt', expected .npz, .mat, .csv")


def test_a_plain_npz_is_checked_like_a_lab_file(tmp_path):
    # A lab's NPZ with the four fingers and their sum (was: analysed as five fingers).
    t, force = _batch()
    with_sum = np.concatenate([force, force.sum(axis=2, keepdims=True)], axis=2)
    p = tmp_path / "lab.npz"
    np.savez(p, t=t, force=with_sum)
    with pytest.raises(AnalysisError, match=r"lab.npz: 5 fingers in 'force'.*must have 4"):
        load_forces(p, nagent=4)
    with pytest.raises(AnalysisError, match=r"lab.npz \[force\]: column 'f4' is \(nearly\)"):
        load_forces(p, fingers=["f0", "f1", "f2", "f3", "f4"])
    assert load_forces(p, fingers=["f0", "f1", "f2", "f3"]).force.shape == force.shape
    # A run's trials.npz holds its own agents, noise-free ones too: not checked (its constant
    # `measured` reads in test_trials_npz_reads_metadata_and_chosen_signal).
