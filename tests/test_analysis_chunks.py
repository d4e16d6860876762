"""summarize_chunks: one pass over chunks of trials gives summarize's dict, whatever the chunks."""

from __future__ import annotations

import weakref

import numpy as np
import pytest
from conftest import make_config
from numpy.testing import assert_allclose

from ipms_mj.analysis import AnalysisError, step_response, summarize, summarize_chunks
from ipms_mj.analysis.batch import FAILED_KEY, summarize_trial_chunks

FS_HZ = 200.0
N = 4
WINDOWS = {"steady": (3.0, 5.0), "transient": (1.0, 3.0), "step_window": (0.0, 1.5)}


def _batch(ntrial=20, seed=3, nstep=1001):
    """Model-like forces: a rise to 5 N per finger, shares that differ by trial, noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(nstep) / FS_HZ
    shares = 0.25 + rng.normal(0.0, 0.02, (ntrial, N))
    shares /= shares.sum(axis=1, keepdims=True)
    force = 4 * 5.0 * step_response(t, 0.72, 9.0)[None, :, None] * shares[:, None, :]
    force += rng.normal(0.0, 0.05, force.shape)
    force[4, :, 2] = 0.3  # an outlier
    return t, force


def _chunks(force, ids, size):
    return ((ids[i:i + size], force[i:i + size]) for i in range(0, len(force), size))


def _assert_same(got, want, where="summary"):
    """Equal keys and non-floats; floats to rtol 1e-10 (see the caller)."""
    if isinstance(want, dict):
        assert list(got) == list(want), where
        for key in want:
            _assert_same(got[key], want[key], f"{where}.{key}")
    elif isinstance(want, list) and want and not all(isinstance(v, float) for v in want):
        assert len(got) == len(want), where
        for k, (g, w) in enumerate(zip(got, want, strict=True)):
            _assert_same(g, w, f"{where}[{k}]")
    elif isinstance(want, float) or (isinstance(want, list) and want):
        assert_allclose(got, want, rtol=1e-10, atol=1e-13, err_msg=where)
    else:
        assert got == want, where


@pytest.mark.parametrize("settings", [
    {},
    {"drop_outliers": True, "series": True, "pca_deviations": "across_trials",
     "jacobian": [[1, 1, 1, 1], [-1, -1, 1, 1]]},
    {"team_output": "sum", "filter_hz": None, "pca_deviations": "within_trial"},
])
@pytest.mark.parametrize("size", [1, 7, 20])
def test_chunks_give_the_summary_of_the_whole(settings, size):
    # Sums over trials are taken trial by trial in trial order whatever the chunking, and
    # every per-trial number (filter, RMSE, mean, step fit) is computed per trial, so the
    # dicts are equal to the last bit here (measured). Not asserted bit for bit: a BLAS
    # kernel may round a slice differently by its memory alignment, ~1e-16 relative, which
    # the step fit's stopping rule can amplify to ~1e-12 in an SD of zeta (measured when
    # the fits' start points came from one matrix product over the chunk). rtol 1e-10
    # (atol 1e-13 for values that are zero up to rounding) bounds that with a wide margin
    # and still catches any real difference (a wrong dof is 1/K ~ 5e-2).
    t, force = _batch()
    ids = list(range(100, 120))
    kwargs = {"target_force_n": 5.0, **WINDOWS, **settings}
    whole = summarize(t, force, trial_ids=ids, **kwargs)
    chunked = summarize_chunks(t, _chunks(force, ids, size), **kwargs)
    _assert_same(chunked, whole)


def test_a_chunk_is_not_kept_once_the_next_but_one_is_read():
    # One pass with memory O(chunk): when chunk i is produced, the consumer may still hold
    # chunk i - 1 (its loop variable), but nothing may hold chunk i - 2 or its filtered copy.
    t, force = _batch()
    alive = []

    def chunks():
        for first in range(0, 20, 4):
            if len(alive) >= 2:
                assert alive[-2]() is None, f"chunk {len(alive) - 2} still referenced"
            part = force[first:first + 4].copy()
            alive.append(weakref.ref(part))
            yield list(range(first, first + 4)), part
            del part

    chunked = summarize_chunks(t, chunks(), target_force_n=5.0, series=True, **WINDOWS)
    assert len(alive) == 5 and chunked["n_trials"] == 20


def test_bad_chunks_error():
    t, force = _batch()
    kwargs = {"target_force_n": 5.0, **WINDOWS}
    with pytest.raises(AnalysisError, match=r"at least 1 trials .* got 0"):
        summarize_chunks(t, iter(()), **kwargs)
    with pytest.raises(AnalysisError, match=r"force of chunk 1 must have nagent = 4 fingers"):
        summarize_chunks(t, [([0], force[:1]), ([1], force[1:2, :, :3])], **kwargs)
    with pytest.raises(AnalysisError, match=r"trial_ids must have 2 entries .* chunk 0"):
        summarize_chunks(t, [([0], force[:2])], **kwargs)
    with pytest.raises(AnalysisError, match=r"t must have shape \(1000,\) like the forces"):
        summarize_chunks(t, [([0], force[:1, :1000])], **kwargs)

    def never():
        raise AssertionError("read a chunk before checking the settings")
        yield  # pragma: no cover

    with pytest.raises(AnalysisError, match="team_output must be one of"):
        summarize_chunks(t, never(), team_output="mean", **kwargs)


def test_trial_chunks_leave_out_failed_trials_like_summarize():
    cfg = make_config("trial.duration_s=5", "trial.control_rate_hz=200",
                      "analysis.steady_s=[3, 5]", "analysis.transient_s=[1, 3]")
    t, force = _batch()
    failed = np.zeros(20, dtype=bool)
    failed[[2, 9, 10]] = True
    force[2, 500:] = np.nan  # a failed trial's record may hold anything
    ids = np.arange(20)
    names = ["a", "b", "c", "d"]
    chunks = [(ids[i:i + 6], force[i:i + 6], failed[i:i + 6]) for i in range(0, 20, 6)]
    got = summarize_trial_chunks(t, chunks, cfg, agent_names=names)
    assert got.pop(FAILED_KEY) == [2, 9, 10]
    want = summarize(t, force[~failed], cfg.analysis.settings(t), target_force_n=5.0,
                     trial_ids=ids[~failed], agent_names=names)
    _assert_same(got, want)
    every = [(ids, force, np.ones(20, dtype=bool))]
    with pytest.raises(AnalysisError, match="all 20 trials failed"):
        summarize_trial_chunks(t, every, cfg, agent_names=names)
