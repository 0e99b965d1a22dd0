# SPDX-License-Identifier: Apache-2.0
"""
Write pytest's assertion-rewritten bytecode of the suite's modules once, before the workers.

pytest rewrites the ``assert`` statements of every test module, conftest and plugin module it
imports (the whole distribution of each ``pytest11`` plugin: all of hypothesis, for one) and
caches the result beside them, unless ``PYTHONDONTWRITEBYTECODE`` is set, as it is here: then
every xdist worker rewrote the same ~230 modules at each collection (about 7 s of CPU each on
this machine). pytest reads a cached file whatever that setting says, and only when its source
hash matches, so writing the cache here, one module per task on every core, is safe: a module
that changed after this ran is rewritten by pytest as before.

Uses pytest's own rewriter (``_pytest.assertion.rewrite``), with no config: the rewrite then
differs from the one under a config only by ``enable_assertion_pass_hook``, which setup.cfg
does not set. A pytest without those functions makes this a no-op.
"""

from __future__ import annotations

import os
import sys
from concurrent.futures import ProcessPoolExecutor
from importlib import metadata
from pathlib import Path


def _targets(root: Path) -> list[Path]:
    """List the test modules, conftests and plugin files pytest rewrites (setup.cfg's patterns)."""
    tests = root / 'test'
    files = [*tests.rglob('test_*.py'), *tests.rglob('conftest.py'), tests / 'budget_plugin.py']
    for dist in metadata.distributions():
        if any(ep.group == 'pytest11' for ep in dist.entry_points):
            files += [Path(dist.locate_file(f)) for f in dist.files or ()
                      if str(f).endswith('.py')]
    return sorted({f.absolute() for f in files if f.is_file()})


def _one(fn: Path) -> bool:
    from _pytest.assertion import rewrite as rw  # noqa: PLC0415 -- a worker's own import

    pyc = rw.get_cache_dir(fn) / (fn.name[:-3] + rw.PYC_TAIL)
    if rw._read_pyc(fn, pyc) is not None:
        return False   # already current
    source_hash, co = rw._rewrite_test(fn, None)
    if not rw.try_makedirs(pyc.parent):
        return False
    try:
        return rw._write_pyc(None, co, source_hash, pyc)
    except AttributeError:   # its error path traces to the state we have not got
        return False


def main() -> int:
    """Write the cache of every target that has none current; exit 0 whatever happens."""
    try:
        from _pytest.assertion import rewrite as rw  # noqa: PLC0415, F401 -- optional: pytest
        needed = (rw._rewrite_test, rw._write_pyc, rw._read_pyc, rw.get_cache_dir,
                  rw.try_makedirs, rw.PYC_TAIL)
    except (ImportError, AttributeError):
        return 0   # another pytest: it rewrites as it always did
    del needed
    files = _targets(Path(__file__).resolve().parent.parent)
    with ProcessPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        written = sum(pool.map(_one, files, chunksize=8))
    print(f'vibtx: assertion-rewritten bytecode of {written} of {len(files)} modules written',
          file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
