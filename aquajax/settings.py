"""``key=value`` settings of the commands (advise, calibrate, farms, robustness)."""

from __future__ import annotations


def key_values(items: list[str], allowed: tuple[str, ...], prefixes: tuple[str, ...] = ()) -> dict[str, str]:
    """``{key: value}`` of ``items`` ("key=value" each); a key must be one of ``allowed`` or start
    with one of ``prefixes`` (e.g. ``"disturbance."``). ValueError (one line) otherwise."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"setting {item!r} must be key=value")
        if key not in allowed and not key.startswith(prefixes):
            extra = "".join(f" or {p}<field>" for p in prefixes)
            raise ValueError(f"unknown setting {key!r}; allowed: {', '.join(allowed)}{extra}")
        out[key] = value
    return out


def number(opts: dict[str, str], key: str, kind, default=None):
    """``opts[key]`` as ``kind`` (int or float), ``default`` when absent; ValueError naming it."""
    if key not in opts:
        return default
    try:
        return kind(opts[key])
    except ValueError:
        raise ValueError(f"{key}={opts[key]!r} must be a {'whole number' if kind is int else 'number'}") from None


def flag(opts: dict[str, str], key: str, default: bool) -> bool:
    """``opts[key]`` as a boolean (true/false, yes/no, on/off, 1/0)."""
    if key not in opts:
        return default
    text = opts[key].strip().lower()
    if text in ("true", "yes", "on", "1"):
        return True
    if text in ("false", "no", "off", "0"):
        return False
    raise ValueError(f"{key}={opts[key]!r} must be true or false")


def names(text: str) -> tuple[str, ...]:
    """The names of a list setting: ``a,b`` or ``[a,b]`` -> ("a", "b")."""
    return tuple(x.strip() for x in text.strip().strip("[]").split(",") if x.strip())
