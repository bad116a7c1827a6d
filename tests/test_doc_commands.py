"""Every command line the README and docs/ show parses and passes its checks as written.

Each line (in a code block, or in backticks) that starts with ``aquajax-<command>`` (or
``.venv/bin/aquajax-<command>``, or ``make run ARGS="..."``) goes through that command's own
parser and the checks it makes before any work: ``aquajax-train``'s are the schema's
(:func:`aquajax.config.check_command_line`), the run-directory commands' those of their
settings. A documented example whose key was renamed, or whose syntax a command no longer
takes, fails here rather than in a reader's shell. The e2e tier runs the commands themselves.
"""

import re
import shlex
from pathlib import Path

import pytest

from aquajax import config
from aquajax.commands import advise, calibrate, farms, leaderboard, robustness, study
from aquajax.farm import calibrate as calibration
from aquajax.farm import seasons

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
COMMAND = re.compile(r"(?:\.venv/bin/)?(aquajax-[a-z]+)\b(.*)")


def _lines(text: str):
    """Command lines of a page: indented or fenced code lines and backticked spans, continuations joined."""
    joined = re.sub(r"\\\n\s*", " ", text)
    for line in joined.splitlines():
        if line.startswith("    ") or line.strip().startswith("aquajax-"):
            yield line.strip()
    yield from re.findall(r"`([^`\n]*aquajax-[a-z]+[^`\n]*)`", joined)
    for args in re.findall(r'make run ARGS="([^"]*)"', joined):
        yield f"aquajax-train {args}"


def _synopsis(arg: str) -> bool:
    """An argument of a usage synopsis, not of a command line: ``[optional]``, ``a|b``, ``...``,
    ``*`` or an upper-case placeholder such as ``PRESET``."""
    value = arg.split("=", 1)[-1]
    placeholder = arg.isupper() and "=" not in arg and len(arg) > 3
    return arg.startswith("[") or arg.endswith("=") or "|" in value or "..." in arg or "*" in arg or placeholder


def documented() -> list[tuple[str, str, list[str]]]:
    found = []
    for page in PAGES:
        for line in _lines(page.read_text()):
            m = COMMAND.match(line)
            if not m:
                continue
            text = m.group(2).split(" #")[0].strip()
            try:
                args = shlex.split(text)
            except ValueError:
                continue  # prose with a lone quote, not a command line
            if args and not any(map(_synopsis, args)):  # a bare name is a mention in prose
                found.append((page.name, m.group(1), args))
    return sorted(set((p, c, tuple(a)) for p, c, a in found))


DOCUMENTED = documented()


def check(command: str, args: list[str]) -> None:
    """Run ``command``'s parsing and pre-work checks on ``args``."""
    if command == "aquajax-train":
        if "--help" not in args and "--hydra-help" not in args:
            config.check_command_line(args)
    elif command == "aquajax-study":
        study.parse(args)
    elif command == "aquajax-robustness":
        _, chosen = robustness.parse(args)
        config.scenario(chosen.scenario_name, chosen.scenario)
    elif command == "aquajax-advise":
        advise.parse(args)
    elif command == "aquajax-farms":
        _, name, fields, options = farms.parse(args)
        config.scenario(name, fields)
        seasons.check(options)
    elif command == "aquajax-calibrate":
        _, options, _ = calibrate.parse(args)
        calibration.check(options)
    elif command == "aquajax-leaderboard":
        leaderboard.check(leaderboard.parse(args))
    elif command in ("aquajax-report", "aquajax-bench"):
        assert args == [] or not args[0].startswith("-") or args[0] in ("--case", "--all", "--json", "--help")
    else:
        raise AssertionError(f"unknown command {command}")


def test_the_docs_show_every_command():
    assert {c for _, c, _ in DOCUMENTED} >= {"aquajax-train", "aquajax-study", "aquajax-robustness",
                                            "aquajax-advise", "aquajax-farms", "aquajax-calibrate"}
    assert len(DOCUMENTED) > 40


@pytest.mark.parametrize("page, command, args", DOCUMENTED, ids=lambda x: x if isinstance(x, str) else " ".join(x))
def test_a_documented_command_line_passes_its_checks(page, command, args):
    try:
        check(command, list(args))
    except SystemExit as err:  # argparse's refusal
        raise AssertionError(f"{page}: {command} {' '.join(args)}: argparse refused it ({err})") from None
    except ValueError as err:
        raise AssertionError(f"{page}: {command} {' '.join(args)}: {err}") from None
