"""Lab files: CSV with text labels, other separators, extra and SIGNAL.FINGER columns; .mat."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.io
from conftest import LAB_FINGERS, write_lab_csv
from numpy.testing import assert_array_equal

from ipms_mj.analysis import AnalysisError, load_forces

FINGERS = ("index", "middle", "ring", "little")
FS_HZ = 100.0


def _batch(ntrial=3, nstep=40, seed=1):
    rng = np.random.default_rng(seed)
    t = np.arange(nstep) / FS_HZ
    return t, 5.0 + rng.normal(0.0, 0.2, (ntrial, nstep, len(FINGERS)))


def _rows(t, force, labels, extra=None):
    """Cells of a long table: label, time, fingers (and `extra` text) per sample."""
    out = []
    for k, label in enumerate(labels):
        for j, tj in enumerate(t):
            cells = [label, repr(float(tj)), *(repr(float(f)) for f in force[k, j])]
            out.append(cells + ([extra] if extra else []))
    return out


def _write(path, header, rows, sep=",", prefix=""):
    path.write_text(prefix + "\n".join(sep.join(r) for r in [header, *rows]) + "\n",
                    encoding="utf-8")
    return path


def _raises(match, path, **kwargs):
    with pytest.raises(AnalysisError, match=match):
        load_forces(path, **kwargs)


@pytest.mark.parametrize("sep", [",", ";", "\t"])
def test_text_labels_extra_columns_and_sniffed_separator(tmp_path, sep):
    t, force = _batch()
    labels = ["S2T1", "S1T0", '"S1T1"']  # not sorted; one quoted
    header = ["condition", "trial", "time", "little", "ring", "middle", "index"]
    rows = [["left", *r[:2], *reversed(r[2:])]
            for r in _rows(t, force, labels)]  # fingers in reverse order, a text column first
    path = _write(tmp_path / "lab.csv", header, rows, sep=sep,
                  prefix="\ufeff" if sep == "\t" else "")  # a spreadsheet's byte-order mark
    data = load_forces(path, fingers=FINGERS)
    assert_array_equal(data.force, force)  # repr round-trips float64 exactly
    assert_array_equal(data.t, t)
    assert data.agent_names == FINGERS
    assert data.trial_ids == (0, 1, 2)
    assert data.trial_labels == ("S2T1", "S1T0", "S1T1")  # order of first appearance
    _raises(r"lab.csv: column 'condition' must hold numbers, got 'left' at line 2 \(not a "
            r"finger\? choose the finger columns with --fingers\)", path)


def test_interleaved_text_labels_group_by_label(tmp_path):
    t, force = _batch()
    rows = _rows(t, force, ["b", "a", "c"])
    order = np.arange(len(rows)).reshape(3, -1).T.ravel()  # sample by sample
    path = _write(tmp_path / "x.csv", ["trial", "time", *FINGERS], [rows[i] for i in order])
    data = load_forces(path)
    assert data.trial_labels == ("b", "a", "c")
    assert_array_equal(data.force, force)


def test_fingers_choose_and_order_columns_of_any_format(tmp_path):
    t, force = _batch()
    np.savez(tmp_path / "f.npz", t=t, force=force, agent_names=np.array(FINGERS))
    chosen = ("ring", "index")
    data = load_forces(tmp_path / "f.npz", fingers=chosen)
    assert data.agent_names == chosen
    assert_array_equal(data.force, force[:, :, [2, 0]])
    _raises(r"f.npz: --fingers ring,thumb: must be distinct names among the file's fingers "
            r"\['index', 'middle', 'ring', 'little'\]; unknown: \['thumb'\]",
            tmp_path / "f.npz", fingers=("ring", "thumb"))
    _raises(r"--fingers ring,ring: must be distinct", tmp_path / "f.npz",
            fingers=("ring", "ring"))


def test_signal_columns_of_a_csv(tmp_path):
    t, force = _batch()
    header = ["trial", "time", *(f"{s}.{f}" for s in ("force", "measured") for f in FINGERS)]
    rows = [r + [repr(float(v) + 1.0) for v in r[2:]] for r in _rows(t, force, "012")]
    path = _write(tmp_path / "s.csv", header, rows)
    assert_array_equal(load_forces(path).force, force)  # the default: force
    measured = load_forces(path, signal="measured", fingers=("middle",))
    assert_array_equal(measured.force, force[:, :, [1]] + 1.0)
    assert measured.agent_names == ("middle",) and measured.trial_ids == (0, 1, 2)
    _raises(r"s.csv: --signal 'estimate': no columns estimate.FINGER; the file's signals are "
            r"\['force', 'measured'\]", path, signal="estimate")
    plain = _write(tmp_path / "p.csv", ["trial", "time", *FINGERS], _rows(t, force, "012"))
    _raises(r"p.csv: --signal 'measured': this CSV holds one signal", plain, signal="measured")


def _mat(path, **variables):
    scipy.io.savemat(path, variables, oned_as="row")
    return path


@pytest.mark.parametrize("names", ["cell", "char matrix"])
def test_mat_file(tmp_path, names):
    t, force = _batch()
    agent_names = (np.array(FINGERS, dtype=object) if names == "cell"
                   else np.array(FINGERS))  # savemat pads a char matrix with blanks
    path = _mat(tmp_path / "lab.mat", t=t, force=force, agent_names=agent_names,
                target_force_n=4.5, trial_index=np.array([7, 8, 9]))
    data = load_forces(path)
    assert_array_equal(data.force, force)
    assert_array_equal(data.t, t)
    assert data.agent_names == FINGERS and data.trial_ids == (7, 8, 9)
    assert data.target_force_n == 4.5
    bare = load_forces(_mat(tmp_path / "bare.mat", t=t.reshape(-1, 1), measured=force),
                       signal="measured")  # t as a column: any vector shape
    assert bare.agent_names == ("f0", "f1", "f2", "f3") and bare.target_force_n is None


def test_bad_mat_files_error(tmp_path):
    t, force = _batch()
    _raises(r"m.mat: missing variables \['force'\]; it has \['forces', 't'\]",
            _mat(tmp_path / "m.mat", t=t, forces=force))
    _raises(r"m.mat: array 'force' must have shape \(ntrial, nstep, nagent\), got \(40, 4\)",
            _mat(tmp_path / "m.mat", t=t, force=force[0]))
    _raises(r"m.mat: variable 't' must be a numeric vector, got float64 of shape \(2, 20\)",
            _mat(tmp_path / "m.mat", t=t.reshape(2, 20), force=force))
    _raises(r"m.mat: variable 'target_force_n' must be a scalar, got shape \(1, 2\)",
            _mat(tmp_path / "m.mat", t=t, force=force, target_force_n=[5.0, 5.0]))
    _raises(r"m.mat: variable 'agent_names' must be a cell array of char vectors or a char "
            r"matrix", _mat(tmp_path / "m.mat", t=t, force=force, agent_names=[1, 2, 3, 4]))
    _raises(r"m.mat: array 'trial_index' must have shape \(3,\) like the trials of 'force', "
            r"got \(2,\)", _mat(tmp_path / "m.mat", t=t, force=force, trial_index=[1, 2]))
    (tmp_path / "junk.mat").write_bytes(b"not a mat file at all" * 10)
    _raises(r"junk.mat: not a readable .mat file", tmp_path / "junk.mat")


def test_matlab_v73_file_says_how_to_save_it(tmp_path):
    # A v7.3 file is HDF5 behind MATLAB's 128-byte header, whose version field is 0x0200.
    header = b"MATLAB 7.3 MAT-file, Platform: GLNXA64".ljust(116) + b"\0" * 8 + b"\x00\x02IM"
    path = tmp_path / "v73.mat"
    path.write_bytes(header + b"\0" * 512)
    _raises(r"v73.mat: a MATLAB v7.3 \(HDF5\) file, which scipy cannot read; save it in "
            r"MATLAB with save\(FILE, ..., '-v7'\)", path)


def test_csv_that_is_not_utf8_errors(tmp_path):
    path = tmp_path / "latin.csv"
    path.write_bytes("trial,time,Kraft_m\u00fcde\n0,0,1\n".encode("latin-1"))
    _raises(r"latin.csv: not UTF-8 text", path)


def test_decimal_commas_are_named(tmp_path):
    path = tmp_path / "eu.csv"
    path.write_text("trial;time;a;b\n0;0;1,5;2\n0;0,1;1,5;2\n")
    _raises(r"eu.csv: column 'a' must hold numbers, got '1,5' at line 2 \(a decimal "
            r"comma\? write numbers with a decimal point\)", path)


# The issue-20 lab file: subject_pair;trial;time_s;4 fingers;display_N (their sum).
def _lab(tmp_path, **kwargs):
    t, force = _batch()
    return write_lab_csv(tmp_path / "lab.csv", t, force, **kwargs), t, force


def test_a_display_column_is_not_a_fifth_finger(tmp_path):
    path, t, force = _lab(tmp_path)
    _raises(r"lab.csv: 6 columns besides 'trial' and 'time_s': \['subject_pair', 'A_index_N', "
            r"'A_middle_N', 'B_index_N', 'B_middle_N', 'display_N'\], but without --fingers a "
            r"lab file must have 4 \(the config's agents, agents.names\); name the finger "
            r"columns, in the agents' order, with --fingers COL,COL,COL,COL", path, nagent=4)
    data = load_forces(path, fingers=LAB_FINGERS, nagent=4)
    assert_array_equal(data.force, force)
    assert_array_equal(data.t, t)
    assert (data.time_column, data.trial_column) == ("time_s", "trial")
    assert data.trial_ids == (1, 2, 3)
    _raises(r"lab.csv: column 'display_N' is \(nearly\) a linear combination of the columns "
            r"before it, display_N ~ 1 A_index_N \+ 1 A_middle_N \+ 1 B_index_N \+ 1 B_middle_N: "
            r"its own part is .* % of its across-trial SD, a finger needs 5 %", path,
            fingers=(*LAB_FINGERS, "display_N"))


def _columns(tmp_path, name, values):
    """A CSV of the `_batch` fingers and one more column, `values` (ntrial, nstep)."""
    t, force = _batch(ntrial=10, nstep=200)
    rows = [r + [repr(float(v))] for r, v in zip(_rows(t, force, map(str, range(10))),
                                                 values.ravel(), strict=True)]
    return _write(tmp_path / "c.csv", ["trial", "time", *FINGERS, name], rows), force


@pytest.mark.parametrize(("own", "refused"), [(0.02, True), (0.10, False)])
def test_a_column_with_little_own_part_is_refused(tmp_path, own, refused):
    # mix = ring - 2 middle + c z with z independent: own part c / sqrt(5 * 0.04 + c^2)
    # of its SD (fingers' SD 0.2 N). 2000 samples estimate it to ~2 % (1 / sqrt(2 n)),
    # so 0.02 and 0.10 lie far on either side of MIN_OWN_SD = 0.05.
    t, force = _batch(ntrial=10, nstep=200)
    c = own * np.sqrt(5 * 0.04 / (1 - own**2))
    z = np.random.default_rng(7).normal(0.0, 1.0, force.shape[:2])
    path, _ = _columns(tmp_path, "mix", force[:, :, 2] - 2 * force[:, :, 1] + c * z)
    if refused:
        _raises(r"c.csv: column 'mix' is \(nearly\) a linear combination of the columns before "
                r"it, mix ~ -2 middle \+ 1 ring: its own part is [12]\.\d\d %", path)
    else:
        assert load_forces(path).agent_names == (*FINGERS, "mix")


def test_a_constant_or_repeated_column_is_refused(tmp_path):
    t, force = _batch(ntrial=10, nstep=200)
    path, _ = _columns(tmp_path, "pair", np.ones(force.shape[:2]))
    _raises(r"c.csv: column 'pair' does not vary across trials: not a finger", path)
    path, _ = _columns(tmp_path, "copy", force[:, :, 0])
    _raises(r"c.csv: column 'copy' is \(nearly\) a linear combination .*copy ~ 1 index: its "
            r"own part is 0.00 %", path)


def test_time_and_trial_columns_by_spelling_or_by_name(tmp_path):
    t, force = _batch()
    for time, trial in (("t", "Trial"), ("Time", "trial_no"), ("TIME_S", "trial_index")):
        path, _, _ = _lab(tmp_path, time=time, trial=trial)
        data = load_forces(path, fingers=LAB_FINGERS)
        assert (data.time_column, data.trial_column) == (time, trial)
        assert_array_equal(data.t, t)
    path, _, _ = _lab(tmp_path, time="clock", trial="rep")
    _raises(r"missing column 'trial' \(or another spelling: trial_index, trial_id, trial_no, "
            r"trial_nr, trial_number; any case\); the header is \['subject_pair', 'rep', 'clock'",
            path, fingers=LAB_FINGERS)
    data = load_forces(path, fingers=LAB_FINGERS, time_column="clock", trial_column="rep")
    assert_array_equal(data.force, force)
    _raises(r"--time-column Clock: no such column; the header is", path, fingers=LAB_FINGERS,
            time_column="Clock", trial_column="rep")
    both = _write(tmp_path / "two.csv", ["trial", "t", "time", *FINGERS],
                  [[r[0], r[1], *r[1:]] for r in _rows(t, force, "012")])
    _raises(r"two.csv: columns \['t', 'time'\] could each be the time column; choose one "
            r"with --time-column COL", both)
    assert load_forces(both, time_column="t", fingers=FINGERS).time_column == "t"
    np.savez(tmp_path / "f.npz", t=t, force=force)
    _raises(r"f.npz: --time-column t: names a CSV column; this file is not a CSV",
            tmp_path / "f.npz", time_column="t")


def test_mat_file_finger_count_and_independence(tmp_path):
    t, force = _batch()
    five = np.concatenate([force, force.sum(axis=2, keepdims=True)], axis=2)
    names = np.array([*FINGERS, "display"], dtype=object)
    path = _mat(tmp_path / "lab.mat", t=t, force=five, agent_names=names)
    _raises(r"lab.mat: 5 fingers in 'force' \(read as \(ntrial, nstep, nagent\) = \(3, 40, "
            r"5\)\): \['index', 'middle', 'ring', 'little', 'display'\], but without --fingers "
            r"a lab file must have 4 \(the config's agents", path, nagent=4)
    _raises(r"lab.mat \[force\]: column 'display' is \(nearly\) a linear combination", path)
    assert_array_equal(load_forces(path, fingers=FINGERS, nagent=4).force, force)


def test_a_mat_of_another_layout_is_refused_stating_the_layout(tmp_path):
    t, force = _batch(ntrial=13)  # (13, 40, 4): 13 trials, 40 samples, 4 fingers
    path = _mat(tmp_path / "fingers_first.mat", t=t, force=force.transpose(2, 1, 0))
    # (nagent, nstep, ntrial) = (4, 40, 13): read as 13 fingers; the 4 may be the fingers.
    _raises(r"13 fingers in 'force' \(read as \(ntrial, nstep, nagent\) = \(4, 40, 13\); "
            r"ambiguous: if axis 0's 4 are the fingers, save the array as \(ntrial, nstep, "
            r"nagent\), numpy F.transpose\(2, 1, 0\), MATLAB permute\(F, \[3 2 1\]\)\): "
            r"\['f0', 'f1', 'f2', '...', 'f12'\], but", path, nagent=4)
    path = _mat(tmp_path / "time_first.mat", t=t, force=force.transpose(1, 2, 0))
    _raises(r"time_first.mat: array 'force' must have shape \(ntrial, nstep, nagent\) with "
            r"nstep = 40, the length of 't'; got \(40, 4, 13\): its axis 0 has the 40 samples",
            path, nagent=4)
    path = _mat(tmp_path / "short_t.mat", t=t[:-1], force=force)
    _raises(r"got \(13, 40, 4\): no axis has the 39 samples of 't'", path, nagent=4)


def test_a_time_that_restarts_inside_a_trial_names_the_label(tmp_path):
    t, force = _batch(ntrial=4)
    # Two pairs whose trial numbers both run 1, 2: label 1 holds two trials.
    rows = _rows(t, force, ["1", "2", "1", "2"])
    path = _write(tmp_path / "pairs.csv", ["trial", "time", *FINGERS], rows)
    _raises(r"pairs.csv: column 'time' of trial 1 goes back from 0.39 s to 0 s at line 82: "
            r"the label seems to hold 2 trials \(of several subject pairs\?\); give each "
            r"trial its own label", path)


def test_blank_lines_at_the_end_give_no_warning(tmp_path):
    t, force = _batch()
    path = _write(tmp_path / "blank.csv", ["trial", "time", *FINGERS],
                  _rows(t, force, ["0", "1", "2"]))
    path.write_text(path.read_text() + "\n\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's loadtxt warns on blank lines
        assert_array_equal(load_forces(path).force, force)


def test_integer_labels_beyond_float64_exactness_are_refused(tmp_path):
    t, force = _batch(ntrial=2)
    rows = _rows(t, force, ["100000000000000000000", "100000000000000000001"])
    path = _write(tmp_path / "big.csv", ["trial", "time", *FINGERS], rows)
    # Both read as the float 1e20: they would be one trial.
    _raises(r"big.csv: column 'trial' must hold integers within \+-9007199254740992 "
            r"\(2\*\*53, exact as numbers\), got 100000000000000000000 at line 2; write such "
            r"labels as text", path)
