# SPDX-License-Identifier: Apache-2.0
"""
The ``vibtx dofs`` use-case: the DoFs, input channels and output of a coupled model.

:func:`list_dofs` loads the config's model and returns a :class:`DofListing`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

from vibtx_ros.dynamics.config import load_model
from vibtx_ros.sensors.layout import sensor_layout

__all__ = ['Dof', 'DofListing', 'InputChannel', 'OutputChannel', 'OutputEntry', 'list_dofs']


@dataclass(frozen=True)
class Dof:
    """An independent DoF; ``grounded``: a prescribed (wheel contact) point."""

    name: str
    grounded: bool


@dataclass(frozen=True)
class InputChannel:
    """An input channel: its input, quantity, DoF, topic, field and what it reads."""

    name: str
    input: str
    quantity: str
    dof: str
    topic: str
    field: str
    reads: str


@dataclass(frozen=True)
class OutputChannel:
    """The output: its DoF, topic and what the measured seat reads."""

    name: str
    dof: str
    topic: str
    measured_reads: str


@dataclass(frozen=True)
class OutputEntry:
    """One of the model's outputs: its axis, quantity, formula and prediction topic."""

    name: str
    axis: str
    quantity: str
    formula: str
    topic: str
    field: str


@dataclass(frozen=True)
class DofListing:
    """
    The DoFs, channels and output of a config's coupled model.

    Parameters
    ----------
    model : str
        The model's name.
    dofs : tuple of Dof
        The independent DoFs.
    inputs : tuple of InputChannel
        The input channels.
    output : OutputChannel
        The output.
    dependent : tuple of str, optional
        The dependent DoFs (None: not asked).
    outputs : tuple of OutputEntry
        Every output (the first is ``output``), issue 26.
    """

    model: str
    dofs: tuple[Dof, ...]
    inputs: tuple[InputChannel, ...]
    output: OutputChannel
    dependent: tuple[str, ...] | None = None
    outputs: tuple[OutputEntry, ...] = ()

    def to_dict(self) -> dict:
        """
        Return the JSON form (``vibtx dofs --json``).

        Returns
        -------
        dict
            ``{'model', 'dofs': [{'name', 'grounded'}], 'inputs': [{'name', 'input',
            'quantity', 'dof', 'topic', 'field', 'reads'}], 'output': {...},
            'outputs': [{'name', 'axis', 'quantity', 'formula', 'topic', 'field'}]}``, and
            ``'dependent'`` when asked.
        """
        out = {'model': self.model, 'dofs': [asdict(d) for d in self.dofs],
               'inputs': [asdict(c) for c in self.inputs], 'output': asdict(self.output),
               'outputs': [asdict(o) for o in self.outputs]}
        if self.dependent is not None:
            out['dependent'] = list(self.dependent)
        return out


def list_dofs(config: str | Path, dependent: bool = False) -> DofListing:
    """
    List the DoFs, channels and output of a config's coupled model.

    Parameters
    ----------
    config : str or pathlib.Path
        Config name or path.
    dependent : bool
        Also list the dependent DoFs.

    Returns
    -------
    DofListing
        What the model has.
    """
    m = load_model(config)
    layout = sensor_layout(m)  # the mountings, checked against their message types
    g = set(m.prescribed)
    ind, dep = m.dof_names()
    chans = [(i, c, mount) for i in m.inputs
             for c, mount in zip(i.channels, layout.mounts(i), strict=True)]
    return DofListing(
        m.name, tuple(Dof(d, d in g) for d in ind),
        tuple(InputChannel(c.name, c.input, c.quantity, c.dof, i.topic, c.field,
                           mount.describe()) for i, c, mount in chans),
        OutputChannel(m.output.name, m.output.dof, m.output.topic,
                      layout.output(m.output).mount.describe()),
        tuple(dep) if dependent else None,
        tuple(OutputEntry(o.name, o.axis, o.quantity, o.describe(), o.topic,
                          layout.output(o).prediction_field) for o in m.outputs))
