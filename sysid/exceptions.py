"""Exceptions and warnings raised by the toolkit.

Every error names what is wrong and where: the argument, the shape, the sample
index, the file and line. The classes below let callers catch the toolkit's
errors by kind while still being ordinary ``ValueError``/``RuntimeWarning``
subclasses.
"""

from __future__ import annotations


class NotFittedError(ValueError, AttributeError):
    """An estimator was asked to predict (or report) before ``fit`` was called.

    Subclasses both ``ValueError`` and ``AttributeError``, as scikit-learn's
    ``NotFittedError`` does, so code written for either keeps working.
    """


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
