"""The store, memory and Dask figures of scripts/bench.py (``--only store|memory|dask``).

Keys (scripts/bench.py's docstring lists them with the others):

- store_bytes_per_trial: bytes on disk per trial of ``trials.zarr`` with the
  default signals (all the ideal plant returns) in float64.
- store_compression_ratio: their uncompressed bytes over the bytes on disk.
- store_write_mb_per_s: uncompressed MB of those signals written per second by
  `TrialStore.write_chunk` alone (cast, compress, write), the simulation not counted.
- batch_peak_rss_mb: peak RSS (ru_maxrss) of a fresh process that runs
  `engine.run_to_store` for BATCH_TRIALS ideal trials in chunks of 256,
  storing force only in float32 (the disk holds ~7.4 GB for 20,000 x 23 s; all
  signals in float64 would be ~120 GB). It does not include summary.json
  (today's summary loads every trial's forces: 14.7 GB for 20,000 x 23 s).
- batch_peak_rss_trials, batch_peak_rss_duration_s: that run's size.
- dask_trials_per_s_inproc, _1w, _2w: trials/s of `run_to_store` (ideal, chunks
  of 16) in-process, on a local cluster of 1 and of 2 worker processes (warm:
  the cluster's start and each worker's first imports are not counted).
- dask_2w_over_1w: 2 workers over 1 (target >= 1.7 on 2 free cores).
- dask_overhead: 1 worker over in-process, trials/s (target >= 0.9).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

from ipms_mj import config as config_mod
from ipms_mj import store
from ipms_mj.runner import Plant, engine


def _dir_bytes(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def _new_store(path: Path, cfg: config_mod.Config, ntrial: int, chunk: int) -> store.TrialStore:
    """An empty store of the ideal plant's default signals (all), float64."""
    specs = store.plant_signals(cfg, Plant.IDEAL)
    return store.TrialStore.create(path, config=cfg, seed=1, plant=Plant.IDEAL, ntrial=ntrial,
                                   chunk_size=chunk, specs=specs, signals=tuple(specs),
                                   dtype="float64")


def bench_store(cfg: config_mod.Config, ntrial: int) -> dict[str, float]:
    """Bytes per trial and write speed of trials.zarr, default signals, float64."""
    spec = engine.RunSpec(cfg, 1, Plant.IDEAL)
    chunk = 16
    with tempfile.TemporaryDirectory(prefix="ipms-bench-") as tmp:
        st = _new_store(Path(tmp) / "t.zarr", cfg, ntrial, chunk)
        write_s = 0.0
        for index in range(st.nchunk):
            trials = spec.simulate(*st.bounds(index))
            start = time.perf_counter()
            st.write_chunk(index, trials)
            write_s += time.perf_counter() - start
        raw = sum(st.group[name].nbytes for name in st.signals)
        disk = _dir_bytes(st.path)
    return {"store_bytes_per_trial": disk / ntrial, "store_compression_ratio": raw / disk,
            "store_write_mb_per_s": raw / 1e6 / write_s}


_PEAK = textwrap.dedent("""
    import json, resource, sys
    from ipms_mj import store
    from ipms_mj.runner import engine
    from ipms_mj import config as config_mod
    from ipms_mj.runner import Plant

    path, ntrial, sets = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
    cfg = config_mod.from_dict(config_mod.parse_set(sets))
    specs = store.plant_signals(cfg, Plant.IDEAL)
    st = store.TrialStore.create(path, config=cfg, seed=1, plant=Plant.IDEAL, ntrial=ntrial,
                                 chunk_size=256, specs=specs, signals=("force",),
                                 dtype="float32")
    engine.run_to_store(st, engine.RunSpec(cfg, 1, Plant.IDEAL, signals=("force",)))
    print(json.dumps(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024))
""")


def bench_memory(assignments: list[str], ntrial: int, duration_s: float) -> dict[str, float]:
    """Peak RSS of a stored ideal run of `ntrial` trials (force, float32), in a fresh process."""
    with tempfile.TemporaryDirectory(prefix="ipms-bench-", dir=Path.cwd()) as tmp:
        result = subprocess.run([sys.executable, "-c", _PEAK, str(Path(tmp) / "t.zarr"),
                                 str(ntrial), *assignments], capture_output=True, text=True,
                                check=True)
    return {"batch_peak_rss_mb": json.loads(result.stdout) / 1e6,
            "batch_peak_rss_trials": ntrial, "batch_peak_rss_duration_s": duration_s}


def bench_dask(cfg: config_mod.Config, ntrial: int) -> dict[str, float]:
    """Trials/s of a stored run in-process and on local clusters of 1 and 2 workers."""
    spec, chunk = engine.RunSpec(cfg, 1, Plant.IDEAL), 16
    rates = {}
    with tempfile.TemporaryDirectory(prefix="ipms-bench-") as tmp:
        for name, workers in (("inproc", None), ("1w", 1), ("2w", 2)):
            with engine.dask_client(workers) as client:
                warm = _new_store(Path(tmp) / f"warm-{name}.zarr", cfg, 2 * chunk, chunk)
                engine.run_to_store(warm, spec, client=client)  # imports, JIT cache, on each
                st = _new_store(Path(tmp) / f"{name}.zarr", cfg, ntrial, chunk)
                start = time.perf_counter()
                engine.run_to_store(st, spec, client=client)
                rates[name] = ntrial / (time.perf_counter() - start)
    return {"dask_trials_per_s_inproc": rates["inproc"], "dask_trials_per_s_1w": rates["1w"],
            "dask_trials_per_s_2w": rates["2w"], "dask_2w_over_1w": rates["2w"] / rates["1w"],
            "dask_overhead": rates["1w"] / rates["inproc"]}
