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
from vibtx_ros.jsonio import dumps

__all__ = ['describe', 'register', 'run']


def register(sub) -> None:
    """Add the ``dofs`` parser."""
    p = sub.add_parser('dofs', help='list the DoFs and input channels of a model',
                       description=help_text(__doc__, 1))
    bag_config.add_config(p)
    p.add_argument('--all', action='store_true', help='also list dependent DoFs')
    p.add_argument('--json', action='store_true', help='print JSON')
    p.set_defaults(func=run)


def describe(config: str, dependent: bool = False) -> dict:
    """
    DoFs, channels and output of a config's coupled model.

    Returns
    -------
    dict
        ``{'model', 'dofs': [{'name', 'grounded'}], 'dependent': [...],
        'inputs': [{'name', 'input', 'quantity', 'dof', 'topic', 'field'}],
        'output': {...}}``.
    """
    from vibtx_ros.dynamics.config import load_model  # noqa: PLC0415

    m = load_model(config)
    g = set(m.prescribed)
    ind, dep = m.dof_names()
    topics = {i.name: i.topic for i in m.inputs}
    out = {
        'model': m.name,
        'dofs': [{'name': d, 'grounded': d in g} for d in ind],
        'inputs': [{'name': c.name, 'input': c.input, 'quantity': c.quantity, 'dof': c.dof,
                    'topic': topics[c.input], 'field': c.field, 'reads': c.mount.describe()}
                   for c in m.channels],
        'output': {'name': m.output.name, 'dof': m.output.dof, 'topic': m.output.topic,
                   'measured_reads': m.output.mount.describe()},
    }
    if dependent:
        out['dependent'] = list(dep)
    return out


def run(args) -> int:
    """Run ``vibtx dofs``."""
    res = describe(args.config, args.all)
    if args.json:
        print(dumps(res))
        return 0
    print(f'model {res["model"]}: {len(res["dofs"])} DoFs')
    for d in res['dofs']:
        print(f'  {d["name"]}{"  (grounded)" if d["grounded"] else ""}')
    print('inputs:')
    for c in res['inputs']:
        print(f'  {c["name"]:<24} {c["quantity"]:<20} {c["dof"]:<22} {c["topic"]}')
        if c['reads'] != c['field']:  # a mounting: say what is read (direction normalised)
            print(f'    reads {c["reads"]}')
    o = res['output']
    print(f'output:\n  {o["name"]:<24} {o["dof"]:<22} {o["topic"]}')
    if args.all:
        print(f'dependent DoFs ({len(res["dependent"])}):')
        for d in res['dependent']:
            print(f'  {d}')
    return 0
