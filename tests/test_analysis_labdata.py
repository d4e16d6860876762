"""Lab files: CSV with text labels, other separators, extra and SIGNAL.FINGER columns; .mat."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io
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
