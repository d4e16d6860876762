"""The analysis filter as the theory needs it: state space, exact window weights.

`ipms_mj.analysis` filters every force record with ``scipy.signal.sosfiltfilt``
(default padding: odd extension of 3 (2 nsection + 1) samples at both ends,
each pass started at the steady state of its first value). That is a linear
map y_f = Phi y of the whole record; this module gives its state space (for
the covariance recursions) and Phi^T applied to a window's indicator, exactly
(the weights of the trial mean: sum over the window of y_f = w . y).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import signal

from ipms_mj.analysis.signals import butterworth_sos


@dataclasses.dataclass(frozen=True)
class FilterModel:
    """One pass of the filter, xi(k+1) = af xi + bf x, y = cf xi + d x, and its sections.

    Attributes:
      cutoff_hz: cut-off, Hz; order: Butterworth order of one pass.
      sos: (nsection, 6) the analysis's second-order sections.
      af: (nf, nf); bf: (nf,); cf: (nf,); d: scalar.
    """

    cutoff_hz: float
    order: int
    sos: np.ndarray
    af: np.ndarray
    bf: np.ndarray
    cf: np.ndarray
    d: float


def filter_model(fs_hz: float, cutoff_hz: float, order: int = 2) -> FilterModel:
    """The analysis's Butterworth low-pass (single_pass convention) as a state space."""
    sos = butterworth_sos(fs_hz, cutoff_hz=cutoff_hz, order=order)
    a, b, c, d = signal.tf2ss(*signal.sos2tf(sos))
    return FilterModel(cutoff_hz, order, sos, np.ascontiguousarray(a),
                       np.ascontiguousarray(b[:, 0]), np.ascontiguousarray(c[0]), float(d[0, 0]))


def _padlen(sos: np.ndarray) -> int:
    """The default padding length of sosfiltfilt."""
    return 3 * (2 * len(sos) + 1 - min((sos[:, 2] == 0).sum(), (sos[:, 5] == 0).sum()))


def _filter_adjoint(sos: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Adjoint of x -> sosfilt(sos, x, zi=sosfilt_zi(sos) x[0]) applied to y (n,)."""
    # The filter is F0 x + r x[0] (F0 causal from rest, r the response to the
    # initial state zi); F0^T = reverse . F0 . reverse.
    zi = signal.sosfilt_zi(sos)
    r = signal.sosfilt(sos, np.zeros(len(y)), zi=zi)[0]
    out = signal.sosfilt(sos, y[::-1])[::-1].copy()
    out[0] += r @ y
    return out


def filtfilt_adjoint(sos: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Phi^T v for Phi = sosfiltfilt(sos, .) with its default padding, v (n,)."""
    n, pad = len(v), _padlen(sos)
    ext = np.zeros(n + 2 * pad)
    ext[pad:pad + n] = v  # adjoint of the trimming
    # sosfiltfilt: y = trim(rev(filt(rev(filt(extend(x)))))).
    back = _filter_adjoint(sos, ext[::-1])[::-1]
    core = _filter_adjoint(sos, back)
    # adjoint of the odd extension [2 x0 - x[pad:0:-1], x, 2 x[-1] - x[-2:-pad-2:-1]]
    out = core[pad:pad + n].copy()
    head, tail = core[:pad], core[pad + n:]
    out[0] += 2.0 * head.sum()
    out[pad:0:-1] -= head
    out[-1] += 2.0 * tail.sum()
    out[-2:-pad - 2:-1] -= tail
    return out


def window_weights(nstep: int, window: slice, sos: np.ndarray | None) -> np.ndarray:
    """(nstep,) w with sum_{k in window} (Phi y)[k] = w . y for every record y (exact)."""
    indicator = np.zeros(nstep)
    indicator[window] = 1.0
    return indicator if sos is None else filtfilt_adjoint(sos, indicator)


def memory_steps(model: FilterModel) -> int:
    """Steps after which the filter's own state has decayed by e^-40 (< 1e-17)."""
    radius = float(np.abs(np.linalg.eigvals(model.af)).max())
    return int(np.ceil(40.0 / -np.log(radius)))
