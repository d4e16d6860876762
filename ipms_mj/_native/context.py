"""The apparatus callback's context, declared once: a C struct of named fields.

One `Context` per batch holds what the compiled control callback reads and
writes: sizes, parameters, and the addresses of the arrays it works on. It is
a numpy structured scalar (`Struct`), so Python sets its fields by name and
the compiled code reads the same bytes by name (``ctx.nstep``) through
`record`. Per-trial arrays are trial-major (ntrial, ...), records
(ntrial, nstep, ...), all C-contiguous.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types
from numba.extending import intrinsic

_FIELDS = (  # (name, kind, meaning): `Struct`
    ("nstep", "i", "control samples per trial"),
    ("ntrial", "i", "trials (simulations) of the batch"),
    ("nagent", "i", "fingers N"),
    ("nq", "i", "model.nq"),
    ("nu", "i", "model.nu"),
    ("nsensordata", "i", "model.nsensordata"),
    ("nsub", "i", "physics steps per control period"),
    ("first_k", "i", "first sample of the current Batch call (its sensors are in `sensors`)"),
    ("block_start", "i", "first sample of the current block"),
    ("block_len", "i", "samples in the current block"),
    ("current_sensors", "i", "1: recompute the acceleration stage at t_k"),
    ("beam_adr", "i", "sensordata index of the beam angle"),
    ("max_lost", "i", "samples a pad may read no force before its trial fails"),
    ("noisy", "i", "1: draw each sample's noise from `generators`"),
    ("beam_feedback", "i", "1: the plant measures the beam's angle and rate for the law"),
    ("nsig", "i", "signals the law writes (`protocol.Built.signals`)"),
    ("nout", "i", "values the law writes per step (the signals' widths summed)"),
    ("nstate", "i", "per-trial state of the law"),
    ("beam_measured", "a", "(ntrial, 2) scratch: the measured beam angle (rad) and rate (rad/s)"),
    ("held", "i", "bit i: callback.RECORDS[i] is held for every sample (else one row a trial)"),
    ("nconst", "i", "size of the law's const"),
    ("law_const", "a", "(m,) the law's `protocol.Built.const`"),
    ("law_state", "a", "(ntrial, nstate) each trial's law state"),
    ("law_out", "a", "(ntrial, nout) scratch: the law's signals at the current sample"),
    ("law_records", "n", "(nsig,) address of each signal's (ntrial, nstep, width) record, or 0"),
    ("law_widths", "n", "(nsig,) each signal's width"),
    ("beam_dof", "i", "qvel index of the beam hinge"),
    ("dt_s", "f", "control period, s"),
    ("timestep_s", "f", "physics timestep, s"),
    ("preload_n", "f", "actuator preload p, N"),
    ("contact_eps_n", "f", "a pad force at or below this is no contact, N"),
    ("scale", "a", "(4,) noise scale (c00, c10, c11, sd), `streams.Noise.scale`"),
    ("beam_scale", "a", "(2,) SD of the measured beam angle (rad) and rate (rad/s) noise"),
    ("beam_generators", "n", "(ntrial, ziggurat.NADDRESSES) beam-noise generators"),
    ("tare", "a", "(ntrial, N) pad forces at t = 0, N"),
    ("command", "a", "(ntrial, 2, N) force command state [force (N), rate (N/s)]"),
    ("generators", "n", "(ntrial, ziggurat.NADDRESSES) noise generators (`Noise.lent`)"),
    ("noise", "a", "(ntrial, 3, N) current sample's noise [w_force, w_rate, v]"),
    ("sensors", "a", "(ntrial, nsensordata) the batch's bound sensordata"),
    ("pad_adr", "n", "(N,) sensordata index of each pad's force"),
    ("act_id", "n", "(N,) actuator of each finger"),
    ("next_k", "n", "(ntrial,) next sample of each trial"),
    ("last_contact", "n", "(ntrial, N) last sample each pad read a force"),
    ("fail_step", "n", "(ntrial,) sample at which each trial failed, or -1"),
    ("fail_cause", "n", "(ntrial,) NONFINITE, or the finger that lost contact"),
    ("acceleration_stage", "n", "(4,) addresses of the acceleration stage's functions"),
    ("measured", "a", "(ntrial, nstep, N) out: measured force, N"),
    ("u", "a", "(ntrial, nstep, N) out: command, N/s^2"),
    ("contact_force", "a", "(ntrial, nstep, N) out: pad force, N"),
    ("force", "a", "(ntrial, nstep, N) out: tared pad force, N"),
    ("actuator_force", "a", "(ntrial, nstep, N) out: force command, N"),
    ("rate", "a", "(ntrial, nstep, N) out: rate of the force command, N/s"),
    ("beam_angle", "a", "(ntrial, nstep) out: beam angle, rad"),
    ("qpos", "a", "(ntrial, nstep, nq) out: joint positions"),
)

_ARRAY_DTYPES = {"a": np.float64, "n": np.int64}


class Struct:
    """A C struct of 8-byte named fields, declared once as (name, kind, meaning) triples.

    Kinds: "i" an int64 value, "f" a float64 value, "a" the address of a
    float64 array, "n" that of an int64 array.

    Attributes:
      dtype: the struct's numpy structured dtype (its C layout).
      read: a compiled function, inlined into its caller: the struct at an
        integer address, whose fields compiled code reads and writes by name.
    """

    def __init__(self, fields: tuple[tuple[str, str, str], ...]):
        """The struct of `fields`, in their order."""
        self.kinds = {name: kind for name, kind, _ in fields}
        self.dtype = np.dtype([(name, np.float64 if kind == "f" else np.int64)
                               for name, kind, _ in fields])
        self.read = _reader(self.dtype)


def _reader(dtype: np.dtype):  # noqa: ANN202 (a numba dispatcher)
    """The compiled `Struct.read` of `dtype`."""
    record_type = numba.from_dtype(dtype)

    @intrinsic
    def pointer(typingctx, address):  # noqa: ARG001 (numba's signature)
        def codegen(context, builder, signature, args):  # noqa: ARG001
            return builder.inttoptr(args[0], context.get_value_type(signature.return_type))
        return types.CPointer(record_type)(types.int64), codegen

    @numba.njit(inline="always")
    def read(address):
        return numba.carray(pointer(address), 1)[0]

    return read


CALLBACK = Struct(_FIELDS)
"""The apparatus callback's context."""

record = CALLBACK.read
"""The callback's context at an address (compiled)."""


class Context:
    """A struct's instance, and the arrays its address fields point to (kept alive)."""

    def __init__(self, struct: Struct = CALLBACK):
        """All fields zero."""
        self._kinds = struct.kinds
        self._record = np.zeros(1, dtype=struct.dtype)
        self._arrays: dict[str, np.ndarray] = {}

    @property
    def address(self) -> int:
        """Address of the struct, for the simulations' userdata."""
        return self._record.ctypes.data

    def __getitem__(self, name: str) -> int | float:
        """A value field."""
        return self._record[name][0].item()

    def set(self, **values: float) -> None:
        """Value fields, by name."""
        for name, value in values.items():
            if self._kinds[name] not in "if":
                raise ValueError(f"context field {name!r} holds an array: use point()")
            self._record[name] = value

    def point(self, **arrays: np.ndarray) -> None:
        """Address fields, by name: each array C-contiguous of the field's dtype, kept alive."""
        for name, array in arrays.items():
            if self._kinds[name] not in _ARRAY_DTYPES:
                raise ValueError(f"context field {name!r} holds a value: use set()")
            dtype = _ARRAY_DTYPES[self._kinds[name]]
            if array.dtype != dtype or not array.flags.c_contiguous:
                raise ValueError(f"context field {name!r}: needs a C-contiguous {dtype} array, "
                                 f"got {array.dtype} with strides {array.strides}")
            self._arrays[name] = array
            self._record[name] = array.ctypes.data

    def keep(self, arrays: object) -> None:
        """Keep `arrays` alive with the struct (arrays it reaches by addresses in other arrays)."""
        self._kept = arrays

    def array(self, name: str) -> np.ndarray:
        """The array an address field points to."""
        return self._arrays[name]
