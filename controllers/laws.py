"""The registry of laws: ``law.kind`` names one (`controllers.protocol`).

Adding a law is one new module defining its `protocol.Law`, and one
`register` line here (or, for a law defined elsewhere, e.g. in a test, a call
to `register` before the run).
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

from controllers import checks, law_central, law_consensus, law_independent
from controllers.protocol import Law

DEFAULT = "consensus"
"""The ``law.kind`` of a configuration that names none: the paper's law."""

LAWS: dict[str, Law] = {}
"""Every registered law, by its ``law.kind``."""


def register(law: Law) -> Law:
    """Make `law` runnable as ``law.kind = law.name`` (replacing a law of that name)."""
    LAWS[law.name] = law
    return law


register(law_consensus.LAW)
register(law_independent.LAW)
register(law_central.LAW)


@dataclasses.dataclass(frozen=True)
class LawConfig:
    """Which law closes the loop.

    Attributes:
      kind: a registered law (`LAWS`): "consensus" (default) the paper's law
        (model.md section 5); "independent" each finger tracks its share of
        the target with its own Kalman filter and LQR, knowing nothing of the
        others (the no-synergy null model); "central" one Kalman filter over
        all fingers and one LQR on the task variables (`controllers.law_central`).
    """

    SECTION: ClassVar[str] = "law"
    kind: str = DEFAULT

    def __post_init__(self):
        if self.kind not in LAWS:
            checks.fail("kind", f"one of {', '.join(LAWS)}", self.kind, section=self.SECTION)

    @property
    def law(self) -> Law:
        """The registered law of `kind`."""
        return LAWS[self.kind]
