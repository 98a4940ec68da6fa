"""The plant protocol: what the framework asks of any simulator of a system to identify.

A **plant** turns input signals and a sample interval into an
:class:`~sysid.data.IOData` (:meth:`Plant.simulate`) and says what it knows
of itself: its parameters (:meth:`Plant.describe`), whether it is linear, its
true frequency response where it has one
(:meth:`Plant.true_frequency_response`), its linearisation
(:meth:`Plant.linearization`) and so the *reference model* a study scores
next to the estimators (:meth:`Plant.reference_model`).

The dual table, the nonlinear table and the synthetic CAR system of the
``plants`` package implement it, and so does a user's plant::

    from sysid.plant import Plant

    class MyTable(Plant):
        input_names = ("ref1", "ref2")
        output_names = ("acc1", "acc2")

        def simulate(self, u, dt, **options):
            ...
            return IOData(u=u, y=y, dt=dt, input_names=..., output_names=...)

        def describe(self):
            return {"plant": "my table", "mass_kg": 1500.0}

Registered under the entry-point group ``shaketable_sysid.plants`` (a class
or factory that takes the plant's options as keywords), a plant is named in a
study's ``[plants.NAME] kind = "..."`` like the built-in ones
(:mod:`sysid.registry`).
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from sysid.data import IOData

if TYPE_CHECKING:
    from sysid.modal import Mode

__all__ = ["Plant", "ReferenceModel"]


@dataclass(frozen=True)
class ReferenceModel:
    """The model a study scores next to the estimators, as a plant provides it.

    Attributes
    ----------
    name : str
        How reports name it (``"true model"``, ``"linearised plant"``).
    plant : Plant
        The plant whose noise-free response is the reference prediction.
    description : str
        One line for a report's set-up section.
    exact : bool
        True when the reference *is* the data-generating system (a linear
        plant's own noise-free response); False for an approximation.
    """

    name: str
    plant: Plant
    description: str
    exact: bool


class Plant(abc.ABC):
    """Base class of the plant protocol (module docstring).

    Class attributes
    ----------------
    input_names, output_names : tuple of str
        The channels :meth:`simulate` produces by default.
    """

    input_names: tuple[str, ...] = ()
    output_names: tuple[str, ...] = ()

    @abc.abstractmethod
    def simulate(self, u: ArrayLike, dt: float) -> IOData:
        """The plant's response to inputs ``u`` (N, nu) sampled every ``dt`` s, from rest.

        A plant may take options of its own as keyword arguments (which
        signals to record, a damage schedule, ...); an unknown one raises
        ``TypeError``.

        Parameters
        ----------
        u : array_like, shape (N, nu)
            The inputs (for a shaking table: reference accelerations, m/s²).
        dt : float
            Sample interval, s.

        Returns
        -------
        IOData
            ``u`` and the plant's outputs ``y``, sampled every ``dt``.
        """

    @abc.abstractmethod
    def describe(self) -> dict[str, Any]:
        """The plant's parameters as plain (JSON-able) data, for metadata and caching.

        Returns
        -------
        dict
            Parameter name to value.
        """

    @property
    def is_linear(self) -> bool:
        """True when the plant is linear time-invariant (its response is exact LTI)."""
        return False

    def true_frequency_response(self, freqs_hz: ArrayLike, dt: float) -> np.ndarray | None:
        """The frequency response ``G(e^{jωdt})`` (F, ny, nu) of the sampled plant, or None.

        What an identified discrete-time model of :meth:`simulate`'s data at
        ``dt`` should match. None when the plant has none (a nonlinear plant:
        ask its :meth:`linearization`).

        Parameters
        ----------
        freqs_hz : array_like, shape (F,)
            Frequencies, Hz.
        dt : float
            Sample interval of the data, s.

        Returns
        -------
        ndarray of complex, shape (F, ny, nu), or None
            The response; None here (a plant with one overrides this).
        """
        return None

    def linearization(self) -> Plant | None:
        """The plant's linear model: the plant itself when linear, None when unknown.

        Returns
        -------
        Plant or None
            The linear plant, or None.
        """
        return self if self.is_linear else None

    def with_limits(self) -> Plant:
        """The plant run as a test rig within its physical limits.

        Its :meth:`simulate` raises :class:`~sysid.exceptions.PlantLimitError`
        (naming the limit, the channel and the time) for a drive a real rig
        could not run — past an actuator's stroke, velocity or valve
        capacity — instead of returning a response no rig would give. The
        drive-signal iteration (:mod:`sysid.replication`) runs its plant so.
        The default is the plant itself: a plant that states no limits runs
        every drive.

        Returns
        -------
        Plant
            The plant with its limits enforced (here: the plant itself).
        """
        return self

    def true_modes(
        self, dt: float, outputs: Sequence[str], band_hz: tuple[float, float] = (0.0, 20.0)
    ) -> tuple[Mode, ...] | None:
        """The specimen's true modes in this plant's sampled data (None: not known).

        What an identified model's modes (:mod:`sysid.modal`) are compared
        with: natural frequency, damping ratio and shape at ``outputs``.

        Parameters
        ----------
        dt : float
            Sample interval of the data, s.
        outputs : sequence of str
            The measured outputs the shapes are given at.
        band_hz : (float, float), default (0, 20)
            The band of the modes, Hz.

        Returns
        -------
        tuple of Mode or None
            By frequency; None for a plant that does not know its modes.
        """
        return None

    def reference_model(self) -> ReferenceModel | None:
        """The reference a study scores beside the estimators (None: there is none).

        A linear plant is its own reference (``"true model"``, exact); a
        nonlinear plant offers its linearisation (``"linearised plant"``).

        Returns
        -------
        ReferenceModel or None
            The reference, or None for a nonlinear plant without a linearisation.
        """
        if self.is_linear:
            return ReferenceModel(
                "true model", self, "the plant's own noise-free response", exact=True
            )
        linear = self.linearization()
        if linear is not None:
            return ReferenceModel(
                "linearised plant",
                linear,
                "the linear model with the plant's parameters",
                exact=False,
            )
        return None
