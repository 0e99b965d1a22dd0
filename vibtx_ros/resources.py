# SPDX-License-Identifier: Apache-2.0
"""
Locate the package's own data files (config YAML, sample bags).

Works from a source checkout (``<repo>/config``), from a pip or colcon
install (``<prefix>/share/vibtx_ros``), and, where ament_index_python is
importable, through the ament index, which is what ROS users expect.

Config names (``--config mymodel``) and config ``include:`` files are also looked up
in the folders of the environment variable ``VIBTX_CONFIG_PATH`` (separated by
``os.pathsep``, searched first), e.g. a site-wide folder of machine configs.
"""

from __future__ import annotations

import difflib
import os
import sys
from pathlib import Path

from vibtx_ros.errors import ConfigError
from vibtx_ros.settings import Setting

__all__ = ['CONFIG_PATH_ENV', 'MODEL_CONFIG', 'UPDATED_CONFIG_MARKER', 'bag_path', 'config_dirs',
           'config_path', 'sample_bags', 'share_dirs']

CONFIG_PATH_ENV = 'VIBTX_CONFIG_PATH'

PACKAGE = 'vibtx_ros'

UPDATED_CONFIG_MARKER = '# vibtx update: model config updated from measured bags'
"""First line of every config ``vibtx update`` writes (``include:`` of its original and the
estimated values): the bag check takes such a config for the machine of its original, and
``vibtx update`` replaces only files that start with it."""

MODEL_CONFIG = Setting('model_config', 'rear_mounted.yaml',
                       'Coupled model config: a file in the package config/ or a path; its '
                       'inputs/output blocks name the topics and fields', flag='--config')
"""The model config, one setting: the nodes' ROS parameter ``model_config`` and the
commands' ``--config`` (``CONFIG`` where it is positional), one default, resolved by
:func:`config_path` (a name in the package ``config/``, ``.yaml`` optional, or a path).
The bag commands default to the config the bag records, this default when it records
none (:func:`vibtx_ros.analysis.provenance.choose_config`)."""


def share_dirs() -> list[Path]:
    """
    Candidate share directories, most specific first.

    Returns
    -------
    list of pathlib.Path
        Existing directories that may hold ``config/`` and ``bags/``.
    """
    dirs: list[Path] = []
    repo = Path(__file__).resolve().parent.parent
    if (repo / 'package.xml').is_file() and (repo / 'config').is_dir():
        dirs.append(repo)  # source checkout or editable install
    try:
        from ament_index_python.packages import (  # noqa: PLC0415 -- optional: ament_index_python
            PackageNotFoundError, get_package_share_directory)
        try:
            dirs.append(Path(get_package_share_directory(PACKAGE)))
        except (PackageNotFoundError, OSError, ValueError):
            pass  # not in the ament index, or no AMENT_PREFIX_PATH (plain pip install)
    except ImportError:
        pass
    dirs.append(Path(sys.prefix) / 'share' / PACKAGE)
    out: list[Path] = []
    for d in dirs:
        if d.is_dir() and d not in out:
            out.append(d)
    return out


def config_dirs() -> list[Path]:
    """
    Folders where config names and includes are looked up, in order.

    Returns
    -------
    list of pathlib.Path
        The existing folders of ``VIBTX_CONFIG_PATH``, then the package's ``config/``
        folders.
    """
    env = [Path(d) for d in os.environ.get(CONFIG_PATH_ENV, '').split(os.pathsep) if d]
    out: list[Path] = []
    for d in env + [s / 'config' for s in share_dirs()]:
        if d.is_dir() and d.resolve() not in out:
            out.append(d.resolve())
    return out


def _find(sub: str, name: str) -> Path:
    p = Path(name)
    if p.is_absolute() or p.exists():
        return p
    tried = []
    dirs = config_dirs() if sub == 'config' else [d / sub for d in share_dirs()]
    for d in dirs:
        cand = d / name
        tried.append(str(cand))
        if cand.exists():
            return cand
    raise ConfigError(f'{sub} file {name[:120]!r} not found' + _did_you_mean(sub, name, dirs)
                      + f'; looked in: {tried or "no share directory"}')


def _did_you_mean(sub: str, name: str, dirs: list[Path]) -> str:
    """``'; did you mean rear_mounted?'``: the closest names in the folders searched."""
    if sub == 'config':
        known = sorted({c.stem for d in dirs if d.is_dir() for c in d.glob('*.y*ml')})
        stem = Path(name).name.rsplit('.', 1)[0] if name.endswith(('.yaml', '.yml')) \
            else Path(name).name
    else:
        known = sorted({c.name for d in dirs if d.is_dir() for c in d.iterdir() if c.is_dir()})
        stem = Path(name).name
    close = difflib.get_close_matches(stem, known, n=3, cutoff=0.6)
    return f'; did you mean {" or ".join(close)}?' if close else \
        (f' (known: {", ".join(known)})' if known and len(known) <= 20 else '')


def config_path(name: str) -> Path:
    """
    Resolve a config file name (``'rear_mounted.yaml'``) or path.

    Parameters
    ----------
    name : str
        A path that exists, or a file name inside the package's ``config/``.

    Returns
    -------
    pathlib.Path
        The file found.

    Raises
    ------
    ConfigError
        If no such file exists in any share directory.
    """
    if not name.endswith(('.yaml', '.yml')) and not Path(name).exists():
        name = name + '.yaml'
    return _find('config', name)


def bag_path(name: str) -> Path:
    """
    Resolve a sample bag name (``'rear_mounted'``) or path.

    Parameters
    ----------
    name : str
        A path that exists, or a bag folder name inside the package's ``bags/``.

    Returns
    -------
    pathlib.Path
        The bag found.
    """
    return _find('bags', name)


def sample_bags() -> list[str]:
    """
    Names of the sample bags installed with the package (``bags/<name>/metadata.yaml``).

    Returns
    -------
    list of str
        Sorted names, first share directory first.
    """
    out: list[str] = []
    for d in share_dirs():
        for m in sorted((d / 'bags').glob('*/metadata.yaml')):
            if m.parent.name not in out:
                out.append(m.parent.name)
    return out
