"""The seed's four waves: El Centro, Wenchuan, Taft and an artificial wave.

=============  =====================================  ======================
key            record (components)                    stands in for
=============  =====================================  ======================
``elcentro``   El Centro 1940, RSN6 180 (and 270)     —
``chichi``     Chi-Chi 1999, TCU045 N (and E)         Wenchuan 2008
``kobe``       Kobe 1995, Nishi-Akashi 000 (and 090)  Taft 1952
``artificial`` GB 50011-2010 spectrum-compatible      —
=============  =====================================  ======================

The real Taft and Wenchuan records are not obtainable here; every report
names the stand-ins as stand-ins (:func:`wave_label`).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["PAPER_WAVES", "PaperWave", "wave_label"]


@dataclass(frozen=True)
class PaperWave:
    """One of the seed's waves: its label, its two records (None: artificial), its stand-in."""

    label: str
    records: tuple[str, str] | None
    stands_in_for: str | None = None


PAPER_WAVES: dict[str, PaperWave] = {
    "elcentro": PaperWave("El Centro 1940 (RSN6)", ("elcentro-180", "elcentro-270")),
    "chichi": PaperWave(
        "Chi-Chi 1999 TCU045", ("chichi-tcu045-n", "chichi-tcu045-e"), "Wenchuan 2008"
    ),
    "kobe": PaperWave("Kobe 1995 Nishi-Akashi", ("kobe-nis000", "kobe-nis090"), "Taft 1952"),
    "artificial": PaperWave(
        "Artificial wave (GB 50011-2010, intensity 8, frequent, site II, group 1)", None
    ),
}


def wave_label(wave: str) -> str:
    """The wave's name, with the seed's wave it stands in for (other names unchanged)."""
    if wave not in PAPER_WAVES:
        return wave
    spec = PAPER_WAVES[wave]
    return spec.label + (f" (stand-in for {spec.stands_in_for})" if spec.stands_in_for else "")
