"""``sysid replicate``: identify a table, then iterate its drives to replicate a wave.

``sysid replicate --plant realistic --wave elcentro --model measured``
    Identify the plant from a white-noise run (``--identify-duration``,
    ``--identify-snr``) with ``--model`` — ``measured`` (the H1 frequency
    response estimate), ``true`` (the plant's own response, or its
    linearisation) or any registered estimator (its hyperparameters as
    further options: ``--model arx --na 8 --nb 8 --nk 1``) — then iterate the
    drive signals so that the tables replicate the wave's accelerations
    (``--mode components``: a component per table; ``same``; ``delayed``
    with ``--delay``), with sensor noise ``--snr`` (:mod:`sysid.replication`).
    Prints the error per table and iteration; ``--plot`` writes the error
    against iteration, ``--out`` the best drive and what the tables measured
    with it (an IOData file: inputs the drives, outputs the accelerations).
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Sequence
from typing import Any

from sysid import defaults
from sysid.cli_arguments import (
    check_finite,
    check_second,
    estimator_params,
    record_arguments,
    wave_options,
)

__all__ = ["add_parser", "run"]

MODELS = ("measured", "true")
#: The white noise's pass band, Hz: the waves' band (El Centro, Kobe and the artificial wave hold
#: 2-3 % of their power below 0.2 Hz and 10 % above 10 Hz); an unexcited frequency is not corrected.
IDENTIFY_BAND = (0.1, 25.0)


def add_parser(sub: Any) -> None:
    """Add ``replicate`` to the ``sysid`` sub-commands."""
    rep = sub.add_parser(
        "replicate", help="identify a table, then iterate its drives to replicate a wave"
    )
    rep.add_argument("--plant", default="realistic", help="a registered plant (default realistic)")
    rep.add_argument("--wave", default="elcentro", help="the target wave (as for simulate)")
    record_arguments(rep, second=True)
    rep.add_argument(
        "--mode",
        choices=list(defaults.MODES),
        default="components",
        help="the tables' targets: a component each, the same, or delayed copies",
    )
    rep.add_argument("--delay", type=float, default=0.05, help="delay of --mode delayed, s")
    rep.add_argument(
        "--duration", type=float, default=40.0,
        help="target length, s (default 40; no longer than the record unless --pad)",
    )  # fmt: skip
    rep.add_argument(
        "--pad", action="store_true",
        help="zero-pad a record shorter than --duration (default: such a duration is refused)",
    )  # fmt: skip
    rep.add_argument(
        "--highpass", type=float, default=None, metavar="HZ",
        help="high-pass the targets at HZ, as a lab filters a record whose long-period motion its "
        "stroke cannot hold (default 0.1, the tables' band, as in simulate)",
    )  # fmt: skip
    rep.add_argument("--dt", type=float, default=defaults.DT, help="sample interval, s")
    rep.add_argument(
        "--model",
        default="measured",
        help="measured (H1 frequency response), true, or a registered estimator; its "
        "hyperparameters follow as --name value",
    )
    rep.add_argument(
        "--identify-duration",
        type=float,
        default=120.0,
        help="length of the white-noise identification run, s (default 120)",
    )
    rep.add_argument(
        "--identify-band",
        type=float,
        nargs=2,
        default=list(IDENTIFY_BAND),
        metavar=("LOW", "HIGH"),
        help="pass band of the white noise, Hz (default 0.1 25: the band of the waves; a "
        "frequency it does not excite is not corrected)",
    )
    rep.add_argument(
        "--identify-snr",
        type=float,
        default=40.0,
        help="sensor noise of the identification run, dB SNR (default 40)",
    )
    rep.add_argument(
        "--snr",
        type=float,
        default=40.0,
        help="sensor noise during the iteration, dB SNR (default 40)",
    )
    rep.add_argument("--iterations", type=int, default=5, help="corrections (default 5)")
    rep.add_argument("--gain", type=float, default=1.0, help="share of each correction, (0, 1]")
    rep.add_argument("--tolerance", type=float, default=-30.0, help="stop at this error, dB")
    rep.add_argument("--seed", type=int, default=0)
    rep.add_argument(
        "--no-limits", action="store_true",
        help="run every drive the plant's equations take (default: a drive past a table's "
        "stroke, velocity or valve limit is refused, as a lab refuses it)",
    )  # fmt: skip
    rep.add_argument("--plot", default=None, help="figure of the error against iteration")
    rep.add_argument("--out", default=None, help="IOData file of the best drive (.npz, .csv)")
    rep.set_defaults(func=run, extra_ok=True)


def _model(args: argparse.Namespace, plant: Any, extra: Sequence[str], rms: float) -> Any:
    """The :class:`~sysid.replication.ModelResponse` that ``--model`` names, identified (a
    nonlinear model linearised at the target's ``rms``)."""
    from sysid import experiments, registry
    from sysid.frequency import frequency_response_estimate
    from sysid.replication import ModelResponse

    if args.model in MODELS and extra:
        raise ValueError(f"--model {args.model} takes no parameters; got {' '.join(extra)}")
    if args.model == "true":
        return ModelResponse.from_plant(plant, args.dt)
    ident = experiments.identification_experiment(
        plant,
        "noise",
        dt=args.dt,
        duration=args.identify_duration,
        snr_db=args.identify_snr,
        band=tuple(args.identify_band),
        seed=args.seed,
    )
    if args.model == "measured":
        return ModelResponse.from_estimate(frequency_response_estimate(ident))

    if args.model not in registry.available():
        raise ValueError(
            f"--model {args.model!r} is neither {' nor '.join(MODELS)} nor a registered "
            f"estimator ({', '.join(registry.available())})"
        )
    est = registry.create(args.model, **estimator_params(extra)).fit(ident)
    return ModelResponse.from_estimator(
        est, args.dt, name=args.model.upper(), seed=args.seed, amplitude=rms, trained_on=ident
    )


def _check_numbers(args: argparse.Namespace) -> None:
    """The number options and ``--second``, refused where given, before any work: nan and inf
    (--snr and --identify-snr: :func:`sysid.noise.check_snr`), and the iteration's own."""
    check_second(args)
    check_finite(
        tolerance=args.tolerance, gain=args.gain, delay=args.delay, duration=args.duration,
        dt=args.dt, highpass=args.highpass, identify_duration=args.identify_duration,
        identify_band=args.identify_band,
    )  # fmt: skip
    if not 0 < args.gain <= 1:
        raise ValueError(f"--gain must lie in (0, 1] (the share of a correction); got {args.gain}")
    if args.iterations < 0:
        raise ValueError(f"--iterations must be 0 or more; got {args.iterations}")
    if args.model != "true" and not args.identify_duration > 0:
        raise ValueError(
            f"--identify-duration must be a positive number of seconds; got "
            f"{args.identify_duration}"
        )


def run(args: argparse.Namespace, extra: Sequence[str]) -> int:
    """Run ``sysid replicate`` (module docstring)."""
    import numpy as np

    from sysid import experiments, plot, registry, waves
    from sysid._paths import check_output
    from sysid.data import IOData
    from sysid.fileio import saved_format
    from sysid.noise import check_snr
    from sysid.replication import replicate, replication_plot

    _check_numbers(args)
    for option, path in (("--out", args.out), ("--plot", args.plot)):
        if path:  # its folder takes files, in a format written: refused now, not at the end
            check_output(path, option)
    if args.out:
        saved_format(args.out)
    if args.plot:
        plot.figure_format(args.plot)
    check_snr(args.snr, "--snr", none=None)  # refused where given, before the identification
    check_snr(args.identify_snr, "--identify-snr", none=None)
    plant = registry.create_plant(args.plant)
    cfg = experiments.DatasetConfig(
        dt=args.dt, duration=args.duration, pad=args.pad, mode=args.mode, delay=args.delay
    )
    if args.highpass is not None:
        cfg = dataclasses.replace(cfg, highpass_hz=args.highpass)
    target, meta = experiments.wave_references(waves.resolve(args.wave, **wave_options(args)), cfg)
    model = _model(args, plant, extra, rms=float(np.sqrt(np.mean(target**2))))
    result = replicate(
        plant,
        target,
        args.dt,
        model,
        iterations=args.iterations,
        gain=args.gain,
        tolerance_db=args.tolerance,
        snr_db=args.snr,
        seed=args.seed + 1,
        limits=not args.no_limits,
    )
    print(f"target: {meta['label']} ({args.mode}), {args.plant} plant; model: {model.source}")
    print(result.summary())
    if args.plot:
        title = f"{meta['label']} on the {args.plant} plant"
        print(f"wrote {plot.save(replication_plot([result], title=title), args.plot, dpi=110)}")
    if args.out:
        best = result.best
        data = IOData(
            u=best.drive,
            y=best.measured,
            dt=args.dt,
            input_names=plant.input_names,
            output_names=plant.output_names,
            meta={"iteration": best.index, "model": model.name, "wave": meta["wave"]},
        )
        print(f"wrote {data.save(args.out)} (iteration {best.index})")
    return 0
