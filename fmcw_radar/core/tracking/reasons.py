"""Why a track output is invalid: the test that failed, its measured value and its limit.

Every invalid :class:`~fmcw_radar.core.tracking.output.TrackOutput` carries an
:class:`InvalidReason` (``output.failure``) and its text (``output.reason``), for example
``trajectory SNR 8.31 dB below the minimum 12 dB`` or ``arc sagitta 99.6 noise widths below
the minimum 100 (arc 5.71 rad)``. :class:`ReasonTally` counts frames per test with the
minimum, median and maximum of the measured values, for summaries and diagnostics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

Side = Literal['below', 'above', '']

#: Most measured values kept per test for the median (count, minimum and maximum stay exact).
MAX_TALLY_VALUES = 100_000


def _number(value: float, other: float | None = None) -> str:
    """Four significant digits; more when needed to tell ``value`` from ``other``."""
    for digits in range(4, 12):
        text = f'{value:.{digits}g}'
        if other is None or value == other or text != f'{other:.{digits}g}':
            return text
    return text


@dataclass(frozen=True)
class InvalidReason:
    """One failed validity test.

    Attributes
    ----------
    test : str
        Name of the test (``trajectory SNR``, ``ellipse residual``, ``arc span``, ...).
    value : float
        Measured value, in ``unit`` (NaN for a test without a figure, e.g. a failed fit).
    limit : float
        The threshold it was compared with, in ``unit``.
    side : {'below', 'above', ''}
        Which side of the limit the value fell on: ``below`` a minimum, ``above`` a maximum;
        '' for a test without a threshold.
    unit : str
        Unit of ``value`` and ``limit`` ('' for plain numbers).
    detail : str
        More context (another figure, or the error of a failed fit).
    """

    test: str
    value: float = math.nan
    limit: float = math.nan
    side: Side = ''
    unit: str = ''
    detail: str = ''

    def __str__(self) -> str:
        if not self.side:
            return f'{self.test}: {self.detail}' if self.detail else self.test
        unit = f' {self.unit}' if self.unit else ''
        bound = 'minimum' if self.side == 'below' else 'maximum'
        text = (f'{self.test} {_number(self.value, self.limit)}{unit} {self.side} the {bound} '
                f'{_number(self.limit)}{unit}')
        return f'{text} ({self.detail})' if self.detail else text


def below(test: str, value: float, minimum: float, unit: str = '',
          detail: str = '') -> InvalidReason | None:
    """The reason when ``value`` is not at least ``minimum`` (NaN fails), else None."""
    if value >= minimum:
        return None
    return InvalidReason(test, float(value), float(minimum), 'below', unit, detail)


def above(test: str, value: float, maximum: float, unit: str = '',
          detail: str = '') -> InvalidReason | None:
    """The reason when ``value`` is not at most ``maximum`` (NaN fails), else None."""
    if value <= maximum:
        return None
    return InvalidReason(test, float(value), float(maximum), 'above', unit, detail)


@dataclass
class _Entry:
    reason: InvalidReason
    count: int = 0
    minimum: float = math.inf
    maximum: float = -math.inf
    values: list[float] = field(default_factory=list)


@dataclass(frozen=True)
class ReasonSummary:
    """Frames that failed one test, with the spread of the measured values.

    Attributes
    ----------
    test : str
    count : int
        Frames that failed it.
    minimum, median, maximum : float
        Of the measured values (NaN for a test without a figure).
    limit : float
    side, unit : str
    example : str
        The text of the latest such reason.
    """

    test: str
    count: int
    minimum: float
    median: float
    maximum: float
    limit: float
    side: str
    unit: str
    example: str

    def __str__(self) -> str:
        if not self.side or not math.isfinite(self.median):
            return f'{self.count} x "{self.example}"'
        unit = f' {self.unit}' if self.unit else ''
        bound = 'minimum' if self.side == 'below' else 'maximum'
        return (f'{self.count} x {self.test} {self.side} the {bound} {_number(self.limit)}{unit}'
                f' (min {_number(self.minimum)}, median {_number(self.median)}, max '
                f'{_number(self.maximum)}{unit})')


class ReasonTally:
    """Count invalid frames per failed test, with min, median and max of the measured values.

    A test's limit is that of its latest frame (the limits are parameters and rarely change).
    """

    def __init__(self) -> None:
        self._entries: dict[str, _Entry] = {}
        self.frames = 0

    def add(self, reason: InvalidReason) -> None:
        """Count one invalid frame."""
        self.frames += 1
        key = reason.test if reason.side else str(reason)
        entry = self._entries.setdefault(key, _Entry(reason))
        entry.reason = reason
        entry.count += 1
        if math.isfinite(reason.value):
            entry.minimum = min(entry.minimum, reason.value)
            entry.maximum = max(entry.maximum, reason.value)
            if len(entry.values) < MAX_TALLY_VALUES:
                entry.values.append(reason.value)

    def summaries(self) -> list[ReasonSummary]:
        """One per test, most frequent first."""
        rows = []
        for entry in self._entries.values():
            reason = entry.reason
            finite = bool(entry.values)
            rows.append(ReasonSummary(
                reason.test, entry.count, entry.minimum if finite else math.nan,
                float(np.median(entry.values)) if finite else math.nan,
                entry.maximum if finite else math.nan, reason.limit, reason.side, reason.unit,
                str(reason)))
        return sorted(rows, key=lambda row: -row.count)

    def describe(self) -> str:
        """All tests in one line, most frequent first ('' when nothing failed)."""
        return '; '.join(str(row) for row in self.summaries())


__all__ = ['InvalidReason', 'ReasonSummary', 'ReasonTally', 'above', 'below']
