"""The settings of the commands that read a run directory or records (advise, calibrate, farms,
robustness): one declaration per command, typed and checked by the schema's validator, and the
command's ``--help`` made from it.

A command declares its settings as a dataclass of :func:`option` fields; :func:`parse` reads the
command line's ``key=value`` words into it::

    @dataclasses.dataclass(frozen=True)
    class Settings:
        cages: int = option(4096, at_least(1), "disturbed cages the policies are rolled out on")
        band: float = option(0.05, within(0, 1, "()"), "the shield's band", key="shield.band")

    chosen = settings.parse(Settings, ["cages=64", "shield.band=0.1"])   # Settings(cages=64, band=0.1)

A value is read as ``aquajax-train`` reads one (Hydra's override grammar: ``64``, ``0.1``,
``true``, ``null``, ``[h,kmin]``; a list may also be written ``h,kmin``) and checked as the schema
checks a key (:func:`aquajax.config.schema.check_value`), so the errors read the same: one
``ValueError`` line naming the key as typed, the value and what is allowed; a misspelt key gets
the nearest one ("did you mean"). A field declared with ``entries=<dataclass>`` takes
``key.FIELD=V`` for each field of that dataclass (``disturbance.h_rel_sd=0.2``).
"""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Sequence
from typing import Any, get_origin, get_type_hints

from aquajax.config import schema
from aquajax.ranges import Rule

REQUIRED = dataclasses.MISSING


def option(default: Any, rule: Rule | None = None, help: str = "", *, key: str | None = None,
           choices: Sequence[str] | None = None, entries: type | None = None):
    """A command's setting: its default (:data:`REQUIRED`: none, it must be given), range or
    ``choices`` (for a list: of each entry), the words ``--help`` gives it, the key as typed where
    it is not the field's name (``shield.band``), ``entries``: a dataclass whose fields it maps
    (typed ``key.FIELD=V``)."""
    f = schema.setting(None, rule, choices=choices)
    meta = {**f.metadata, "help": help, "key": key, "entries": entries}
    if default is REQUIRED:
        return dataclasses.field(metadata=meta)
    if isinstance(default, (list, dict)):
        return dataclasses.field(default_factory=lambda: type(default)(default), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def _typed_key(f: dataclasses.Field) -> str:
    """The key as typed: ``shield.band``; ``disturbance.*`` for the entries of ``disturbance``."""
    key = f.metadata.get("key") or f.name
    return f"{key}.*" if f.metadata.get("entries") else key


def _fields(cls: type) -> dict[str, tuple[dataclasses.Field, Any]]:
    """Key as typed -> (field, type) of every setting of ``cls``."""
    hints = get_type_hints(cls)
    return {_typed_key(f): (f, hints[f.name]) for f in dataclasses.fields(cls)}


def _value(item: str) -> tuple[str, Any]:
    """(key, value) of one ``key=value`` word, the value read by Hydra's override grammar (a
    comma-separated choice is its list); a value the grammar refuses is kept as written."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    key, sep, text = item.partition("=")
    if not sep or not key:
        raise ValueError(f"setting {item!r} must be key=value")
    try:
        override = OverridesParser.create().parse_override(f"x={text}")
    except HydraException:
        return key, text
    if override.is_sweep_override():
        return key, list(override.sweep_string_iterator()) if override.is_choice_sweep() else text
    return key, override.value()


def _unknown(key: str, known: dict) -> ValueError:
    typed = [k.replace(".*", ".<field>") for k in known]
    near = difflib.get_close_matches(key, [k for k in known if not k.endswith(".*")], n=1)
    hint = f"did you mean {near[0]}? " if near else ""
    return ValueError(f"unknown setting {key!r}; {hint}allowed: {', '.join(typed)}")


def _entry(key: str, value: Any, cls: type, prefix: str) -> tuple[str, Any]:
    """(field name, checked value) of ``prefix.FIELD=value``, FIELD a field of the dataclass ``cls``."""
    name = key[len(prefix) + 1:]
    known = _fields(cls)
    if name not in known or name == "name":
        raise _unknown(key, {f"{prefix}.{k}": v for k, v in known.items() if k != "name"})
    f, tp = known[name]
    return name, schema.check_value(key, f, tp, value, {})


def _checked(key: str, f: dataclasses.Field, tp: Any, value: Any) -> Any:
    """One value typed and checked; a list setting also takes one entry, and its choices apply
    to each entry (at least one)."""
    inner, optional = schema._optional(tp)
    if value is None and optional:
        return None
    if get_origin(inner) not in (list, tuple):
        return schema.check_value(key, f, schema.Number if inner is float else tp, value, {})
    entries = list(value) if isinstance(value, (list, tuple)) else [value]
    choices = f.metadata.get("choices")
    if choices is not None and (not entries or any(v not in choices for v in entries)):
        raise ValueError(f"{key}={entries!r} must list one or more of {list(choices)}")
    return tuple(schema.check_value(key, dataclasses.field(), str, v, {}) for v in entries)


def parse(cls: type, items: Sequence[str], example: str = ""):
    """``cls`` (a dataclass of :func:`option` fields) from ``key=value`` words, each typed and
    checked, the rest at their defaults; ValueError (one line) on a bad word or a missing
    required setting (``example`` is appended to that message)."""
    known = _fields(cls)
    given: dict[str, Any] = {}
    for item in items:
        key, value = _value(item)
        if key in known:
            f, tp = known[key]
            given[f.name] = _checked(key, f, tp, value)
            continue
        prefix = key.rsplit(".", 1)[0]
        f, _ = known.get(f"{prefix}.*", (None, None))
        if "." not in key or f is None:
            raise _unknown(key, known)
        name, checked = _entry(key, value, f.metadata["entries"], prefix)
        given.setdefault(f.name, {})[name] = checked
    missing = [k for k, (f, _) in known.items() if f.name not in given and f.default is REQUIRED
               and f.default_factory is REQUIRED]
    if missing:
        raise ValueError(f"{missing[0]}= is required{f' ({example})' if example else ''}")
    return cls(**given)


def _shown(f: dataclasses.Field) -> str:
    if f.default is REQUIRED and f.default_factory is REQUIRED:
        return "(required)"
    value = f.default_factory() if f.default is REQUIRED else f.default
    if isinstance(value, (list, tuple)):
        return f"[{','.join(map(str, value))}]"
    return {None: "null", True: "true", False: "false"}.get(value, str(value)) if not isinstance(value, float) \
        else f"{value:g}"


def help_text(cls: type) -> str:
    """The settings of ``cls`` for ``--help``: each key, its default, what it means and allows."""
    lines = ["settings (key=value; a list as [a,b] or a,b):"]
    for key, (f, _) in _fields(cls).items():
        allowed = f.metadata["rule"].allowed if "rule" in f.metadata else (
            ", ".join(f.metadata["choices"]) if "choices" in f.metadata else "")
        typed = key.replace(".*", ".<field>")
        if f.metadata.get("entries"):
            allowed = ", ".join(n for n in _fields(f.metadata["entries"]) if n != "name")
            default = "(none)"
        else:
            default = _shown(f)
        lines.append(f"  {typed}={default}")
        lines.append(f"      {f.metadata['help']}{f'; allowed: {allowed}' if allowed else ''}")
    return "\n".join(lines)
