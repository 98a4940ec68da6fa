"""Acceleration units of ground-motion records, and how to tell them from a file's header.

==========  =======  ===============================================================
unit        in m/s²  spellings recognised in a header or column label
==========  =======  ===============================================================
``g``       9.80665  ``g``, ``(g)``, ``[g]``, ``_g``, ``units of g``, ``in g``
``m/s^2``   1        ``m/s^2``, ``m/s2``, ``m/s²``, ``m/s/s``, ``m/sec^2``, ``m/sec/sec``
``cm/s^2``  0.01     the same with ``cm``
``gal``     0.01     ``gal``, ``gals`` (1 Gal = 1 cm/s²)
``mm/s^2``  0.001    the same with ``mm``
==========  =======  ===============================================================

The longest unit that matches wins (``cm/s^2`` is never read as ``m/s^2``);
two different units in one header are an error, not a guess.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

__all__ = ["MAX_PGA_G", "TIME_UNITS", "UNITS", "G", "canonical", "find_units", "pga_limit", "to_si"]

#: Standard gravity, m/s².
G = 9.80665

#: The largest peak ground acceleration (g) a record or a ``pga=`` may have. The strongest
#: ground motions ever recorded peak at about 4 g (Iwate-Miyagi 2008) and shaking tables are
#: built for less; a larger peak is almost always a record read in the wrong units (cm/s²
#: read as g is 100 times too large), and is refused.
MAX_PGA_G = 10.0

#: Factor from each unit to m/s².
UNITS: dict[str, float] = {"g": G, "m/s^2": 1.0, "cm/s^2": 0.01, "gal": 0.01, "mm/s^2": 0.001}

#: Seconds per unit of a time column, by the spellings a label may use (``time_ms``, ``t (s)``).
TIME_UNITS: dict[str, float] = {
    **dict.fromkeys(("s", "sec", "secs", "second", "seconds"), 1.0),
    **dict.fromkeys(("ms", "msec", "millisecond", "milliseconds"), 1e-3),
    **dict.fromkeys(("us", "µs", "usec", "microsecond", "microseconds"), 1e-6),
    **dict.fromkeys(("min", "minute", "minutes"), 60.0),
    **dict.fromkeys(("h", "hour", "hours"), 3600.0),
}

_ALIASES = {"gals": "gal", "cm/s2": "cm/s^2", "m/s2": "m/s^2", "mm/s2": "mm/s^2", "g": "g"}

# "<prefix>/s^2" in its spellings; the prefix is captured, and must not follow a letter
_PER_S2 = re.compile(
    r"(?<![a-z])(mm|cm|m)\s*/\s*(?:s|sec)\s*(?:\^?\s*2|²|\*\*\s*2|/\s*(?:s|sec)\b)", re.I
)
_GAL = re.compile(r"(?<![a-z])gals?(?![a-z])", re.I)
# a statement about the data's unit: "(g)", "[g]", "units of g", "in g", "units: g"; never a
# bare "g" after a number ("PGA = 0.35 g" states the peak, not the data's unit) or in a name
_G = re.compile(
    r"\[\s*g\s*\]|\(\s*g\s*\)|\bunits?\s+(?:of\s+|are\s+|in\s+)?g\b"
    r"|\bin\s+g\b|\bunits?\s*[=:]\s*g\b"
    r"|\bacc(?:el(?:eration)?)?\.?\s*[,:=]?\s*g\s*$",  # "Acceleration, g", "accel: g", "acc. g"
    re.I,
)
# a column label may end in its unit: "acc g", "accel_g"
_G_LABEL = re.compile(r"(?<=\s)g(?=\s*$)|_g(?![a-z0-9])", re.I)


def pga_limit(pga_g: float) -> str | None:
    """Why a peak of ``pga_g`` (g) is refused (:data:`MAX_PGA_G`), or None when it is not."""
    if pga_g <= MAX_PGA_G:
        return None
    return (
        f"above {MAX_PGA_G:g} g, more than any shaking table can produce (the strongest ground "
        "motions recorded peak at about 4 g)"
    )


def _canonical(unit: str) -> str:
    key = unit.strip().lower().replace(" ", "").replace("²", "^2").replace("sec", "s")
    key = key.replace("/s/s", "/s^2").replace("**2", "^2")
    key = _ALIASES.get(key, key)
    if key not in UNITS:
        raise ValueError(f"unknown acceleration unit {unit!r}; known: {list(UNITS)}")
    return key


def to_si(unit: str) -> float:
    """The factor from ``unit`` (any spelling in the module table) to m/s²."""
    return UNITS[_canonical(unit)]


def canonical(unit: str) -> str:
    """The table's name of ``unit`` (``"cm/sec/sec"`` → ``"cm/s^2"``); ValueError if unknown."""
    return _canonical(unit)


def find_units(texts: Sequence[str], labels: Sequence[str] = ()) -> str | None:
    """The unit the header lines ``texts`` and the data's column ``labels`` state, or None.

    A header states a unit only in a statement about the data (``units: g``,
    ``in cm/s^2``, ``(g)``): a bare ``g`` after a number (``PGA = 0.35 g``) or
    at the end of a name (``Station: Camp G``) is not one. A column label may
    end in its unit (``acc g``).

    Raises
    ------
    ValueError
        When they state two different units.
    """
    found: list[str] = []
    for text, is_label in [*((t, False) for t in texts), *((t, True) for t in labels)]:
        for m in _PER_S2.finditer(text):
            found.append(f"{m.group(1).lower()}/s^2")
        rest = _PER_S2.sub(" ", text)
        if _GAL.search(rest):
            found.append("gal")
        if _G.search(rest) or (is_label and _G_LABEL.search(rest)):
            found.append("g")
    distinct = list(dict.fromkeys(found))
    if len(distinct) > 1 and set(distinct) != {"gal", "cm/s^2"}:
        raise ValueError(f"the header states several units {distinct}; pass units= to choose")
    return distinct[0] if distinct else None
