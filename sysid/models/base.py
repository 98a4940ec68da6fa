"""What every fitted linear model shares: checks, simulation, step response, files.

A model is a value: immutable (its arrays are read-only), equal to another
of the same kind with the same numbers (``==``), saved and loaded
bit-identically (:meth:`LinearModel.save`, :func:`load`). A subclass gives
its predictor (``_predict``), its poles, its frequency response and its
python-control systems; the rest is here.
"""

from __future__ import annotations

import io
import json
import warnings
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from sysid._atomic import atomic_write_bytes
from sysid.data import IOData
from sysid.exceptions import InitialConditionWarning

if TYPE_CHECKING:
    import control

    from sysid.models.statespace import StateSpaceModel

__all__ = ["ControlSystems", "LinearModel", "load", "transmission_zeros"]

#: The format tag of a saved model (the ``meta.json`` member of its ``.npz`` file).
FORMAT = "shaketable-sysid model 1"


@dataclass(frozen=True)
class ControlSystems:
    """A model's plant and noise model as python-control systems of one kind.

    Parameters
    ----------
    plant : control.StateSpace
        G(z), from the inputs to the outputs.
    noise : control.StateSpace
        H(z), monic, from the innovations ``e1, e2, ...`` to the outputs.
    noise_covariance : ndarray, shape (ny, ny)
        The covariance of the innovations.
    """

    plant: control.StateSpace
    noise: control.StateSpace
    noise_covariance: np.ndarray

    def __iter__(self) -> Iterator[Any]:
        """``plant, noise, noise_covariance = model.to_control()``."""
        return iter((self.plant, self.noise, self.noise_covariance))


def transmission_zeros(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray
) -> np.ndarray | None:
    """The transmission zeros of a square system ``(A, B, C, D)`` (None: not square, or no set).

    The finite generalised eigenvalues of the Rosenbrock pencil
    ``[[A, B], [C, D]] - z [[I, 0], [0, 0]]``. A zero that is also a pole is a
    decoupling zero of a non-minimal realisation, not of the model, and is
    left out: "also" to 1e-4 relative, as a repeated pole (the chain at z = 0
    of an input delay) spreads by about eps^(1/k) in the computed eigenvalues.
    A transfer matrix of deficient rank has no finite set of zeros: None.

    Parameters
    ----------
    A, B, C, D : ndarray
        The state-space matrices, (n, n), (n, nu), (ny, n), (ny, nu).

    Returns
    -------
    ndarray or None
        The zeros (complex), or None for a plant that is not square of full rank.
    """
    import scipy.linalg

    n, (ny, nu) = A.shape[0], D.shape
    if ny != nu:
        return None
    transfer = D + C @ np.linalg.solve(2.0 * np.eye(n) - A, B) if n else D  # G(z = 2)
    if np.linalg.matrix_rank(transfer) < ny:
        return None
    M = np.block([[A, B], [C, D]])
    N = np.block([[np.eye(n), np.zeros((n, nu))], [np.zeros((ny, n)), np.zeros((ny, nu))]])
    with np.errstate(all="ignore"):
        z = scipy.linalg.eigvals(M, N)
    z = z[np.isfinite(z)]
    poles = np.linalg.eigvals(A) if n else np.zeros(0)
    if poles.size:
        near = np.min(np.abs(z[:, None] - poles[None, :]), axis=1) <= 1e-4 * np.maximum(
            1.0, np.abs(z)
        )
        z = z[~near]
    return np.asarray(z)


#: ``n_initial`` not given: derived from the model's structure (:func:`derived_window`).
DERIVED = -1


def derived_window(n_states: int, n_outputs: int, memory: int = 0) -> int:
    """The initial window a model given without one gets: as the toolkit's fits choose it.

    At least ``memory`` (the lags its difference equation reads), and for a
    model with states at least ``max(10, 2 ⌈n / ny⌉)`` samples — enough to
    estimate the state from (``N4SID``, ``SSEST`` and the prediction-error models).

    Parameters
    ----------
    n_states, n_outputs : int
        The states of its realisation and its outputs.
    memory : int
        The lags its difference equation reads (0 for a state-space model).

    Returns
    -------
    int
    """
    if n_states == 0:
        return int(memory)
    return max(int(memory), 10, 2 * -(-n_states // max(1, n_outputs)))


class LinearModel:
    """Base of the fitted linear models (:class:`~sysid.models.StateSpaceModel`,
    :class:`~sysid.models.PolynomialModel`); see the module docstring."""

    #: The kinds of model, by the name their files give (:func:`load`).
    kinds: ClassVar[dict[str, type[LinearModel]]] = {}
    #: This kind's name in a saved file.
    KIND: ClassVar[str] = ""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        kind = cls.__dict__.get("KIND")
        if kind:
            LinearModel.kinds[kind] = cls

    # ------------------------------------------------------------ hooks
    n_initial: int
    dt: float
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]

    @property
    def n_inputs(self) -> int:
        """The number of inputs nu."""
        raise NotImplementedError

    @property
    def n_outputs(self) -> int:
        """The number of outputs ny."""
        raise NotImplementedError

    def _predict(self, data: IOData, horizon: int | None) -> np.ndarray:
        raise NotImplementedError

    def poles(self) -> np.ndarray:
        """The poles (discrete time: |z| < 1 is stable)."""
        raise NotImplementedError

    def frequency_response(self, freqs_hz: ArrayLike) -> np.ndarray:
        """The plant's complex frequency response at ``freqs_hz`` (Hz), shape (len, ny, nu).

        Parameters
        ----------
        freqs_hz : array_like, shape (F,)
            Frequencies, Hz.

        Returns
        -------
        ndarray of complex, shape (F, ny, nu)
            ``G(e^{jωdt})`` from the inputs to the outputs.
        """
        raise NotImplementedError

    def to_control(self) -> ControlSystems:
        """The plant and the noise model as python-control systems of one kind."""
        raise NotImplementedError

    def to_state_space(self) -> StateSpaceModel:
        """The model realised in innovations state-space form."""
        raise NotImplementedError

    def to_transfer_functions(self) -> tuple[control.TransferFunction, control.TransferFunction]:
        """G(z) and H(z) as python-control transfer matrices, for inspection.

        Computed column by column from the realisation (``scipy.signal.ss2tf``,
        no slycot needed). To simulate, use :meth:`to_control`.

        Returns
        -------
        (control.TransferFunction, control.TransferFunction)
            The plant (inputs to outputs) and the noise model (innovations to outputs).
        """
        import control
        import scipy.signal

        ss = self.to_state_space()
        outputs = list(self.output_names)

        def columns(B: np.ndarray, D: np.ndarray, inputs: list[str]) -> control.TransferFunction:
            nums: list[list[list[float]]] = [[] for _ in range(ss.n_outputs)]
            dens: list[list[list[float]]] = [[] for _ in range(ss.n_outputs)]
            for j in range(B.shape[1]):
                if ss.n_states == 0:
                    num, den = D[:, j : j + 1], np.ones(1)
                else:
                    num, den = scipy.signal.ss2tf(ss.A, B, ss.C, D, input=j)
                for i in range(ss.n_outputs):
                    nums[i].append(np.real(num[i]).tolist())
                    dens[i].append(np.real(den).tolist())
            return control.tf(nums, dens, self.dt, inputs=inputs, outputs=outputs)

        return (
            columns(ss.B, ss.D, list(self.input_names)),
            columns(ss.K, np.eye(ss.n_outputs), self.noise_names()),
        )

    def _derived_window(self) -> int:
        """The initial window this model's structure gives (:func:`derived_window`)."""
        raise NotImplementedError

    def _arrays(self) -> dict[str, np.ndarray]:
        raise NotImplementedError

    @classmethod
    def _from_arrays(cls, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> LinearModel:
        raise NotImplementedError

    # ---------------------------------------------------------- naming
    def _set_names(self, nu: int, ny: int) -> None:
        names = {
            "input_names": tuple(self.input_names) or tuple(f"u{j + 1}" for j in range(nu)),
            "output_names": tuple(self.output_names) or tuple(f"y{i + 1}" for i in range(ny)),
        }
        for key, value in names.items():
            count = nu if key == "input_names" else ny
            if len(value) != count:
                raise ValueError(
                    f"{type(self).__name__}: {key} has {len(value)} names for {count} channels"
                )
            object.__setattr__(self, key, tuple(str(v) for v in value))

    def noise_names(self) -> list[str]:
        """The innovations' names, ``e1, e2, ...`` (one per output).

        Returns
        -------
        list of str
            ``["e1", ..., "e{ny}"]``.
        """
        return [f"e{i + 1}" for i in range(self.n_outputs)]

    @property
    def spectral_radius(self) -> float:
        """The largest pole magnitude |z|; the model is stable when it is below 1."""
        poles = self.poles()
        return float(np.max(np.abs(poles))) if poles.size else 0.0

    # ------------------------------------------------------- prediction
    def predict(self, data: IOData, horizon: int | None = None) -> np.ndarray:
        """Predict the outputs of ``data``: simulation (None), one step (1) or k steps (k).

        Parameters
        ----------
        data : IOData
            The record: its inputs, and its measured outputs, of which a
            simulation reads the initial window only (the first
            ``n_initial`` samples: they set the state it starts from).
        horizon : int or None
            None: free-run simulation; k: ``ŷ(t | t-k)``, the prediction from
            the measured outputs up to k samples back.

        Returns
        -------
        ndarray, shape (N, ny)
            The first ``n_initial`` rows are the measured outputs.
        """
        self._check_record(data)
        if data.n_samples <= self.n_initial:
            raise ValueError(
                f"{type(self).__name__}.predict: data have {data.n_samples} samples, not more "
                f"than the initial window of {self.n_initial}"
            )
        with np.errstate(over="ignore", invalid="ignore"):
            return np.asarray(self._predict(data, horizon), dtype=np.float64)

    def simulate(
        self, u: ArrayLike, *, initial: ArrayLike | str | None = None, y: ArrayLike | None = None
    ) -> np.ndarray:
        """The free-run response to inputs ``u``, from a stated initial condition.

        Parameters
        ----------
        u : array_like, shape (N, nu)
            The inputs.
        initial : {"zero"} or array_like, optional
            ``"zero"``: from rest; an array: the initial state of
            :meth:`to_state_space` (n,).
        y : array_like, shape (N, ny), optional
            The measured outputs: the state is estimated from their initial
            window (``n_initial`` samples), as :meth:`predict` does, whose
            rows there are returned.

        Returns
        -------
        ndarray, shape (N, ny)

        Warns
        -----
        InitialConditionWarning
            When neither ``initial`` nor ``y`` is given: the simulation
            starts from rest, which is right only for a record that does.
        """
        u = np.atleast_2d(np.asarray(u, dtype=np.float64))
        if u.ndim != 2 or u.shape[1] != self.n_inputs:
            raise ValueError(
                f"{type(self).__name__}.simulate: u must have shape (N, {self.n_inputs}); "
                f"got {np.shape(u)}"
            )
        if y is not None:
            if initial is not None:
                raise TypeError("simulate: give the initial state or the outputs y, not both")
            data = IOData(u=u, y=np.asarray(y, dtype=np.float64), dt=self.dt,
                          input_names=self.input_names, output_names=self.output_names)  # fmt: skip
            return self.predict(data, None)
        if initial is None:
            warnings.warn(
                f"{type(self).__name__}.simulate: no initial state and no measured outputs "
                "given: simulating from rest (pass initial='zero' to say so, or y to estimate "
                "the state from the record's initial window)",
                InitialConditionWarning,
                stacklevel=2,
            )
            initial = "zero"
        ss = self.to_state_space()
        if isinstance(initial, str):
            if initial != "zero":
                raise ValueError(f"simulate: initial must be 'zero' or a state; got {initial!r}")
            x0 = np.zeros(ss.n_states)
        else:
            x0 = np.asarray(initial, dtype=np.float64).reshape(-1)
            if x0.shape != (ss.n_states,):
                raise ValueError(
                    f"simulate: the initial state must have {ss.n_states} entries (the states "
                    f"of to_state_space()); got {x0.size}"
                )
        with np.errstate(over="ignore", invalid="ignore"):
            return ss._simulate_from(u, x0)

    def step(self, n_samples: int) -> np.ndarray:
        """The response from rest to a unit step on each input in turn.

        Parameters
        ----------
        n_samples : int
            How many samples (time ``k dt``, k = 0 .. n_samples - 1).

        Returns
        -------
        ndarray, shape (n_samples, ny, nu)
            Entry ``[k, i, j]``: output i at time k dt after a unit step on input j.
        """
        if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)):
            raise TypeError(f"step: n_samples must be an integer; got {n_samples!r}")
        if n_samples < 1:
            raise ValueError(f"step: n_samples must be at least 1; got {n_samples}")
        out = np.empty((int(n_samples), self.n_outputs, self.n_inputs))
        for j in range(self.n_inputs):
            u = np.zeros((int(n_samples), self.n_inputs))
            u[:, j] = 1.0
            out[:, :, j] = self.simulate(u, initial="zero")
        return out

    def zeros(self) -> np.ndarray:
        """The plant's transmission zeros (:func:`transmission_zeros` of its realisation).

        Returns
        -------
        ndarray of complex
            The zeros (discrete time, z-plane); decoupling zeros of the realisation
            left out.

        Raises
        ------
        ValueError
            When the plant is not square (ny ≠ nu) or its transfer matrix has
            deficient rank: it then has no finite set of transmission zeros.
        """
        ss = self.to_state_space()
        z = transmission_zeros(ss.A, ss.B, ss.C, ss.D)
        if z is None:
            raise ValueError(
                f"{type(self).__name__}: a plant of {ss.n_outputs} outputs and {ss.n_inputs} "
                "inputs whose transfer matrix is not square of full rank has no finite set of "
                "transmission zeros"
            )
        return z

    def _check_record(self, data: object) -> None:
        if not isinstance(data, IOData):
            raise TypeError(f"{type(self).__name__}.predict takes one IOData; got "
                            f"{type(data).__name__}")  # fmt: skip
        if data.n_inputs != self.n_inputs or data.n_outputs != self.n_outputs:
            raise ValueError(
                f"{type(self).__name__}.predict: data have {data.n_inputs} inputs and "
                f"{data.n_outputs} outputs; the model has {self.n_inputs} and {self.n_outputs}"
            )

    # --------------------------------------------------------- equality
    def _meta(self) -> dict[str, Any]:
        out: dict[str, Any] = {"kind": self.KIND}
        for f in fields(self):  # type: ignore[arg-type]  # every kind is a dataclass
            value = getattr(self, f.name)
            if isinstance(value, (str, int, float, bool)):
                out[f.name] = value
            elif isinstance(value, tuple) and all(isinstance(v, str) for v in value):
                out[f.name] = list(value)
        return out

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        assert isinstance(other, LinearModel)
        mine, theirs = self._arrays(), other._arrays()
        return (
            self._meta() == other._meta()
            and mine.keys() == theirs.keys()
            and all(np.array_equal(mine[k], theirs[k], equal_nan=True) for k in mine)
        )

    __hash__ = None  # type: ignore[assignment]  # a value of arrays: compared, not hashed

    def replace(self, **changes: Any) -> Any:
        """A copy with ``changes`` (field names), as :func:`dataclasses.replace`.

        Parameters
        ----------
        **changes
            New values of fields.

        Returns
        -------
        LinearModel
            A model of the same kind.
        """
        import dataclasses

        if "n_initial" not in changes and self.n_initial == self._derived_window():
            changes["n_initial"] = DERIVED  # a derived window is derived again
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]  # a dataclass

    # ------------------------------------------------------------ files
    def save(self, path: str | Path) -> Path:
        """Write the model to ``path`` (``.npz``): every array bit for bit, and its metadata.

        The file is written whole or not at all (a temporary file renamed
        into place). :func:`load` reads it back equal (``==``) to this model.

        Parameters
        ----------
        path : str or Path
            The file, ending in ``.npz``.

        Returns
        -------
        Path
            The path written.

        Raises
        ------
        ValueError
            A path not ending in ``.npz``.
        """
        path = Path(path)
        if path.suffix != ".npz":
            raise ValueError(f"{path}: a model is saved as .npz; give a path ending in .npz")
        meta = {"format": FORMAT, **self._meta()}
        buffer = io.BytesIO()
        arrays: dict[str, Any] = {f"array/{k}": np.asarray(v) for k, v in self._arrays().items()}
        np.savez(buffer, **arrays, meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8))
        return atomic_write_bytes(path, buffer.getvalue())


def load(path: str | Path) -> LinearModel:
    """Read a model :meth:`LinearModel.save` wrote.

    Parameters
    ----------
    path : str or Path
        The ``.npz`` file.

    Returns
    -------
    StateSpaceModel or PolynomialModel
        Equal (``==``) to the model saved: it predicts bit-identically.
    """
    import sysid.models  # noqa: F401  (registers the kinds)

    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(bytes(z["meta"]).decode())
            arrays = {k.split("/", 1)[1]: z[k] for k in z.files if k.startswith("array/")}
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, UnicodeDecodeError) as err:
        raise ValueError(f"{path}: not a model file saved by sysid ({err})") from None
    if not isinstance(meta, dict) or meta.pop("format", None) != FORMAT:
        raise ValueError(f"{path}: not a model file saved by sysid (no {FORMAT!r} tag)")
    kind = meta.pop("kind", None)
    cls = LinearModel.kinds.get(str(kind))
    if cls is None:
        raise ValueError(f"{path}: unknown model kind {kind!r}; known: {sorted(LinearModel.kinds)}")
    for key in ("input_names", "output_names"):
        if key in meta:
            meta[key] = tuple(meta[key])
    return cls._from_arrays(arrays, meta)
