"""
Subcommands of the ``vibtx`` command line, one module each.

Each module defines ``register(subparsers)``, which adds its parser and sets
``func`` to a callable taking the parsed arguments and returning an exit code.
"""

__all__ = ['COMMANDS']

# Module names under vibtx_ros.commands, in the order `vibtx --help` lists them.
COMMANDS = (
    'modes', 'frf', 'dofs', 'figures', 'export_uff',
    'simulate', 'predict', 'analyze', 'update', 'whatif', 'bench', 'report', 'play',
)
