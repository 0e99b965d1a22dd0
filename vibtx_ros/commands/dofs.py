# SPDX-License-Identifier: Apache-2.0
"""
``vibtx dofs CONFIG [--all] [--json]``: the DoFs and input channels of a coupled model.

Lists the independent DoFs of the coupled system (``grounded`` marks the
prescribed wheel contact points), the input channels (name, quantity, DoF,
topic) and the output. ``--all`` adds the dependent DoFs (coupling points
such as ``tractor.P.z``, implement connection points, FE nodes) that
``vibtx frf`` also accepts.
"""

from __future__ import annotations

from vibtx_ros.commands import bag_config, help_text
from vibtx_ros.jobs.dof_listing import DofListing, list_dofs
from vibtx_ros.files.jsonio import dumps

__all__ = ['register', 'run']


def register(sub) -> None:
    """Add the ``dofs`` parser."""
    p = sub.add_parser('dofs', help='list the DoFs and input channels of a model',
                       description=help_text(__doc__, 1))
    bag_config.add_config(p)
    p.add_argument('--all', action='store_true', help='also list dependent DoFs')
    p.add_argument('--json', action='store_true', help='print JSON')
    p.set_defaults(func=run)


def _lines(res: DofListing) -> list[str]:
    out = [f'model {res.model}: {len(res.dofs)} DoFs']
    out += [f'  {d.name}{"  (grounded)" if d.grounded else ""}' for d in res.dofs]
    out.append('inputs:')
    for c in res.inputs:
        out.append(f'  {c.name:<24} {c.quantity:<20} {c.dof:<22} {c.topic}')
        if c.reads != c.field:  # a mounting: say what is read (direction normalised)
            out.append(f'    reads {c.reads}')
    o = res.output
    out.append(f'output:\n  {o.name:<24} {o.dof:<22} {o.topic}')
    if len(res.outputs) > 1:
        out.append('outputs (x forward, z up):')
        out += [f'  {e.name:<24} {e.axis}  {e.formula:<28} {e.topic} {e.field}'
                for e in res.outputs]
    if res.dependent is not None:
        out.append(f'dependent DoFs ({len(res.dependent)}):')
        out += [f'  {d}' for d in res.dependent]
    return out


def run(args) -> int:
    """Run ``vibtx dofs``."""
    res = list_dofs(args.config, args.all)
    if args.json:
        print(dumps(res.to_dict()))
        return 0
    for line in _lines(res):
        print(line)
    return 0
