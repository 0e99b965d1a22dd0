# SPDX-License-Identifier: Apache-2.0
"""
The bag checked against the config: its recorded provenance and its sensor topics.

A bag written by ``vibtx simulate`` (or copied by ``vibtx predict``) records the config
it came from in its ``metadata.yaml`` ``custom_data`` (``vibtx.simulate`` and
``vibtx.predict``: ``config``, ``model``, ``config_sha256``). Every command that reads
a bag with a config (``report``, ``analyze``, ``update``, ``predict``, ``whatif``) and
the transmissibility_analyzer node call :func:`check_bag_config` before any work:

* a bag that **names another config** (neither its name, its model name, its file hash
  nor the original of an updated config of ``vibtx update`` is the given config's) is
  refused;
* a bag that names a config the given one **builds on** (its ``include:``, as
  ``tractor_occupant`` includes ``tractor``) is read with a note: the model is not the
  one the bag was made with, so what the analysis finds includes that change;
* a bag that **carries a sensor topic the config does not use** (a topic of a sensor
  message type, ``trailer_wheel/accel`` or ``hitch/wrench``, that is neither one of the
  config's inputs nor its measured or predicted output) is refused: the model would
  explain the seat without an excitation that drove it;
* a bag that **lacks an input topic** the config needs is refused.

Each refusal is one line naming the config to use (the one the bag records, else the
shipped config whose topics the bag holds exactly) and the option that overrides it
(``--accept-mismatch``; then the mismatch is a warning). Without ``--config``,
:func:`choose_config` takes the bag's own config when it names one that exists, else
the default with a note.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

from vibtx_ros.errors import BagError, excerpt
from vibtx_ros.resources import MODEL_CONFIG, UPDATED_CONFIG_MARKER, config_dirs

__all__ = ['DEFAULT_CONFIG', 'SENSOR_TYPES', 'BagConfigError', 'Provenance', 'bag_notes',
           'check_bag_config', 'choose_config', 'provenance']

DEFAULT_CONFIG = MODEL_CONFIG.default
"""The config used when neither ``--config`` nor the bag names one (the setting's default)."""

#: Message types of sensors: a bag topic of one of these is a measurement the config
#: must either use or be told to ignore (``--accept-mismatch``).
SENSOR_TYPES = frozenset({
    'sensor_msgs/msg/Imu', 'geometry_msgs/msg/AccelStamped',
    'geometry_msgs/msg/AccelWithCovarianceStamped', 'geometry_msgs/msg/WrenchStamped',
    'geometry_msgs/msg/Vector3Stamped', 'geometry_msgs/msg/TwistStamped',
    'geometry_msgs/msg/PointStamped',
})

_KEYS = ('vibtx.predict', 'vibtx.simulate')


class BagConfigError(BagError):
    """
    A bag does not belong to the config it is read with.

    Attributes
    ----------
    suggested : str or None
        The config to use instead, when one is known.
    """

    def __init__(self, message: str, suggested: str | None = None):
        self.suggested = suggested
        super().__init__(message)


@dataclass(frozen=True)
class Provenance:
    """
    What a bag records about the config it came from.

    Parameters
    ----------
    config : str
        The config as it was given (``'trailed'``, ``'config/trailed.yaml'``).
    model : str
        The model name of that config.
    config_sha256 : str
        SHA-256 of the config file, ``''`` if not recorded.
    source : str
        ``'vibtx.simulate'`` or ``'vibtx.predict'`` (the prediction's config wins).
    """

    config: str
    model: str = ''
    config_sha256: str = ''
    source: str = ''

    @property
    def name(self) -> str:
        """The config's name (file stem): ``'trailed'``."""
        return _stem(self.config)


def _stem(config: str | Path) -> str:
    name = Path(str(config)).name
    for suf in ('.yaml', '.yml'):
        if name.endswith(suf):
            return name[:-len(suf)]
    return name


def _topic(name: str) -> str:
    return '/' + str(name).lstrip('/')


def provenance(custom: Mapping[str, str]) -> Provenance | None:
    """
    Return the config a bag's ``custom_data`` records (None when it records none).

    Parameters
    ----------
    custom : mapping of str to str
        ``custom_data`` of the bag's ``metadata.yaml``.

    Returns
    -------
    Provenance or None
        From ``vibtx.predict`` (the config its predictions came from) when present,
        else from ``vibtx.simulate``.
    """
    for key in _KEYS:
        text = custom.get(key)
        if not text:
            continue
        try:
            doc = json.loads(text)
        except (ValueError, TypeError, RecursionError):
            continue
        if not isinstance(doc, dict) or not isinstance(doc.get('config'), str):
            continue
        conf = doc['config'].strip()
        if not conf or len(conf) > 4096:
            continue
        return Provenance(conf, str(doc.get('model') or ''),
                          str(doc.get('config_sha256') or ''), key)
    return None


def _summary(bag):
    from vibtx_ros.bagio.read import bag_summary  # noqa: PLC0415 -- start-up: rosbags

    return bag_summary(bag)


def _recorded(prov: Provenance) -> str | None:
    """
    Return the installed config of the recorded name (None when there is none).

    Only the config folders are searched (:func:`vibtx_ros.resources.config_dirs`): a
    bag never makes a command read a file elsewhere.
    """
    name = prov.name
    if not name or name.startswith('.') or '/' in name or '\\' in name:
        return None
    for d in config_dirs():
        for suf in ('.yaml', '.yml'):
            if (d / f'{name}{suf}').is_file():
                return str(d / f'{name}{suf}')
    return None


def choose_config(bag, config: str | None, *, default: str = DEFAULT_CONFIG) -> tuple[str, str]:
    """
    Return the config to read ``bag`` with, and a note saying where it came from.

    Parameters
    ----------
    bag : path-like
        The bag.
    config : str or None
        ``--config`` as given (None: not given).
    default : str
        Used when the bag names no config that exists here.

    Returns
    -------
    config : str
        ``config`` when given; else the bag's own config; else ``default``.
    note : str
        ``''`` when given; else one line for the console.
    """
    if config is not None:
        return config, ''
    try:
        prov = provenance(_summary(bag).custom)
    except BagError:
        return default, ''  # the reader will say what is wrong with the bag
    if prov is not None:
        name = _recorded(prov)
        if name is not None:
            return name, f'config {prov.name}: the one the bag records ({prov.source})'
        return default, (f'note: the bag records config {excerpt(prov.config)}, not found '
                         f'here; using the default {_stem(default)}')
    return default, (f'note: the bag records no config; using the default {_stem(default)} '
                     '(give --config to choose)')


def _sha256(path: Path) -> str:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return ''


def _lineage(path: Path, depth: int = 8) -> dict[str, bool]:
    """
    Return the names of a config and of every config it includes, each True when the same machine.

    A config is its own machine; so is the original of an updated config (``vibtx update
    --out`` writes :data:`~vibtx_ros.resources.UPDATED_CONFIG_MARKER` and ``include:
    <original>``), and that original's original. Any other include is a base the config
    builds on and changes (``tractor_occupant`` includes ``tractor``): False.
    """
    import yaml  # noqa: PLC0415 -- start-up: yaml

    names: dict[str, bool] = {}
    todo, seen = [(path, True)], set()
    while todo and len(seen) < depth:
        f, same = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        names[_stem(f)] = names.get(_stem(f), False) or same
        try:
            if f.stat().st_size > 4 << 20:
                continue
            text = f.read_text()
            # the top-level include line only (the rest may use tags such as !replace)
            line = re.search(r'^include:[ \t]*(.+)$', text, re.M)
            inc = yaml.safe_load(line.group(1)) if line else None
        except Exception:  # noqa: BLE001 - unreadable: its name only
            continue
        updated = same and text.startswith(UPDATED_CONFIG_MARKER)
        for name in [inc] if isinstance(inc, str) else inc if isinstance(inc, list) else []:
            if not isinstance(name, str):
                continue
            for cand in [Path(name)] if Path(name).is_absolute() else [
                    f.parent / name, *(d / name for d in config_dirs())]:
                if cand.is_file():
                    todo.append((cand, updated))
                    break
    return names


def _config_topics(cfg: Mapping) -> tuple[set[str], set[str]]:
    """Input topics and output topics (measured, predicted; every output) of a validated config."""
    ins = {_topic(i['topic']) for i in cfg.get('inputs') or () if i.get('topic')}
    outs = {_topic(o[k]) for o in [cfg.get('output') or {}, *(cfg.get('outputs') or ())]
            for k in ('measured_topic', 'topic') if o.get(k)}
    return ins, outs


def _match(topics: Mapping[str, str], exclude: Iterable[str] = ()) -> str | None:
    """Return the one shipped config whose topics are the bag's sensor topics (or None)."""
    from vibtx_ros.dynamics.config import load_config  # noqa: PLC0415 -- start-up: dynamics.config

    skip = {_stem(x) for x in exclude}
    sensors = {t for t, typ in topics.items() if typ in SENSOR_TYPES}
    found = []
    for d in config_dirs():
        for f in sorted(d.glob('*.yaml')):
            if f.stem in skip or f.stem in found:
                continue
            try:
                cfg = load_config(f)
            except Exception:  # noqa: BLE001 - not a model config (node parameters, common)
                continue
            ins, outs = _config_topics(cfg)
            if ins and ins <= set(topics) and sensors <= ins | outs:
                found.append(f.stem)
    return found[0] if len(found) == 1 else None


def check_bag_config(bag, config: str | Path | Mapping, *, accept_mismatch: bool = False,
                     option: str = '--config', accept: str = '--accept-mismatch',
                     summary=None) -> list[str]:
    """
    Check that ``bag`` belongs to ``config``; refuse it in one line when it does not.

    Parameters
    ----------
    bag : path-like
        The bag (folder or file).
    config : str, pathlib.Path or mapping
        The config given (name or path), or a validated config (:func:`load_config`).
    accept_mismatch : bool
        Turn a recorded-config or unused-topic mismatch into a warning.
    option, accept : str
        The option (parameter) names to put in messages.
    summary : BagSummary, optional
        The bag's summary when the caller has it.

    Returns
    -------
    list of str
        Warnings (an accepted mismatch); empty when the bag matches.

    Raises
    ------
    BagConfigError
        Naming what does not match and the config to use.
    BagError
        The bag cannot be read.
    ConfigError
        The config does not load.
    """
    from vibtx_ros.dynamics.config import load_config  # noqa: PLC0415 -- start-up: dynamics.config

    cfg = config if isinstance(config, Mapping) else load_config(config)
    path = Path(cfg['path'])
    given = _stem(path)
    names = {given, str(cfg.get('name') or given)}
    summary = summary if summary is not None else _summary(bag)
    topics = {_topic(t): typ for t, (typ, _n) in summary.topics.items()}
    prov = provenance(summary.custom)
    ins, outs = _config_topics(cfg)
    if not ins:
        return []  # a config without inputs: the model says so in its own words
    shown = excerpt(str(bag), 120)

    def use(name: str | None) -> str:
        sep = '' if option.endswith('=') else ' '
        return f'; use {option}{sep}{name}' if name else ''

    missing = sorted(ins - set(topics))
    if missing:
        other = prov.name if prov is not None and prov.name not in names else _match(
            topics, exclude=[given])
        raise BagConfigError(f'bag {shown} lacks input topics {missing} that {given} needs'
                             f'{use(other)} (the bag has {sorted(topics)})', other)
    problems, suggested, notes = [], None, []
    if prov is not None:
        lineage = _lineage(path)
        same = (prov.name in names or (prov.model and prov.model in names)
                or (prov.config_sha256 and prov.config_sha256 == _sha256(path))
                or lineage.get(prov.name, False))
        if prov.name in lineage and not same:  # a base the given config builds on: said
            notes.append(f'bag {shown} was recorded with config {excerpt(prov.name)}; {given} '
                         f'builds on it and changes its model, so what this finds includes '
                         f'that change{use(prov.name)} to compare with the model the bag '
                         'was made with')
        elif not same:
            problems.append(f'was recorded with config {excerpt(prov.name)}, not {given}')
            suggested = prov.name
    unused = sorted(t for t, typ in topics.items()
                    if typ in SENSOR_TYPES and t not in ins | outs)
    if unused:
        problems.append(f'carries sensor topics {unused} that {given} does not use')
        if suggested is None:
            suggested = _match(topics, exclude=[given])
    if not problems:
        return notes
    text = f'bag {shown} ' + ', and '.join(problems)
    if accept_mismatch:
        return [*notes, f'{text} (accepted with {accept}: the model may not explain this seat)']
    raise BagConfigError(f'{text}{use(suggested)} (or {accept} to analyse it anyway)',
                         suggested)


def bag_notes(bag, config: Mapping) -> list[str]:
    """
    Return what the check says of a bag it lets through, for the analysis' warnings.

    The commands check before any work (a refusal is theirs); the analysis records the
    notes (a config that builds on the bag's, an accepted mismatch) in its result, so the
    report says with what model the bag was read. ``[]`` for a config without a file (built
    in memory) and for a bag the reader will refuse in its own words.
    """
    if not isinstance(config, Mapping) or not config.get('path'):
        return []
    try:
        return check_bag_config(bag, config, accept_mismatch=True)
    except BagError:
        return []
