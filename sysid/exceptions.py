"""Exceptions and warnings raised by the toolkit.

Every error names what is wrong and where: the argument, the shape, the sample
index, the file and line. The classes below let callers catch the toolkit's
errors by kind while still being ordinary ``ValueError``/``RuntimeWarning``
subclasses.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from sklearn.exceptions import NotFittedError as _SklearnNotFittedError

    class NotFittedError(_SklearnNotFittedError):
        """An estimator or model was used before ``fit`` (see :func:`__getattr__`)."""


def _not_fitted_error() -> type[Exception]:
    """The class :class:`NotFittedError`, made on first use (scikit-learn imports in 0.4 s)."""
    from sklearn.exceptions import NotFittedError as SklearnNotFittedError

    class NotFittedError(SklearnNotFittedError):
        """An estimator was asked to predict (or report) before ``fit`` was called.

        A subclass of scikit-learn's ``NotFittedError`` (itself a ``ValueError``
        and an ``AttributeError``): ``except sklearn.exceptions.NotFittedError``
        catches it, and so does code written for either base.
        """

    NotFittedError.__module__ = __name__
    NotFittedError.__qualname__ = "NotFittedError"
    return NotFittedError


def __getattr__(name: str) -> Any:
    """``NotFittedError`` is defined on first access: its base is scikit-learn's, whose
    import the command line's quick answers (``sysid --help``) do without."""
    if name == "NotFittedError":
        cls = _not_fitted_error()
        globals()["NotFittedError"] = cls
        return cls
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class RankDeficientRegressorError(ValueError):
    """The regressor matrix Φ of seed Eq. 16 does not have full column rank.

    The least-squares problem then has no unique solution: some parameters are
    not identifiable from the data (for example when the same signal drives both
    tables, so their input columns are identical).
    """


class DataFormatError(ValueError):
    """A data or record file could not be read; the message names file and line."""


class IllConditionedWarning(RuntimeWarning):
    """The regressor is solvable but badly conditioned; parameters are uncertain."""


class ConstantSignalWarning(RuntimeWarning):
    """A metric was asked of a constant signal, for which it is undefined (NaN)."""


class RankDeficientWarning(IllConditionedWarning):
    """The regressor is rank-deficient: the fit returned the minimum-norm solution.

    Some parameters (the dependent columns the message names) are then not
    determined by the data; the model's predictions on data like the
    training data are still right. ``strict=True`` raises
    :class:`RankDeficientRegressorError` instead.
    """


class OffsetWarning(UserWarning):
    """A channel's mean is large against its variation: detrend, or estimate an offset."""


class SaturationWarning(UserWarning):
    """An output sits at a constant bound for several samples: a saturated sensor or actuator."""


class RecordWarning(UserWarning):
    """A record file was read, but something in it was ignored or overridden (NPTS, dt, units)."""


class IdentifiabilityWarning(UserWarning):
    """The training inputs cannot separate the model's transfer paths.

    For example table 2's reference is table 1's delayed by five samples: any
    model then learns only the combination ``G11 + G12 q⁻⁵``, and holds only
    for inputs with that relation. The message says which paths and which
    inputs; the finding is kept on the fitted model (``excitation_``).
    """


class PriorWarning(UserWarning):
    """An estimate starts from a prior (a recursion's P(0), θ(0)), which biases it; it is named."""


class UnstableModelWarning(RuntimeWarning):
    """The identified model is unstable (a pole on or outside the unit circle) or diverged."""


class MarginalStabilityWarning(UnstableModelWarning):
    """The identified model has a pole on the unit circle, within a stated tolerance of |z| = 1.

    Its simulation does not decay (an integrator, an undamped mode): stable in
    name only, and a gain of order 1/(1 - |z|) at that frequency.
    """


class OutOfBandPoleWarning(UserWarning):
    """An LTI model has a lightly damped pole where its training inputs did not excite the plant.

    The data determine nothing of the model at that frequency (above the
    band of a band-limited input, or below its high-pass): the mode is the
    fit's own, and the model's simulation rings there wherever a test input
    has power. The message gives each pole's frequency (Hz) and damping
    ratio; the finding is kept on the fitted model (``out_of_band_poles_``).
    """


class ConvergenceWarning(RuntimeWarning):
    """An iterative estimator stopped before its tolerance was met (the message says why)."""


class OrderSelectionWarning(UserWarning):
    """An order could not be chosen by the stated rule; the message says which rule was used."""


class OrderLimitError(ValueError):
    """The model's orders cannot be estimated from the data or cannot fit in memory."""


class PlantLimitError(RuntimeError):
    """A plant refused a drive: a table would leave its stroke or exceed a velocity limit."""


class InitialConditionWarning(UserWarning):
    """A prediction was asked with no past of the outputs: it starts from rest, on purpose.

    A model's output depends on its state when the record starts. From an
    :class:`~sysid.data.IOData` (or a record array holding the outputs) the
    state is estimated from the measured initial window; from the inputs
    alone there is nothing to estimate it from, and the simulation starts
    from the zero state — wrong for a record that starts in motion.
    """
