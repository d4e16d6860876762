"""A batch process killed (SIGKILL) mid-run resumes to the same trials; memory does not grow
with the number of trials."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np

from ipms_mj import cli, load_trials, open_store, runner
from ipms_mj.runner import Plant
from tests.test_store import ARGS, CFG, assert_same_trials

# (chunk, trials, complete chunks before the kill): 256 is killed while writing its only chunk.
CASES = ((1, 3, 1), (7, 9, 1), (256, 4, 0))

KILLER = textwrap.dedent("""
    import os, signal, sys
    from ipms_mj import cli
    from ipms_mj.store.zarrstore import TrialStore

    real = TrialStore.write_chunk

    def killed_after(complete):
        def write(self, index, trials):
            if complete == 0:  # half of the chunk on disk, no mark: then killed
                self.group["force"][slice(*self.bounds(index))] = trials.force
                os.kill(os.getpid(), signal.SIGKILL)
            real(self, index, trials)
            if sum(self.done()) == complete:
                os.kill(os.getpid(), signal.SIGKILL)
        return write

    base, cases, args = sys.argv[1], eval(sys.argv[2]), sys.argv[3:]
    for plant, chunk, ntrial, complete in cases:  # one import, a forked batch per case
        pid = os.fork()
        if pid == 0:
            TrialStore.write_chunk = killed_after(complete)
            cli.main(["batch", "--plant", plant, "--trials", str(ntrial), "--chunk", str(chunk),
                      "--seed", "3", "--threads", "1", "--out", f"{base}/{plant}-{chunk}", *args])
            os._exit(0)  # not reached: the batch was killed
        _, status = os.waitpid(pid, 0)
        print(chunk, os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL)
""")


def test_a_killed_batch_resumes_to_the_same_trials(tmp_path):
    cases = [(plant.value, *case) for plant in Plant for case in CASES]
    result = subprocess.run([sys.executable, "-c", KILLER, str(tmp_path), repr(cases), *ARGS],
                            capture_output=True, text=True, check=True)
    assert result.stdout.split() == [w for _, chunk, _, _ in cases for w in (str(chunk), "True")]
    longest = max(ntrial for _, ntrial, _ in CASES)  # trial k is the same in any run: slice it
    references = {plant: runner.run(CFG, ntrial=longest, seed=3, plant=plant, threads=1)
                  for plant in Plant}
    for name, chunk, ntrial, complete in cases:
        plant, out = Plant(name), tmp_path / f"{name}-{chunk}"
        assert int(open_store(out).done().sum()) == complete
        assert cli.main(["batch", "--plant", plant.value, "--trials", str(ntrial), "--chunk",
                         str(chunk), "--seed", "3", "--threads", "1", "--out", str(out),
                         "--resume", *ARGS]) == 0
        assert_same_trials(load_trials(out), references[plant].select(np.arange(ntrial)))


PEAK = textwrap.dedent("""
    import json, resource, sys
    from ipms_mj import store
    from ipms_mj.runner import engine
    from ipms_mj import config as config_mod
    from ipms_mj.runner import Plant

    base, sets = sys.argv[1], sys.argv[2:]
    cfg = config_mod.from_dict(config_mod.parse_set(sets))
    specs = store.plant_signals(cfg, Plant.IDEAL)
    peaks = {}
    for ntrial in (200, 2000):  # ru_maxrss only grows: the second run adds what it needs more
        st = store.TrialStore.create(f"{base}/{ntrial}.zarr", config=cfg, seed=0,
                                     plant=Plant.IDEAL, ntrial=ntrial, chunk_size=50,
                                     specs=specs, signals=("force",), dtype="float32")
        engine.run_to_store(st, engine.RunSpec(cfg, 0, Plant.IDEAL, 1))
        peaks[ntrial] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    per_trial = sum(s.values_per_step() for s in specs.values()) * 8 * cfg.trial.nstep
    print(json.dumps({"peaks": peaks, "per_trial": per_trial}))
""")


def test_peak_memory_of_a_stored_run_does_not_grow_with_its_trials(tmp_path):
    result = subprocess.run([sys.executable, "-c", PEAK, str(tmp_path), *ARGS[1:]],
                            capture_output=True, text=True, check=True)
    run = json.loads(result.stdout)
    growth = run["peaks"]["2000"] - run["peaks"]["200"]
    # Holding all trials would add 1800 trials' arrays (1800 x 501 x 8 signals x 4 fingers x 8 B
    # = 231 MB: the runner makes them all, whatever is stored); a chunk of 50 is 6.4 MB
    # whatever the trial count, and the first run already paid for it. The bound, a quarter
    # of the unbounded growth (58 MB), is far above the allocator's noise (a few MB) and far
    # below what any per-trial accumulation would add.
    assert growth < 0.25 * 1800 * run["per_trial"], run
