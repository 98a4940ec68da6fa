"""Scenario reports of the estimators, written by ``sysid reproduce``.

Each module runs the toolkit's estimators on a plant scenario and writes a
report page: :mod:`~estimators.scenarios.synthetic_arx` (a known system
identified end to end) and :mod:`~estimators.scenarios.damage_tracking`
(tracking estimators on a cracking specimen). They are the only modules of
``estimators`` that use the ``plants`` package, and ``sysid`` finds them
through the ``shaketable_sysid.reports`` entry points.
"""
