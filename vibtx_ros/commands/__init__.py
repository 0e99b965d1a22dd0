"""
Subcommands of the ``vibtx`` command line, one module each.

Each module defines ``register(subparsers)``, which adds its parser and sets
``func`` to a callable taking the parsed arguments and returning an exit code.
"""

import re

__all__ = ['COMMANDS', 'help_text', 'plain_text']

# Module names under vibtx_ros.commands, in the order `vibtx --help` lists them.
COMMANDS = (
    'modes', 'frf', 'dofs', 'figures', 'export_uff',
    'simulate', 'predict', 'analyze', 'update', 'whatif', 'bench', 'report', 'play',
    'topic_echo',
)


_ROLE = re.compile(r':[a-z]+:`(~?)([^`<]*?)\s*(?:<[^`>]*>)?`')


def plain_text(text: str) -> str:
    """
    Return reStructuredText inline markup as the plain text ``--help`` prints.

    ``:func:`~a.b.c``` -> ``a.b.c``, ``:mod:`a.b``` -> ``a.b``, double and single
    back-quoted literals and ``**strong**`` -> their text.

    Parameters
    ----------
    text : str
        A docstring paragraph.

    Returns
    -------
    str
        The text without markup.
    """
    text = _ROLE.sub(r'\2', text)   # the whole target: where to look it up
    text = re.sub(r'``(.+?)``', r'\1', text, flags=re.S)
    text = re.sub(r'`([^`]+)`', r'\1', text)
    return re.sub(r'\*\*(.+?)\*\*', r'\1', text, flags=re.S)


def help_text(doc: str, part: int = 1) -> str:
    """
    Return paragraph ``part`` of a command module's docstring as plain text for ``--help``.

    Parameters
    ----------
    doc : str
        The module docstring (reStructuredText).
    part : int
        Paragraph index (paragraphs are separated by blank lines).

    Returns
    -------
    str
        The paragraph, without reST markup.
    """
    return plain_text(doc.strip('\n').split('\n\n')[part])
