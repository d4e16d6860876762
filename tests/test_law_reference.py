"""`consensus` stays bit-identical: both plants against outputs committed before the protocol.

tests/data/law_reference.npz holds, for each case, the SHA-256 of the bytes
of every array of ``runner.run(...).arrays()`` (with its dtype and shape) and
the force itself (to show how far a changed run is), written by the code of
main at 4335b4b (before the law protocol): 4 trials of 1 s at 200 Hz, seed 5,
chunks of 7. Here the same runs in chunks of 1, 3 and 7 must match them byte
for byte (equal bytes: a NaN matches itself, -0.0 does not match 0.0).
Regenerate only on purpose: ``python tests/test_law_reference.py`` (it
overwrites the file).
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from conftest import make_config  # noqa: E402

from ipms_mj import runner  # noqa: E402
from ipms_mj.config import presets  # noqa: E402
from ipms_mj.runner import Plant  # noqa: E402

REFERENCE = Path(__file__).parent / "data" / "law_reference.npz"
NTRIAL, SEED = 4, 5
_SHORT = ("trial.duration_s=1", "trial.control_rate_hz=200")
CASES = {  # name: (plant, preset, extra assignments)
    f"{plant.value}-{cond}-{noise}": (plant, preset, () if noise == "noisy"
                                      else ("noise.enabled=false",))
    for plant in (Plant.IDEAL, Plant.APPARATUS)
    for cond, preset in (("fixed", "paper"), ("moving", "moving-level"))
    for noise in ("noisy", "quiet")
}


def digest(arr: np.ndarray) -> str:
    """SHA-256 of an array's dtype, shape and bytes (C order)."""
    head = f"{arr.dtype.str}{arr.shape}".encode()
    return hashlib.sha256(head + np.ascontiguousarray(arr).tobytes()).hexdigest()


def simulate(case: str, chunk_size: int) -> dict[str, np.ndarray]:
    """Every array of the case's run, in chunks of `chunk_size`."""
    plant, preset, extra = CASES[case]
    cfg = make_config(*_SHORT, *extra, preset=presets.preset(preset))
    trials = runner.run(cfg, ntrial=NTRIAL, seed=SEED, plant=plant, chunk_size=chunk_size,
                        threads=1)
    return trials.arrays()


@pytest.fixture(scope="module")
def reference():
    with np.load(REFERENCE) as data:
        return {key: data[key] for key in data.files}


@pytest.mark.parametrize("chunk_size", [1, 3, 7])
@pytest.mark.parametrize("case", list(CASES))
def test_consensus_is_bit_identical_to_the_committed_reference(reference, case, chunk_size):
    arrays = simulate(case, chunk_size)
    force = reference[f"{case}/force"]
    assert arrays["force"].tobytes() == force.tobytes(), (
        f"{case}: force differs by up to {np.nanmax(np.abs(arrays['force'] - force)):.3g} N")
    want = dict(reference[f"{case}/digests"].tolist())
    got = {name: digest(arr) for name, arr in arrays.items()}
    assert sorted(got) == sorted(want)
    assert [name for name in want if got[name] != want[name]] == [], f"chunks of {chunk_size}"


if __name__ == "__main__":
    out = {}
    for case in CASES:
        arrays = simulate(case, 7)
        out[f"{case}/force"] = arrays["force"]
        out[f"{case}/digests"] = np.array(sorted((k, digest(v)) for k, v in arrays.items()))
    np.savez_compressed(REFERENCE, **out)
    print(REFERENCE, REFERENCE.stat().st_size, "bytes")
