"""Zero-phase Butterworth low-pass filtering and window selection in seconds.

The filter is applied forward and backward (`scipy.signal.sosfiltfilt`), so
the effective magnitude response is the square of the designed one and the
phase is zero. Where the cut-off sits on that squared response is a choice,
`CutoffConvention`; docs/analysis.md states it and the tests measure it.
"""

from __future__ import annotations

import enum
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from scipy import signal

from ipms_mj.analysis.errors import AnalysisError, check_choice

_FILTER_CHUNK_SAMPLES = 1 << 20
"""Samples (about 8 MB of float64) filtered per call of sosfiltfilt."""

MIN_CUTOFF_FRACTION = 1e-6
"""Smallest cut-off, as a fraction of fs/2. Near 1e-9 the poles are within float64 rounding
of 1 and sosfiltfilt's initial state is a singular system; 1e-6 leaves three decades."""


class CutoffConvention(enum.Enum):
    """Where the cut-off frequency lies on the zero-phase (two-pass) response."""

    SINGLE_PASS = "single_pass"
    """The designed (one-pass) filter is -3.01 dB at the cut-off, so the zero-phase
    response is -6.02 dB there: what ``filtfilt(butter(order, fc))`` gives, the
    usual practice in the motor-control literature."""

    ZERO_PHASE = "zero_phase"
    """The design frequency is raised so that the zero-phase response is -3.01 dB
    at the cut-off (Winter's correction for a two-pass filter, exact for the
    bilinear-transform design)."""


def design_frequency_hz(cutoff_hz: float, fs_hz: float, order: int,
                        convention: CutoffConvention) -> float:
    """The frequency passed to `scipy.signal.butter` for a convention.

    A digital Butterworth design (bilinear transform, pre-warped) has
    ``|H(f)|^2 = 1 / (1 + (tan(pi f/fs) / tan(pi fd/fs))^(2 order))``. Two passes
    square it; asking ``|H(fc)|^4 = 1/2`` gives
    ``tan(pi fd/fs) = tan(pi fc/fs) / (sqrt(2) - 1)^(1/(2 order))``.

    Args:
      cutoff_hz: the cut-off, Hz, in (0, fs/2).
      fs_hz: sampling rate, Hz.
      order: filter order (of one pass), >= 1.
      convention: where the cut-off sits on the zero-phase response.

    Returns:
      The design frequency fd, Hz, below fs/2.
    """
    if convention is CutoffConvention.SINGLE_PASS:
        return cutoff_hz
    ratio = (np.sqrt(2.0) - 1.0) ** (1.0 / (2 * order))
    return float(fs_hz / np.pi * np.arctan(np.tan(np.pi * cutoff_hz / fs_hz) / ratio))


def butterworth_sos(fs_hz: float, *, cutoff_hz: float = 15.0, order: int = 2,
                    convention: CutoffConvention = CutoffConvention.SINGLE_PASS) -> np.ndarray:
    """Second-order sections of the low-pass Butterworth design.

    Args:
      fs_hz: sampling rate, Hz.
      cutoff_hz: cut-off, Hz, in [MIN_CUTOFF_FRACTION fs/2, fs/2).
      order: order of one pass, >= 1.
      convention: where the cut-off sits on the zero-phase response.

    Returns:
      (nsection, 6) second-order sections for `scipy.signal.sosfiltfilt`.

    Raises:
      AnalysisError: if the order or the cut-off is out of range.
    """
    if int(order) != order or order < 1:
        raise AnalysisError(f"filter order must be an integer >= 1, got {order}")
    if not 0.0 < cutoff_hz < fs_hz / 2:
        raise AnalysisError(
            f"filter cut-off must lie in (0, fs/2) = (0, {fs_hz / 2:.6g}) Hz, "
            f"got {cutoff_hz:g} Hz"
        )
    if cutoff_hz < MIN_CUTOFF_FRACTION * fs_hz / 2:
        raise AnalysisError(f"filter cut-off must be >= {MIN_CUTOFF_FRACTION:g} fs/2 = "
                            f"{MIN_CUTOFF_FRACTION * fs_hz / 2:.6g} Hz (a lower one is singular "
                            f"in float64), got {cutoff_hz:g} Hz")
    convention = check_choice(CutoffConvention, convention, name="cutoff convention")
    fd_hz = design_frequency_hz(cutoff_hz, fs_hz, int(order), convention)
    return signal.butter(int(order), fd_hz, fs=fs_hz, output="sos")


def zero_phase_gain(sos: np.ndarray, freq_hz: float, fs_hz: float) -> float:
    """Magnitude of the two-pass response at one frequency, ``|H(f)|^2`` (unitless)."""
    _, h = signal.sosfreqz(sos, worN=[freq_hz], fs=fs_hz)
    return float(np.abs(h[0]) ** 2)


def lowpass(force: np.ndarray, fs_hz: float, *, cutoff_hz: float = 15.0, order: int = 2,
            convention: CutoffConvention = CutoffConvention.SINGLE_PASS) -> np.ndarray:
    """Zero-phase Butterworth low-pass along the time axis.

    Uses scipy's default odd-extension padding at both ends.

    Args:
      force: (ntrial, nstep, nagent) forces, N.
      fs_hz: sampling rate, Hz.
      cutoff_hz: cut-off, Hz.
      order: order of one pass (the two-pass response has twice the roll-off).
      convention: where the cut-off sits on the zero-phase response.

    Returns:
      (ntrial, nstep, nagent) filtered forces, N (a new array).

    Raises:
      AnalysisError: if the filter parameters are out of range or the record is
        too short for the padding.
    """
    if np.ndim(force) != 3:
        raise AnalysisError(f"force must have shape (ntrial, nstep, nagent), got shape "
                            f"{np.shape(force)}")
    sos = butterworth_sos(fs_hz, cutoff_hz=cutoff_hz, order=order, convention=convention)
    nstep = force.shape[1]
    # sosfiltfilt's default padding length
    padlen = 3 * (2 * len(sos) + 1 - min((sos[:, 2] == 0).sum(), (sos[:, 5] == 0).sum()))
    if nstep <= padlen:
        raise AnalysisError(
            f"the filter needs more than {padlen} samples per trial, got nstep = {nstep}"
        )
    # A few trials at a time, time as the last (contiguous) axis: sosfiltfilt makes
    # several padded copies, and small ones stay in cache (1.3-2x faster than one
    # call on a (182, 23001, 4) batch, with far less peak memory). scipy's filter
    # loop releases the GIL, so the chunks run in threads (2x on 2 cores).
    out = np.empty(force.shape)  # C order, whatever the input's layout
    chunk = max(1, _FILTER_CHUNK_SAMPLES // (nstep * force.shape[2]))

    def filter_chunk(first: int) -> None:
        part = np.ascontiguousarray(force[first:first + chunk].transpose(0, 2, 1))
        out[first:first + chunk] = signal.sosfiltfilt(sos, part, axis=-1).transpose(0, 2, 1)

    starts = range(0, force.shape[0], chunk)
    with ThreadPoolExecutor(max_workers=min(len(starts), os.cpu_count() or 1)) as pool:
        list(pool.map(filter_chunk, starts))  # list(): re-raise any error here
    return out


def window_slice(t: np.ndarray, window_s: tuple[float, float], *, name: str) -> slice:
    """The samples of a window given in seconds, both ends included.

    A window edge may lie up to half a sampling interval outside the record
    (it is rounded to a sample anyway); further out is an error.

    Args:
      t: (nstep,) uniform sample times, s.
      window_s: (start, stop), s, start < stop.
      name: the argument's name, for messages.

    Returns:
      The slice of samples k with start <= t[k] <= stop.

    Raises:
      AnalysisError: if the window is reversed, outside the data or holds
        fewer than 2 samples.
    """
    start, stop = (float(v) for v in window_s)
    dt = (t[-1] - t[0]) / (len(t) - 1)
    if not start < stop:
        raise AnalysisError(f"{name} must be (start, stop) with start < stop, got {window_s}")
    if start < t[0] - dt / 2 or stop > t[-1] + dt / 2:
        raise AnalysisError(
            f"{name} must lie within the data, [{t[0]:.6g}, {t[-1]:.6g}] s, got "
            f"[{start:.6g}, {stop:.6g}] s"
        )
    # k = (t - t0)/dt; the 1e-6 sample absorbs rounding of the times.
    first = max(0, int(np.ceil((start - t[0]) / dt - 1e-6)))
    last = min(len(t) - 1, int(np.floor((stop - t[0]) / dt + 1e-6)))
    if last - first + 1 < 2:
        raise AnalysisError(
            f"{name} [{start:.6g}, {stop:.6g}] s holds {last - first + 1} samples at "
            f"{1 / dt:.6g} Hz; it needs at least 2"
        )
    return slice(first, last + 1)
