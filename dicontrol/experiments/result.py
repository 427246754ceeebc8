"""What one run of an experiment gives back: the same frozen value to `dic experiment`, `dic report` and
`dic study`.

Every experiment's ``run_*`` returns an ExperimentResult (or a subclass with the time series it computed
from, such as the step response's): ``passed``, the experiment's own acceptance against this project's
targets; ``summary()``, the lines the command prints (the experiments print nothing of their results: the
command does); and ``fields``, exactly what the experiment writes to its results.json. Reading a field is
``result["K_desired"]`` as before (the value is a read-only mapping of the fields), so the report and the
results files keep their fields.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any


@dataclass(frozen=True)
class ExperimentResult(Mapping[str, Any]):
    """One experiment run.

    Attributes:
        experiment: Its name, as `dic experiment` spells it.
        fields: What its results.json holds (read-only).
        passed: Whether it met its acceptance (this project's targets; a sweep that judges nothing: True).
        lines: The summary, one line each.
    """

    experiment: str
    fields: Mapping[str, Any]
    passed: bool
    lines: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.fields, MappingProxyType):
            object.__setattr__(self, "fields", MappingProxyType(dict(self.fields)))

    def summary(self) -> str:
        return "\n".join(self.lines)

    def to_dict(self) -> dict[str, Any]:
        """The fields as a plain dict (for JSON)."""
        return dict(self.fields)

    def __getitem__(self, key: str) -> Any:
        return self.fields[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self.fields)

    def __len__(self) -> int:
        return len(self.fields)

    # A dataclass is unhashable by default once eq is generated; a result is a value, compared by its fields.
    __hash__ = None  # type: ignore[assignment]


def fields_of(result: Mapping[str, Any]) -> dict[str, Any]:
    """A plain dict of an experiment's result, whether an ExperimentResult or the dict of a part of one."""
    return result.to_dict() if isinstance(result, ExperimentResult) else dict(result)
