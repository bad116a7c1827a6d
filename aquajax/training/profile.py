"""The compiled trainer's step read back: how many XLA:CPU kernels one step runs.

A step of a small batch costs about its kernel count times a few hundred nanoseconds of dispatch
(docs/performance.md), so ``aquajax-bench`` reports :func:`step_kernels` and
``tests/test_kernels.py`` holds each step to its documented count.
"""

from __future__ import annotations

import re

# The instructions of a compiled XLA:CPU program that launch no work of their own.
_NO_KERNEL = frozenset({"parameter", "get-tuple-element", "tuple", "constant", "bitcast"})


def _computations(hlo: str) -> dict[str, list[str]]:
    """The instructions of each computation of an HLO module's text (``compiled.as_text()``)."""
    comps, name = {}, None
    for line in hlo.splitlines():
        if line and not line.startswith((" ", "}", "HloModule")) and line.rstrip().endswith("{"):
            name = line.split()[1 if line.startswith("ENTRY") else 0].lstrip("%")
            comps[name] = []
        elif name is not None and line.startswith("  ") and " = " in line:
            comps[name].append(line)
    return comps


def _opcode(instruction: str) -> str:
    """The opcode of one instruction line, ``%name = TYPE opcode(operands), ...``."""
    rhs = instruction.split(" = ", 1)[1]
    if rhs.startswith("("):  # a tuple type: skip to its closing parenthesis
        depth = 0
        for i, char in enumerate(rhs):
            depth += {"(": 1, ")": -1}.get(char, 0)
            if depth == 0:
                rhs = rhs[i + 1:]
                break
    else:
        rhs = rhs.split(" ", 1)[1]
    return rhs.strip().split("(", 1)[0]


def step_kernels(hlo: str) -> dict[str, int]:
    """The kernels XLA:CPU runs for one step of the trainer: per opcode, the instructions of the
    step loop's body and condition (the ``while`` whose body holds the most instructions; the
    others are the draws' small loops) that launch work (fusions, copies, scatters, ...), and their
    ``total``. ``hlo``: the text of the compiled chunk (``jit(run_chunk).lower(...).compile().as_text()``)."""
    comps = _computations(hlo)
    loops = [re.search(r"condition=%?([\w.\-]+), body=%?([\w.\-]+)", line)
             for body in comps.values() for line in body if _opcode(line) == "while"]
    cond, body = max(((m.group(1), m.group(2)) for m in loops if m), key=lambda cb: len(comps[cb[1]]))
    counts: dict[str, int] = {}
    for line in comps[body] + comps[cond]:
        op = _opcode(line)
        if op not in _NO_KERNEL:
            counts[op] = counts.get(op, 0) + 1
    return {**dict(sorted(counts.items())), "total": sum(counts.values())}
