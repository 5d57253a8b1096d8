"""ScenarioError and the small checks every part of scenario validation shares."""
from __future__ import annotations

import difflib
import math
import numbers

NOTHING = object()     # the value of a missing key


class ScenarioError(ValueError):
    """A scenario that cannot be planned; the one-line message names the offending key."""

    def __init__(self, message):
        super().__init__(" ".join(str(message).splitlines()))


def show(v, limit=60):
    """repr(v), cut to `limit` characters."""
    r = repr(v)
    return r if len(r) <= limit else r[:limit - 3] + "..."


def key_name(k):
    """k for a message: itself when a short printable string, else its cut repr."""
    return k if isinstance(k, str) and k and k.isprintable() and len(k) <= 40 else show(k, 40)


def fail(key, what, got=NOTHING):
    raise ScenarioError(f"{key}: {what}" + ("" if got is NOTHING else f" (got {show(got)})"))


def missing_or_bad(key, what, got):
    """fail(), saying "missing" when got is NOTHING."""
    fail(key, ("missing; " if got is NOTHING else "") + what, got)


def real(v):
    """v as a finite float, or None when it is not a finite real number (bools are not numbers)."""
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        return None
    try:
        f = float(v)
    except (OverflowError, ValueError, TypeError):
        return None
    return f if math.isfinite(f) else None


def integer(v):
    """True for an int that is not a bool."""
    return isinstance(v, numbers.Integral) and not isinstance(v, bool)


def entries(v):
    """The entries of a list, tuple or 1-d array; None for anything else."""
    if isinstance(v, (list, tuple)):
        return list(v)
    if hasattr(v, "shape") and hasattr(v, "tolist") and len(v.shape) == 1:
        return v.tolist()
    return None


def known(table, keys, prefix=""):
    """Fail on the first key of `table` not in `keys`, suggesting the closest known one."""
    for k in table:
        if k not in keys:
            close = difflib.get_close_matches(str(k), list(keys), n=1)
            hint = f"did you mean '{prefix}{close[0]}'?" if close else f"expected one of {', '.join(keys)}"
            fail(prefix + key_name(k), f"unknown key; {hint}")
