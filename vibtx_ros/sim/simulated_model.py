# SPDX-License-Identifier: Apache-2.0
"""
The model a field test simulates: the perturbed "real" machine, and the hashes naming it.

:func:`perturbed_model` rebuilds a model from its config with some parameters scaled
(the truth differs from the nominal model); :func:`config_hash` and :func:`model_hash`
fingerprint the merged config and the matrices simulated, for a bag's metadata.

Imported by :mod:`vibtx_ros.sim.simulator` (the field tests) and the tests.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping

import numpy as np

from vibtx_ros.dynamics import parameters
from vibtx_ros.dynamics.model import Model
from vibtx_ros.dynamics.parameters import plain
from vibtx_ros.dynamics.system import as_dense
from vibtx_ros.errors import ConfigError, ModelError

__all__ = ['config_hash', 'model_hash', 'perturbed_model']


def perturbed_model(model: Model, perturb: Mapping[str, float]) -> Model:
    """
    Rebuild a model from its config with some parameters multiplied by factors.

    The named values of the config the model was loaded from (``model.config``)
    are multiplied and the model rebuilt by
    :func:`vibtx_ros.dynamics.parameters.load_with` (same reduction and number
    of modes), so a perturbation changes the model exactly as editing the
    YAML would.

    Parameters
    ----------
    model : Model
        A model from :func:`~vibtx_ros.dynamics.config.load_model`.
    perturb : mapping of str to float
        Parameter name -> factor, any name
        :func:`vibtx_ros.dynamics.parameters.resolve` takes: an alias
        (``'seat_damping'`` scales the tractor's ``c1``),
        ``'<substructure>.<key>[.<key>]'`` (``'rear_machine.implement.mass'``)
        or a key of exactly one substructure (``'c1'``).

    Returns
    -------
    Model
        The rebuilt model; ``meta['perturb']`` records the factors.

    Raises
    ------
    ConfigError
        Unknown parameter (with the closest names) or a non-numeric value.
    ModelError
        A non-positive factor, or a model without its config.
    """
    cfg = model.config
    if not cfg or '_raw' not in cfg:
        raise ModelError(f'model {model.name!r} has no config to rebuild from; perturb needs a '
                         f'model from load_model')
    values = {}
    for key, factor in perturb.items():
        factor = float(factor)
        if not np.isfinite(factor) or factor <= 0:
            raise ModelError(f'perturb {key!r}: factor {factor!r} must be finite and > 0')
        try:
            p = parameters.resolve(cfg, key)
        except ConfigError as exc:
            raise ConfigError(f'perturb {key!r}: {exc}') from None
        values[p.name] = p.value * factor
    out = parameters.load_with(cfg, values, reduce=bool(model.reduced), n_modes=model.n_modes)
    out.meta['perturb'] = dict(perturb)
    out.meta['path'] = cfg['path']
    return out


def config_hash(model: Model) -> str:
    """Return the SHA-256 of the merged config the model was built from ('' if none; no labels)."""
    cfg = model.config or {}
    if '_raw' not in cfg:
        return ''

    raw = plain(cfg['_raw'])
    for block in (raw.get('substructures') or {}).values():
        if isinstance(block, dict):
            block.pop('labels', None)  # words for reports, not the model
    text = json.dumps(raw, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def model_hash(model: Model) -> str:
    """Return the SHA-256 of the model's DoF names and M, C, K (changes with the code too)."""
    system = getattr(model, 'system', None)
    h = hashlib.sha256('\n'.join(system.dofs if system is not None else ()).encode())
    for key in ('M', 'C', 'K'):
        if system is not None:
            h.update(np.ascontiguousarray(as_dense(getattr(system, key))).tobytes())
    for part in getattr(model, 'parts', {}).values():  # FRF data of an FRF model
        h.update('\n'.join(part.outputs).encode())
        h.update(np.ascontiguousarray(part.data).tobytes())
    return h.hexdigest()
