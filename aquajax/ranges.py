"""What a number may take: a predicate and the words that say it, for the schema and the learners.

    at_least(1, " (envs feeding one table)")   # ok(x): x >= 1; allowed: ">= 1 (envs feeding one table)"
    within(0, 1, "(]")                         # 0 < x <= 1; allowed: "(0, 1]"

The configuration's schema (:mod:`aquajax.config.schema`) and every learner's own settings
(:class:`aquajax.learners.base.Setting`) state their ranges with these, so an error reads the same
wherever the range is written (once).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple


class Rule(NamedTuple):
    """The values a number may take: a predicate and the text that says it."""

    ok: Callable[[Any], bool]
    allowed: str


def at_least(low: float, note: str = "") -> Rule:
    return Rule(lambda x: x >= low, f">= {low:g}{note}")


def above(low: float, note: str = "") -> Rule:
    return Rule(lambda x: x > low, f"> {low:g}{note}")


def within(low: float, high: float, ends: str = "[]", note: str = "") -> Rule:
    def ok(x):
        return (x >= low if ends[0] == "[" else x > low) and (x <= high if ends[1] == "]" else x < high)

    return Rule(ok, f"{ends[0]}{low:g}, {high:g}{ends[1]}{note}")
