"""Earthquake waves and identification inputs.

* :func:`read`, :func:`load`, :func:`available`, :class:`GroundMotion` — recorded
  accelerograms (PEER AT2, CSV) and the records shipped with the package;
* :func:`response_spectrum`, :func:`gb50011_spectrum` — spectra;
* :func:`artificial_wave` — GB 50011-2010 spectrum-compatible artificial waves;
* :func:`multisine`, :func:`prbs`, :func:`band_limited_noise` — designed
  identification inputs, like MATLAB ``idinput``.
"""

from sysid.waves.artificial import artificial_wave, envelope
from sysid.waves.idinput import band_limited_noise, multisine, prbs
from sysid.waves.records import G, GroundMotion, available, load, read
from sysid.waves.spectrum import ResponseSpectrum, gb50011_spectrum, response_spectrum

__all__ = [
    "G",
    "GroundMotion",
    "ResponseSpectrum",
    "artificial_wave",
    "available",
    "band_limited_noise",
    "envelope",
    "gb50011_spectrum",
    "load",
    "multisine",
    "prbs",
    "read",
    "response_spectrum",
]
