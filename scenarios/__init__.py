"""Scenario reports: applications of the estimators to the plants, written by ``sysid reproduce``.

Each module runs estimators of the toolkit on a plant scenario and writes a
report page: :mod:`~scenarios.synthetic_arx` (a known system identified end
to end), :mod:`~scenarios.damage_tracking` (tracking estimators on a
cracking specimen, and its modes before and after with intervals) and
:mod:`~scenarios.modal_identification` (the modes of a multi-storey specimen
on the closed- and open-loop tables, per estimator, over draws). This
package is an application of the other two: it
uses ``estimators`` and ``plants``, neither of which imports it, and
``sysid`` finds its reports through the ``shaketable_sysid.reports`` entry
points.
"""
