# SPDX-License-Identifier: Apache-2.0
"""
``vibtx frf CONFIG --input NAME --output NAME [--kind KIND] ...``: one FRF of a coupled model.

``--input`` and ``--output`` are channel names (``front_wheel``,
``hitch:wrench.force.z``), the output name (``seat``) or DoF names (see
``vibtx dofs --all``). The kind defaults to ``transmissibility`` for a ground
(wheel) input and ``inertance`` for a force input; ``force-transmissibility``
blocks the output DoF. Frequencies are log-spaced from ``--fmin`` to ``--fmax``
(Hz). ``--csv`` writes columns ``f_hz,re,im,mag,phase_deg``; ``--plot`` a PNG
of magnitude and phase. Without either, a summary is printed. A model with
FRF parts answers on and between the lines of its files, not above them.

Both files are written aside and renamed into place
(:class:`vibtx_ros.files.outputs.SafeOutput`): the config, a symbolic link or a file
that this command did not write is refused before any work.
"""

from __future__ import annotations

import csv
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from vibtx_ros.budget import check_memory
from vibtx_ros.commands import bag_config, help_text
from vibtx_ros.errors import ConfigError
from vibtx_ros.resources import config_path

__all__ = ['CSV_HEADER', 'add_frequency_options', 'compute', 'frequency_lines', 'open_outputs',
           'register', 'run', 'write_csv']


def register(sub) -> None:
    """Add the ``frf`` parser."""
    from vibtx_ros.dynamics.model import KINDS  # noqa: PLC0415 -- start-up: dynamics.model

    p = sub.add_parser('frf', help='one FRF of a model (CSV and/or PNG)',
                       description=help_text(__doc__, 1))
    bag_config.add_config(p)
    p.add_argument('--input', required=True, help='input channel or DoF name')
    p.add_argument('--output', required=True, help='output name or DoF name')
    p.add_argument('--kind', choices=KINDS, default=None,
                   help='default: transmissibility (ground input) or inertance (force input)')
    add_frequency_options(p, fmax=50.0)
    p.add_argument('--csv', default=None, metavar='FILE.csv',
                   help='write f_hz,re,im,mag,phase_deg to this file')
    p.add_argument('--plot', default=None, metavar='FILE.png',
                   help='write a PNG (magnitude and phase)')
    p.set_defaults(func=run)


def add_frequency_options(p, fmax: float) -> None:
    """Add ``--fmin``, ``--fmax`` (Hz), ``--n`` and ``--full`` (see :func:`frequency_lines`)."""
    p.add_argument('--fmin', type=float, default=0.1, help='lowest frequency, Hz')
    p.add_argument('--fmax', type=float, default=fmax, help='highest frequency, Hz')
    p.add_argument('--n', type=int, default=2000, help='number of frequencies (log-spaced)')
    p.add_argument('--full', action='store_true', help='unreduced FE substructures')


def frequency_lines(fmin: float, fmax: float, n: int) -> np.ndarray:
    """
    Return ``n`` log-spaced frequencies from ``fmin`` to ``fmax``, Hz.

    Raises
    ------
    ConfigError
        Naming the option, for a bad range or count.
    """
    if not (0 < fmin < fmax and np.isfinite(fmax)):
        raise ConfigError(f'--fmin {fmin!r} / --fmax {fmax!r}: need 0 < fmin < fmax (Hz)')
    if not n >= 2:
        raise ConfigError(f'--n: {n!r} must be >= 2')

    # the lines, the complex values and the solver's per-line work: 128 bytes a line at
    # the least (a few KiB for a coupled model); refused before any allocation
    check_memory(128.0 * n, f'--n {n}', 'ask for fewer frequency lines')
    return np.logspace(np.log10(fmin), np.log10(fmax), int(n))


def compute(config: str, output: str, input: str, kind: str | None = None,  # noqa: A002
            fmin: float = 0.1, fmax: float = 50.0, n: int = 2000, full: bool = False):
    """
    Compute one FRF of a config's coupled model.

    Returns
    -------
    f_hz : numpy.ndarray
        Log-spaced frequencies, Hz.
    values : numpy.ndarray of complex
        FRF values.
    unit : str
        Their unit.
    kind : str
        The kind used.

    Raises
    ------
    ConfigError
        For a bad frequency range or count.
    """
    from vibtx_ros.dynamics.config import load_model  # noqa: PLC0415 -- start-up: dynamics.config

    f = frequency_lines(fmin, fmax, n)
    model = load_model(config, reduce=not full)
    kind = model.default_kind(model.resolve(input)) if kind is None else kind
    values, unit = model.frf(output, input, kind, f)
    return f, values, unit, kind


CSV_HEADER = 'f_hz,re,im,mag,phase_deg'
"""First line of every ``--csv`` file: a file of ours, that a later run may replace."""


def write_csv(path: str | Path, f: np.ndarray, values: np.ndarray) -> None:
    """Write ``f_hz,re,im,mag,phase_deg`` rows."""
    with open(path, 'w', newline='') as fh:
        w = csv.writer(fh)
        w.writerow(CSV_HEADER.split(','))
        for fk, v in zip(f, values, strict=True):
            w.writerow([f'{fk:.9g}', f'{v.real:.12g}', f'{v.imag:.12g}', f'{abs(v):.12g}',
                        f'{np.degrees(np.angle(v)):.9g}'])


def _plot(path: str, f, values, title: str, ylabel: str) -> None:
    import matplotlib  # noqa: PLC0415 -- start-up: matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt  # noqa: PLC0415 -- start-up: matplotlib

    from vibtx_ros.files.outputs import png_metadata  # noqa: PLC0415 -- start-up: files.outputs

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True)
    a1.loglog(f, np.maximum(np.abs(values), 1e-300))
    a1.set_ylabel(ylabel)
    a1.set_title(title, fontsize=9)
    a1.grid(True, which='both', alpha=0.3)
    a2.semilogx(f, np.degrees(np.angle(values)))
    a2.set_ylabel('phase (deg)')
    a2.set_xlabel('frequency (Hz)')
    a2.grid(True, which='both', alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110, format='png', metadata=png_metadata())
    plt.close(fig)


def open_outputs(args, command: str, stack: ExitStack, inputs) -> dict:
    """
    Check and lock ``--csv`` and ``--plot`` before any work: ``{option: SafeOutput}``.

    Parameters
    ----------
    args : argparse.Namespace
        With ``csv`` and/or ``plot`` (None when not asked).
    command : str
        ``'vibtx frf'``.
    stack : contextlib.ExitStack
        Holds the outputs until the run ends.
    inputs : iterable of path-like
        Files the run reads.

    Returns
    -------
    dict
        ``'csv'`` / ``'plot'`` -> :class:`vibtx_ros.files.outputs.SafeOutput`.
    """
    from vibtx_ros.files.outputs import (  # noqa: PLC0415 -- start-up: files.outputs
        PNG_SIGNATURE, SafeOutput)

    inputs = list(inputs)
    kinds = {'csv': {'first_line': CSV_HEADER, 'suffixes': ('.csv',)},
             'plot': {'signature': PNG_SIGNATURE, 'suffixes': ('.png',)}}
    outs = {}
    for name, extra in kinds.items():
        target = getattr(args, name, None)
        if target:
            others = [o.target for o in outs.values()]
            outs[name] = stack.enter_context(SafeOutput(
                target, kind='file', inputs=inputs + others, option=f'--{name}',
                command=command, **extra))
    return outs


def run(args) -> int:
    """Run ``vibtx frf``."""
    with ExitStack() as stack:
        outs = open_outputs(args, 'vibtx frf', stack, [config_path(args.config).resolve()])
        f, values, unit, kind = compute(args.config, args.output, args.input, args.kind,
                                        args.fmin, args.fmax, args.n, args.full)
        if 'csv' in outs:
            write_csv(outs['csv'].path, f, values)
        if 'plot' in outs:
            _plot(outs['plot'].path, f, values,
                  f'{args.config}: {args.input} -> {args.output} ({kind})', f'|H| ({unit})')
        for o in outs.values():
            o.commit()
    if not (args.csv or args.plot):
        k = int(np.argmax(np.abs(values)))
        print(f'{kind} {args.input} -> {args.output} ({unit}), {len(f)} points '
              f'{f[0]:g}-{f[-1]:g} Hz: max |H| = {abs(values[k]):.6g} at {f[k]:.4g} Hz')
    else:
        print(' '.join(x for x in (args.csv, args.plot) if x))
    return 0
