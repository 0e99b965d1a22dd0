# SPDX-License-Identifier: Apache-2.0
"""
Every source file says its license (issue 28: SPDX headers; ament_copyright's equivalent).

Each ``.py`` under ``vibtx_ros/`` and ``test/``, and ``setup.py``, starts with the line
``# SPDX-License-Identifier: Apache-2.0`` (after an optional shebang line), the license of
``package.xml`` and ``setup.py``.
"""

import xml.etree.ElementTree as ET
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
LINE = '# SPDX-License-Identifier: Apache-2.0'


def _files():
    yield REPO / 'setup.py'
    for top in ('vibtx_ros', 'test'):
        yield from sorted((REPO / top).rglob('*.py'))


def _has_header(path: Path) -> bool:
    lines = path.read_text(encoding='utf-8').splitlines()
    if lines and lines[0].startswith('#!'):
        lines = lines[1:]
    return bool(lines) and lines[0].strip() == LINE


def test_license_is_the_one_named():
    assert ET.parse(REPO / 'package.xml').getroot().findtext('license') == 'Apache-2.0'
    assert LINE.rsplit(' ', 1)[1] == 'Apache-2.0'


def test_every_source_file_starts_with_the_spdx_line():
    missing = [str(p.relative_to(REPO)) for p in _files() if not _has_header(p)]
    assert missing == [], f'{len(missing)} files without {LINE!r}: {missing[:20]}'
