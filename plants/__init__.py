"""Plants: simulators of the systems to identify, and the datasets built from them.

* :func:`coupled_pair` — a known 2-input 2-output CAR system (ground truth).
"""

from plants.synthetic import KnownARXSystem, coupled_pair

__all__ = ["KnownARXSystem", "coupled_pair"]
