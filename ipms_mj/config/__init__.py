"""Configuration: the sections each package owns, composed; TOML in and out; ``--set``.

Every number that model.md leaves open is a field of a frozen, self-checking
section, documented where it is defined: the law's (task, consensus, noise,
estimation) in `controllers.settings`, the analyses' in
`ipms_mj.analysis.settings`, the apparatus's in `ipms_mj.plants.params`, the
shares' in `controllers.shares`, and here the run's own (trial, agents,
recording). This module composes them (`_SECTIONS`, `Config`), checks what
spans sections, reads and writes TOML and parses ``--set``. Dotted keys
(``consensus.eta``) name ``section.field``; they are what ``ipms-mj config
show`` prints and what ``--set`` accepts. A bad value raises `ConfigError`
(`controllers.checks`) with one line naming the key, the allowed range and the
value.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
import sys
import tomllib
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from controllers import checks, feasible, graphs, task_space
from controllers.checks import CheckError, ConfigError
from controllers.law import LawParams
from controllers.laws import LawConfig
from controllers.protocol import Law
from controllers.settings import (
    ConsensusConfig,
    DesiredForm,
    Discretization,
    EstimationConfig,
    Graph,
    NoiseConfig,
    TaskConfig,
)
from controllers.shares import PAPER_SHARE_COVARIANCE, SHARE_SUM_TOLERANCE, SharesConfig
from ipms_mj.analysis.settings import AnalysisConfig
from ipms_mj.plants.params import ApparatusParams, Condition

__all__ = [
    "AgentsConfig", "AnalysisConfig", "ApparatusParams", "Config", "ConfigError",
    "ConsensusConfig", "DesiredForm", "Discretization", "EstimationConfig", "Graph",
    "NoiseConfig", "RecordingConfig", "SharesConfig", "TaskConfig", "TrialConfig", "from_dict",
    "from_toml", "law_of", "law_params", "load", "parse_set", "process_cov", "toml_value",
]


STEP_TOLERANCE = 1e-6
"""How far, in control steps, trial.duration_s may be from a whole number of steps
(decimal durations such as 0.1 s at 30 Hz are not exact in binary)."""

MAX_NSTEP = 10_000_000
"""Most samples a trial may have (trial.nstep; 1e7 is 2.8 h at 1 kHz), so that one trial fits
in memory: its law's gain table takes 16 B a step and its eight float64 signals 64 N B a
step, 2.6 GB for 4 agents at this limit."""


@dataclasses.dataclass(frozen=True)
class TrialConfig:
    """Duration and sample rate of a trial.

    Attributes:
      duration_s: trial length, s (model.md: 23 s). Samples are at
        t = 0, dt, ..., duration_s; it must be a whole number of control
        steps dt = 1 / control_rate_hz (within 1e-6 of a step), never rounded,
        of at most 9,999,999 steps (`MAX_NSTEP`: trial.nstep <= 1e7, 2.8 h at
        1 kHz, so that one trial fits in memory).
      control_rate_hz: the sensor, estimator and controller rate, Hz. The
        measurement variance R is a per-sample variance at this rate
        (model.md section 2); default 1 kHz, a common force-sensor rate.
    """

    SECTION: ClassVar[str] = "trial"
    duration_s: float = 23.0
    control_rate_hz: float = 1000.0

    def __post_init__(self):
        s, rate = self.SECTION, checks.positive("control_rate_hz", self.control_rate_hz,
                                                section=self.SECTION)
        at_rate = f"(trial.control_rate_hz = {rate:g})"
        if not (math.isfinite(self.duration_s) and self.duration_s >= 1.0 / rate):
            checks.fail("duration_s", f">= one control step ({1.0 / rate:g} s) {at_rate}",
                        self.duration_s, section=s)
        steps = self.duration_s * rate
        if not (math.isfinite(steps) and round(steps) < MAX_NSTEP):
            checks.fail("duration_s", f"at most {MAX_NSTEP - 1} control steps (trial.nstep <= "
                        f"{MAX_NSTEP}), i.e. <= {(MAX_NSTEP - 1) / rate:.10g} s {at_rate}",
                        self.duration_s, section=s)
        if abs(steps - round(steps)) > STEP_TOLERANCE:
            checks.fail("duration_s",
                        f"a whole number of control steps of {1.0 / rate:g} s {at_rate}, "
                        f"e.g. {math.floor(steps) / rate:g} "
                        f"or {math.ceil(steps) / rate:g}", self.duration_s, section=s)

    @property
    def dt_s(self) -> float:
        """Control period, s."""
        return 1.0 / self.control_rate_hz

    @property
    def nstep(self) -> int:
        """Number of samples, t = 0 .. duration_s inclusive."""
        return round(self.duration_s * self.control_rate_hz) + 1


@dataclasses.dataclass(frozen=True)
class AgentsConfig:
    """The agents (fingers).

    Attributes:
      names: one name per agent; N = len(names). Default: person A's index
        and middle finger, then person B's (the apparatus's pad order). The
        apparatus plant has exactly these four pads and refuses other names
        or another order; the ideal plant takes any N >= 2 distinct names.
    """

    SECTION: ClassVar[str] = "agents"
    names: tuple[str, ...] = ("a_index", "a_middle", "b_index", "b_middle")

    def __post_init__(self):
        if len(self.names) < 2:
            checks.fail("names", "at least 2 names", list(self.names), section=self.SECTION)
        if len(set(self.names)) != len(self.names) or not all(self.names):
            checks.fail("names", "distinct non-empty names", list(self.names),
                        section=self.SECTION)


@dataclasses.dataclass(frozen=True)
class RecordingConfig:
    """Rerun recordings.

    Attributes:
      display_rate_hz: rate of the 3D body transforms and force arrows in a
        recording, Hz (the time series keep every sample).
    """

    SECTION: ClassVar[str] = "recording"
    display_rate_hz: float = 100.0

    def __post_init__(self):
        checks.positive("display_rate_hz", self.display_rate_hz, section=self.SECTION)


_SECTIONS = {
    "trial": TrialConfig,
    "agents": AgentsConfig,
    "task": TaskConfig,
    "consensus": ConsensusConfig,
    "law": LawConfig,
    "noise": NoiseConfig,
    "estimation": EstimationConfig,
    "shares": SharesConfig,
    "analysis": AnalysisConfig,
    "apparatus": ApparatusParams,
    "recording": RecordingConfig,
}


@dataclasses.dataclass(frozen=True)
class Config:
    """The whole configuration of a run; cross-section checks in __post_init__."""

    trial: TrialConfig = TrialConfig()
    agents: AgentsConfig = AgentsConfig()
    task: TaskConfig = TaskConfig()
    consensus: ConsensusConfig = ConsensusConfig()
    law: LawConfig = LawConfig()
    noise: NoiseConfig = NoiseConfig()
    estimation: EstimationConfig = EstimationConfig()
    shares: SharesConfig = SharesConfig()
    analysis: AnalysisConfig = AnalysisConfig()
    apparatus: ApparatusParams = ApparatusParams()
    recording: RecordingConfig = RecordingConfig()

    def __post_init__(self):
        n = self.nagent
        if self.shares.fixed and len(self.shares.fixed) != n:
            checks.fail("fixed", f"{n} shares (one per agent)", list(self.shares.fixed),
                        section="shares")
        if np.shape(self.shares.covariance) != (n, n):
            if self.shares.covariance == PAPER_SHARE_COVARIANCE:
                raise ConfigError(
                    f"shares.covariance: the default is the paper's 4x4 C_m, for 4 agents; "
                    f"agents.names has {n}: set shares.covariance to a {n}x{n} symmetric "
                    "positive-definite matrix")
            checks.fail("covariance", f"a {n}x{n} matrix", self.shares.covariance,
                        section="shares")
        self._check_graph(n)

    def _check_graph(self, n: int) -> None:
        """The consensus graph against the number of agents `n`."""
        consensus = self.consensus
        if consensus.graph is Graph.ADJACENCY:
            adj = checks.matrix("adjacency", consensus.adjacency, (n, n), section="consensus")
            if not np.array_equal(adj, adj.T) or np.any(adj < 0) or np.any(np.diag(adj) != 0):
                checks.fail("adjacency", "symmetric, >= 0, with a zero diagonal",
                            consensus.adjacency, section="consensus")
        if consensus.graph is Graph.RING and n < 3:
            checks.fail("graph", "complete, path or star for N < 3", "ring", section="consensus")
        if not graphs.is_connected(self.adjacency()):
            checks.fail("adjacency", "a connected graph (the theorems need it)",
                        consensus.adjacency, section="consensus")
        if self.task.jacobian == task_space.FORCE_MOMENT and n != len(
                self.apparatus.pad_positions_m):
            checks.fail("jacobian", f"'total' or a file for {n} agents ('force_moment' takes "
                        "its lever arms from the apparatus's 4 pads)", self.task.jacobian,
                        section="task")
        problem = task_space.defect(self.task_jacobian(), n)
        if problem:
            checks.fail("jacobian", problem, self.task.jacobian, section="task")
        bad = feasible.defect(self.task_jacobian(), self.task_targets(), self.task.target_force_n,
                              np.array(self.shares.fixed), SHARE_SUM_TOLERANCE)
        if bad:
            section, key = bad[0].split(".") if "." in bad[0] else ("task", bad[0])
            got = self.shares.fixed if section == "shares" else self.task.targets
            checks.fail(key, bad[1], list(got), section=section)

    @property
    def nagent(self) -> int:
        """Number of agents N."""
        return len(self.agents.names)

    def check_analysis(self) -> None:
        """Fail unless the ``analysis`` section can run on trials of the ``trial`` section.

        Raises:
          ConfigError: naming the key, the allowed range and the value
          (`AnalysisConfig.check_trials`).
        """
        self.analysis.check_trials(duration_s=self.trial.duration_s,
                                   control_rate_hz=self.trial.control_rate_hz)

    def task_jacobian(self) -> np.ndarray:
        """(k, N) task Jacobian J of `task.jacobian` (checked in __post_init__)."""
        name = self.task.jacobian
        if name == task_space.TOTAL:
            return task_space.total(self.nagent)
        if name == task_space.FORCE_MOMENT:
            return task_space.force_moment(np.array(self.apparatus.pad_positions_m))
        return _read_matrix(Path(name))

    def task_targets(self) -> np.ndarray:
        """(k,) targets r_t of the task variables (`task.targets`, or their default)."""
        if self.task.targets:
            return np.array(self.task.targets, dtype=float)
        return task_space.default_targets(self.task_jacobian(), self.task.jacobian,
                                          self.task.target_force_n)

    def share_constraints(self) -> feasible.ShareConstraints | None:
        """The shares consistent with the task targets; None for J = 1^T (any s summing to 1)."""
        cons = feasible.constraints(self.task_jacobian(), self.task_targets(),
                                    self.task.target_force_n)
        return None if cons is None or cons.only_sum else cons

    def moment_is_a_task(self) -> bool:
        """Whether the moment about the fulcrum is a task: MOVING, or the force_moment law."""
        return (self.apparatus.condition is Condition.MOVING
                or self.task.jacobian == task_space.FORCE_MOMENT)

    def beam_feedback(self) -> bool:
        """Whether the agents see the beam: task.beam_feedback, "force_moment", MOVING."""
        return (self.task.beam_feedback and self.task.jacobian == task_space.FORCE_MOMENT
                and self.apparatus.condition is Condition.MOVING)

    def adjacency(self) -> np.ndarray:
        """(N, N) adjacency matrix of the interaction graph."""
        return self.consensus.adjacency_matrix(self.nagent)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Plain nested dict (enums as their values, tuples as lists)."""
        return {name: {f.name: _plain(getattr(getattr(self, name), f.name))
                       for f in dataclasses.fields(getattr(self, name))}
                for name in _SECTIONS}

    def to_toml(self) -> str:
        """TOML text that `from_toml` reads back to an equal Config."""
        lines = []
        for section, values in self.to_dict().items():
            lines.append(f"[{section}]")
            lines.extend(f"{key} = {toml_value(value)}" for key, value in values.items())
            lines.append("")
        return "\n".join(lines)


def process_cov(config: Config) -> np.ndarray:
    """Per-step process-noise covariance Q_d (2, 2) on [force, rate] of `config`."""
    return config.noise.process_cov(config.trial.dt_s)


def law_of(config: Config) -> tuple[Law, Any]:
    """The law `config` names (``law.kind``) and its settings (their defaults)."""
    law = config.law.law
    return law, law.settings()


@functools.lru_cache(maxsize=16)
def law_params(config: Config) -> LawParams:
    """The law of `config` (cached: the gain recursion is run once per config)."""
    task = config.task
    a_d, b_d = task.desired_matrices()
    beam = (dict(row=1, kp=task.beam_kp_n_m_per_rad, kd=task.beam_kd_n_m_s_per_rad,
                 angle_sd_rad=task.beam_angle_noise_rad, rate_sd_rad_s=task.beam_rate_noise_rad_s,
                 observer_intensity=(task.beam_observer_intensity_n2_m2_per_s
                                     if task.beam_observer else None))
            if config.beam_feedback() else None)
    return LawParams.build(
        dt_s=config.trial.dt_s, nstep=config.trial.nstep, a_d=a_d, b_d=b_d,
        q_task=np.array(task.q_task), target_force_n=task.target_force_n,
        eta=config.consensus.eta, adjacency=config.adjacency(), q_d=process_cov(config),
        measurement_var=config.noise.measurement_var, p0=np.array(config.estimation.p0),
        jacobian=config.task_jacobian(), targets=config.task_targets(),
        moment_bandwidth_ratio=task.moment_bandwidth_ratio, beam=beam)


def _read_matrix(path: Path) -> np.ndarray:
    """A 2-D float matrix from a .npy or a comma/blank separated text file."""
    try:
        if path.suffix == ".npy":
            mat = np.load(path, allow_pickle=False)
        else:
            text = path.read_text(encoding="utf-8")
            mat = np.loadtxt(text.splitlines(), delimiter="," if "," in text else None, ndmin=2)
        return np.asarray(mat, dtype=float)
    except (OSError, ValueError, UnicodeDecodeError) as err:
        raise ConfigError(f"task.jacobian: cannot read a matrix from {path}: {err}") from None


def _plain(value: Any) -> Any:
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def toml_value(value: Any) -> str:
    """`value` (a plain value of `Config.to_dict`) as TOML text."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("nan" if math.isnan(value) else
                                                         ("inf" if value > 0 else "-inf"))
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")


def _convert(hint: Any, value: Any) -> Any:
    """`value` as type `hint` (a scalar, an enum or a tuple of them, nested).

    Raises:
      TypeError: for a value of another type or nesting.
      ValueError: for a string that is no member of an enum `hint`.
    """
    if typing.get_origin(hint) is tuple:
        if not isinstance(value, (list, tuple)):
            raise TypeError
        inner = typing.get_args(hint)[0]
        return tuple(_convert(inner, v) for v in value)
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        return hint(value)
    allowed = {bool: (bool,), int: (int,), float: (int, float), str: (str,)}[hint]
    if not isinstance(value, allowed) or (hint is not bool and isinstance(value, bool)):
        raise TypeError
    return float(value) if hint is float else value


def _coerce(section: str, name: str, hint: Any, value: Any) -> Any:
    """Convert a TOML/--set value to the field's type, or fail naming the key."""
    try:
        return _convert(hint, value)
    except TypeError:
        checks.fail(name, f"of type {_type_name(hint)}", value, section=section)
    except ValueError:
        allowed = ", ".join(repr(m.value) for m in hint)
        checks.fail(name, f"one of {allowed}", value, section=section)


def _type_name(hint: Any) -> str:
    if typing.get_origin(hint) is tuple:
        return f"list of {_type_name(typing.get_args(hint)[0])}"
    return getattr(hint, "__name__", str(hint))


def from_dict(data: Mapping[str, Mapping[str, Any]], base: Config | None = None) -> Config:
    """Apply nested overrides `data` on `base` (defaults if None) and validate.

    Raises:
      ConfigError: for an unknown section or key, a value of the wrong type,
        or a value out of range.
    """
    base = base or Config()
    sections = {}
    for section, cls in _SECTIONS.items():
        current = getattr(base, section)
        overrides = dict(data.get(section, {}))
        hints = typing.get_type_hints(cls, globalns=vars(sys.modules[cls.__module__]))
        names = [f.name for f in dataclasses.fields(cls)]
        for key in overrides:
            if key not in names:
                raise ConfigError(f"{section}.{key}: unknown key; {section} has "
                                  + ", ".join(names))
        values = {k: _coerce(section, k, hints[k], v) for k, v in overrides.items()}
        try:
            sections[section] = dataclasses.replace(current, **values)
        except CheckError as err:  # a type used outside a config names the bare field
            raise err.within(section) from None
    for section in data:
        if section not in _SECTIONS:
            raise ConfigError(f"{section}: unknown section; sections are "
                              + ", ".join(_SECTIONS))
    return Config(**sections)


def from_toml(text: str, base: Config | None = None, *, source: str = "<toml>") -> Config:
    """Read TOML overrides on `base`. Errors name `source`."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{source}: not valid TOML: {err}") from None
    for section, values in data.items():
        if not isinstance(values, dict):
            raise ConfigError(f"{source}: {section}: expected a [section] table, got {values!r}")
    return from_dict(data, base)


def load(path: str | Path, base: Config | None = None) -> Config:
    """Read a TOML config file (overrides on `base`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError(f"{path}: cannot read config: {err.strerror}") from None
    except UnicodeDecodeError as err:
        raise ConfigError(f"{path}: not a TOML file: TOML is UTF-8 text, byte {err.start} "
                          f"is {err.object[err.start:err.start + 1]!r}") from None
    return from_toml(text, base, source=str(path))


def parse_set(assignments: list[str]) -> dict[str, dict[str, Any]]:
    """Parse ``KEY=VALUE`` strings into nested overrides.

    VALUE is read as a TOML value (``7.41``, ``true``, ``[0.3, 0.2, 0.2, 0.3]``,
    ``"ring"``); a bare word that is not TOML is taken as a string (``ring``).

    Raises:
      ConfigError: if an assignment has no ``=`` or its key is not ``section.field``.
    """
    out: dict[str, dict[str, Any]] = {}
    for item in assignments:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or key.count(".") != 1:
            raise ConfigError(f"--set {item!r}: expected section.key=value, e.g. consensus.eta=6")
        section, name = key.split(".")
        try:
            value = tomllib.loads(f"v = {raw.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw.strip()
        out.setdefault(section, {})[name] = value
    return out
