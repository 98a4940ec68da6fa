"""Earthquake waves and identification inputs.

* :func:`read`, :func:`load`, :func:`available`, :class:`GroundMotion` — recorded
  accelerograms (PEER AT2, CSV) and the records shipped with the package; a peak
  above :data:`MAX_PGA_G` (10 g) is refused, as no shaking table produces it;
* :func:`response_spectrum`, :func:`gb50011_spectrum` — spectra;
* :func:`artificial_wave` — GB 50011-2010 spectrum-compatible artificial waves;
* :data:`PAPER_WAVES`, :func:`wave_label` — the seed's four waves and their stand-ins;
* :func:`multisine`, :func:`prbs`, :func:`band_limited_noise` — designed
  identification inputs, like MATLAB ``idinput``.
"""

from sysid.waves.artificial import artificial_wave, envelope
from sysid.waves.idinput import band_limited_noise, multisine, prbs
from sysid.waves.paper import PAPER_WAVES, PaperWave, wave_label
from sysid.waves.records import G, GroundMotion, available, from_array, load, read
from sysid.waves.sources import WaveSource, check_name, resolve
from sysid.waves.spectrum import ResponseSpectrum, gb50011_spectrum, response_spectrum
from sysid.waves.units import MAX_PGA_G, UNITS

__all__ = [
    "MAX_PGA_G",
    "PAPER_WAVES",
    "UNITS",
    "G",
    "GroundMotion",
    "PaperWave",
    "ResponseSpectrum",
    "WaveSource",
    "artificial_wave",
    "available",
    "band_limited_noise",
    "check_name",
    "envelope",
    "from_array",
    "gb50011_spectrum",
    "load",
    "multisine",
    "prbs",
    "read",
    "resolve",
    "response_spectrum",
    "wave_label",
]
