# SPDX-License-Identifier: Apache-2.0
"""
Output folders and bags that never destroy what the user had: check, lock, write aside, rename.

Every ``vibtx`` command and node that writes a folder, bag or file (``report --out``,
``analyze --report``, ``figures --out``, ``simulate --out``, ``predict --out``, ``update
--out``, the transmissibility_analyzer's ``output_dir``) goes through :class:`SafeOutput`:

1. **check before any work** (:func:`check_output`): the target must not be a file, a
   symbolic link (dangling or not), the current directory or one of its parents, an
   input (a bag or a config file), inside one or holding one; its parent must be a
   writable folder. A folder target may exist only if it is empty or is an earlier
   output of ours (it holds the :data:`MARKER` file, and nothing that the marker does
   not list: files a user added are never deleted). A bag target must not exist. A file
   target may exist only if it is a file of ours: its first line is the ``first_line``
   the command writes (:data:`vibtx_ros.updating.export.MARKER`, a CSV header) or it
   carries the command's ``signature`` (bytes near its start: the ``Software`` text of
   our PNGs, the ID line of our UFF files).
2. **lock**: an exclusive ``fcntl.flock`` on ``.<name>.vibtx-lock`` beside the target,
   held until the run ends; a concurrent run into the same target is refused in one line.
3. **write aside**: the caller writes into :attr:`SafeOutput.path`, a hidden sibling
   ``.<name>.vibtx-tmp-<random>``.
4. **rename into place** (:meth:`SafeOutput.commit`) only when complete: an earlier
   output of ours is renamed aside, the new one renamed in, then the old one removed (a
   file replaces an earlier file of ours in one atomic rename). The marker records the
   SHA-256 of every file written: a file changed since (a user's edit in an earlier
   report) or whose hash does not match (a marker copied beside files we never wrote)
   is not removed but moved to ``<target>.kept-<time>/`` beside the target and named on
   stderr (:attr:`SafeOutput.kept`).
   A run that fails or is interrupted removes its own temporary folder and leaves the
   target exactly as it was; an output still open when the process exits (a signal that
   landed between the construction and the ``with`` that would close it) is closed then.

Only paths this module created are ever removed: the temporary folder, and the files of
an earlier output whose content still has the hash its marker records. Stale temporary
folders of a killed run (they hold an incomplete marker) are removed by the next run under
the lock.
"""

from __future__ import annotations

import atexit
import errno
import fcntl
import hashlib
import json
import os
import secrets
import shutil
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from vibtx_ros import __version__, interrupt
from vibtx_ros.errors import OutputError
from vibtx_ros.files.jsonio import write_json

__all__ = ['KINDS', 'MARKER', 'PNG_SIGNATURE', 'SafeOutput', 'check_output', 'is_our_output',
           'png_metadata']

MARKER = '.vibtx-output.json'
"""File inside every output folder we write: who wrote it and which files it holds."""

KINDS = ('folder', 'bag', 'file')
_TMP = '.vibtx-tmp-'
_OLD = '.vibtx-old-'
_LOCK = '.vibtx-lock'
_KEPT = '.kept-'
_HEAD = 4096

PNG_SIGNATURE = b'Software\x00vibtx_ros'
"""The ``tEXt`` chunk every PNG we write carries (:func:`png_metadata`): a PNG of ours."""


def png_metadata() -> dict:
    """Return the ``metadata`` to pass to matplotlib's ``savefig`` (see :data:`PNG_SIGNATURE`)."""
    return {'Software': f'vibtx_ros {__version__}'}


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, 'rb') as fh:
        for block in iter(lambda: fh.read(1 << 20), b''):
            h.update(block)
    return h.hexdigest()


@contextmanager
def _uninterrupted() -> Iterator[None]:
    """Hold SIGINT/SIGTERM back while renaming or cleaning up (delivered right after)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    sigs = {signal.SIGINT, signal.SIGTERM}
    old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _files(folder: Path) -> set[str]:
    """Relative paths of every file and symbolic link below ``folder`` (not directories)."""
    out = set()
    for root, dirs, names in os.walk(folder):
        r = Path(root)
        for n in names + [d for d in dirs if (r / d).is_symlink()]:
            out.add((r / n).relative_to(folder).as_posix())
    return out


def _marker(folder: Path) -> dict | None:
    try:
        doc = json.loads((folder / MARKER).read_text())
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and doc.get('tool') == 'vibtx' else None


def _listed(doc: dict) -> dict[str, str | None]:
    """Files a marker lists: name -> SHA-256 (None in a marker of an older version)."""
    files = doc.get('files') or ()
    if isinstance(files, dict):
        return {str(k): (v if isinstance(v, str) else None) for k, v in files.items()}
    return {str(k): None for k in files if isinstance(k, str)}


def _changed(folder: Path) -> list[str]:
    """Files of an earlier output whose content is not what its marker records."""
    listed = _listed(_marker(folder) or {})
    out = []
    for name in sorted(_files(folder) - {MARKER}):
        p = folder / name
        want = listed.get(name)
        try:
            same = want is not None and not p.is_symlink() and _sha256(p) == want
        except OSError:
            same = False
        if not same:
            out.append(name)
    return out


def is_our_output(folder: str | Path, *, complete: bool = True) -> bool:
    """
    Whether ``folder`` is an output folder written by vibtx and holds nothing else.

    Parameters
    ----------
    folder : str or pathlib.Path
        Folder to inspect.
    complete : bool
        Require the marker of a finished output (else also accept a temporary one).

    Returns
    -------
    bool
        True when the marker exists and lists every file present.
    """
    folder = Path(folder)
    doc = _marker(folder) if folder.is_dir() and not folder.is_symlink() else None
    if doc is None or (complete and not doc.get('complete')):
        return False
    listed = set(_listed(doc)) | {MARKER}
    return _files(folder) <= listed


def _foreign(folder: Path) -> list[str]:
    """Files in an output folder that its marker does not list (a user put them there)."""
    listed = set(_listed(_marker(folder) or {})) | {MARKER}
    return sorted(_files(folder) - listed)


def _inside(a: Path, b: Path) -> bool:
    """Whether ``a`` equals ``b`` or lies below it (both absolute, resolved)."""
    return a == b or b in a.parents


def _short(path: Path | str) -> str:
    s = str(path)
    return s if len(s) <= 120 else '...' + s[-117:]


def _first_line(path: Path) -> str:
    try:
        with open(path, errors='replace') as fh:
            return fh.readline(_HEAD).rstrip('\r\n')
    except OSError:
        return ''


def _head(path: Path) -> bytes:
    try:
        with open(path, 'rb') as fh:
            return fh.read(_HEAD)
    except OSError:
        return b''


def _ours(path: Path, first_line: str, signature: bytes,
          ours: Callable[[Path], bool] | None) -> bool:
    """Whether the existing file ``path`` is one the command wrote (see :func:`check_output`)."""
    if not path.is_file() or path.is_symlink():
        return False
    if first_line and _first_line(path) == first_line:
        return True
    if signature and signature in _head(path):
        return True
    return bool(ours is not None and ours(path))


def check_output(target: str | Path, *, kind: str = 'folder',
                 inputs: Iterable[str | Path] = (), option: str = '--out',
                 first_line: str = '', command: str = 'vibtx', signature: bytes = b'',
                 ours: Callable[[Path], bool] | None = None,
                 suffixes: Iterable[str] = ()) -> Path:
    """
    Check an output target before any work; return its absolute path.

    Parameters
    ----------
    target : str or pathlib.Path
        Folder (``kind='folder'``), bag folder (``kind='bag'``) or file (``kind='file'``)
        to write.
    kind : {'folder', 'bag', 'file'}
        A folder may replace an earlier output of ours; a bag must be new; a file may
        replace a file whose first line is ``first_line``.
    inputs : iterable of path-like
        Bags and config files the run reads: the target may not be, contain or lie
        inside one of them.
    option : str
        Name of the option or parameter in messages (``--report``, ``output_dir``).
    first_line : str
        ``kind='file'``: the first line of every file the command writes.
    command : str
        Named when a file is refused (``'vibtx update'``).
    signature : bytes
        ``kind='file'``: bytes within the first 4 KiB of every file the command writes
        (:data:`PNG_SIGNATURE`).
    ours : callable, optional
        ``kind='file'``: ``ours(path)`` is True for an existing file the command may
        replace (``vibtx bench --readme``: a file with the table markers).
    suffixes : iterable of str
        ``kind='file'``: the name must end in one of these (``('.png',)``).

    Returns
    -------
    pathlib.Path
        The target, absolute (its parent resolved, the last component as given).

    Raises
    ------
    OutputError
        Naming the target and why it cannot be written.
    """
    if kind not in KINDS:
        raise ValueError(f'kind={kind!r}: must be one of {KINDS}')
    raw = Path(target)
    where = f'{option} {_short(raw)}'
    if not str(target).strip() or raw.name in ('', '.', '..'):
        raise OutputError(f'{where}: name a new folder, not {str(target)[:40]!r}')
    parent = raw.absolute().parent.resolve()
    path = parent / raw.name
    if path.is_symlink():
        state = 'a dangling symbolic link' if not path.exists() else 'a symbolic link'
        raise OutputError(f'{where}: is {state}; give a real '
                          f'{"file" if kind == "file" else "folder"} path')
    cwd = Path.cwd().resolve()
    if _inside(cwd, path):
        raise OutputError(f'{where}: is the current directory or one of its parents; '
                          'name a new folder')
    for inp in inputs:
        p = Path(inp).absolute().resolve()
        if _inside(path, p) or _inside(p, path):
            rel = 'is' if p == path else ('is inside' if _inside(path, p) else 'holds')
            raise OutputError(f'{where}: {rel} the input {_short(p)}; write the output '
                              'elsewhere')
    if kind == 'file':
        suffixes = tuple(suffixes)
        if suffixes and not raw.name.lower().endswith(suffixes):
            raise OutputError(f'{where}: the file name must end in {" or ".join(suffixes)}')
        if path.is_dir():
            raise OutputError(f'{where}: is a directory; give a file name')
        if path.exists() and not _ours(path, first_line, signature, ours):
            raise OutputError(f'{where}: exists and was not written by {command}; refusing '
                              'to replace it (choose another name)')
    elif path.exists() and not path.is_dir():
        raise OutputError(f'{where}: is a file; name a folder')
    if path.exists() and kind != 'file':
        if kind == 'bag':
            raise OutputError(f'{where}: exists; a bag is written to a new folder')
        if any(path.iterdir()) and not is_our_output(path):
            if _marker(path) is not None:
                extra = _foreign(path)
                more = f' and {len(extra) - 3} more' if len(extra) > 3 else ''
                raise OutputError(f'{where}: holds files vibtx did not write '
                                  f'({", ".join(extra[:3])}{more}); move them or name '
                                  'another folder')
            raise OutputError(f'{where}: is a folder that is not empty and is not a vibtx '
                              'output; name a new or empty folder (nothing was changed)')
    anc = parent
    while not anc.exists():
        anc = anc.parent
    if not anc.is_dir():
        raise OutputError(f'{where}: {_short(anc)} is a file, not a folder')
    if not os.access(anc, os.W_OK | os.X_OK):
        raise OutputError(f'{where}: cannot write in {_short(anc)} (permission denied)')
    return path


_OPEN: set[SafeOutput] = set()
"""Outputs holding a lock, not yet closed: :func:`_close_open` closes them at exit."""


@atexit.register
def _close_open() -> None:
    # A KeyboardInterrupt between SafeOutput() and the `with` block that closes it (in
    # __enter__'s first bytecode, or in the work between ``output = SafeOutput(...)`` and
    # ``with output``) skips __exit__: its temporary output and lock would stay behind.
    for out in list(_OPEN):
        out.close()


class SafeOutput:
    """
    Write an output folder or bag aside and rename it into place when complete.

    Parameters
    ----------
    target : str or pathlib.Path
        Folder, bag or file to produce.
    kind : {'folder', 'bag', 'file'}
        See :func:`check_output`.
    inputs : iterable of path-like
        Bags and config files read by the run.
    option : str
        Option name for messages.
    command : str
        Recorded in the marker (``'vibtx report'``).
    first_line : str
        ``kind='file'``: the first line of what the command writes (see :func:`check_output`).
    signature, ours, suffixes
        ``kind='file'``: see :func:`check_output`.

    Attributes
    ----------
    kept : list of pathlib.Path
        Files of the earlier output that were changed since we wrote them, moved aside
        by :meth:`commit` instead of being removed.

    Notes
    -----
    Construction checks the target and takes the lock (raising :class:`OutputError`),
    so a command builds its ``SafeOutput`` before any work. Use as a context manager:
    leaving it without :meth:`commit` (an error, Ctrl-C) removes the temporary output
    and leaves the target untouched.

    Examples
    --------
    >>> with SafeOutput('report', inputs=[bag]) as out:    # doctest: +SKIP
    ...     write_report(result, out.path)
    ...     out.commit()
    """

    def __init__(self, target: str | Path, *, kind: str = 'folder',
                 inputs: Iterable[str | Path] = (), option: str = '--out',
                 command: str = 'vibtx', first_line: str = '', signature: bytes = b'',
                 ours: Callable[[Path], bool] | None = None, suffixes: Iterable[str] = ()):
        self.kind = kind
        self.option = option
        self.command = command
        self.kept: list[Path] = []
        self._inputs = [Path(p) for p in inputs]
        self._check = {'kind': kind, 'inputs': self._inputs, 'option': option,
                       'first_line': first_line, 'command': command, 'signature': signature,
                       'ours': ours, 'suffixes': tuple(suffixes)}
        self.target = check_output(target, **self._check)
        self.committed = False
        self._lock_fd: int | None = None
        self._tmp: Path | None = None
        self._dir: Path | None = None
        try:
            self.target.parent.mkdir(parents=True, exist_ok=True)
            self._lock()
        except OSError as exc:
            raise OutputError(f'{option} {_short(self.target)}: cannot write there '
                              f'({exc.strerror or exc})') from None
        try:
            # Checked again under the lock: another run may have finished in between.
            check_output(self.target, **self._check)
            self._clean_stale()
            # A bag is written inside the temporary folder under its final name:
            # rosbag2 storage files are named after their folder. A file is written
            # beside its target, so that the rename into place is atomic.
            # A file keeps its suffix (writers that go by it: matplotlib, pyuff).
            suffix = self.target.suffix if kind == 'file' else ''
            self._dir = self.target.parent / (
                f'.{self.target.name}{_TMP}{secrets.token_hex(4)}{suffix}')
            if kind == 'file':
                self._dir.touch(exist_ok=False)
                self._tmp = self._dir
            else:
                self._dir.mkdir()
                self._write_marker(self._dir, complete=False)
                self._tmp = self._dir if kind == 'folder' else self._dir / self.target.name
        except OSError as exc:
            self.close()
            raise OutputError(f'{option} {_short(self.target)}: cannot write there '
                              f'({exc.strerror or exc})') from None
        except BaseException:
            self.close()
            raise

    # -- public -------------------------------------------------------------------------
    @property
    def path(self) -> Path:
        """Where to write: the temporary folder (bag: the path to create)."""
        if self._tmp is None:
            raise OutputError(f'{self.option} {_short(self.target)}: output already closed')
        return self._tmp

    def commit(self, *, replace: bool = True) -> bool:
        """
        Rename the finished output into place.

        Parameters
        ----------
        replace : bool
            Replace an earlier output of ours at the target. With False (a run that
            failed), an existing earlier output is kept and this run's output discarded.

        Returns
        -------
        bool
            Whether the target now holds this run's output.
        """
        interrupt.check()   # asked to stop (maybe swallowed by a finalizer): never finish
        with _uninterrupted():
            return self._commit(replace)

    def _commit(self, replace: bool) -> bool:
        tmp, target = self.path, self.target
        if self.kind == 'file':
            if target.exists() and not replace:
                self._close()
                return False
            check_output(target, **self._check)  # still a file of ours, or none
            os.replace(tmp, target)
            self._tmp, self._dir, self.committed = None, None, True
            self._close()
            return True
        if self.kind == 'bag':
            if not tmp.exists():
                raise OutputError(f'{self.option} {_short(target)}: nothing was written')
            if target.exists() or target.is_symlink():
                raise OutputError(f'{self.option} {_short(target)}: appeared during the run; '
                                  "this run's bag was discarded")
            os.rename(tmp, target)
            self._tmp, self.committed = None, True
            self._close()
            return True
        self._write_marker(tmp, complete=True, files={
            n: _sha256(tmp / n) for n in sorted(_files(tmp) - {MARKER})
            if not (tmp / n).is_symlink()})
        earlier = target.exists() and any(target.iterdir())
        if earlier and not replace:
            self._close()
            return False
        old = None
        if earlier:
            if not is_our_output(target):
                raise OutputError(f'{self.option} {_short(target)}: changed during the run and '
                                  'is no longer only a vibtx output; nothing was replaced')
            old = target.parent / f'.{target.name}{_OLD}{secrets.token_hex(4)}'
            os.rename(target, old)
        try:
            os.rename(tmp, target)  # atomic; replaces an empty folder
        except OSError:
            if old is not None:
                os.rename(old, target)
            raise
        self._tmp, self._dir, self.committed = None, None, True
        if old is not None:
            self._remove_old(old)
        return True

    def _remove_old(self, old: Path) -> None:
        """Remove a set-aside earlier output: what we wrote; what was changed is kept."""
        changed = _changed(old)
        if changed:
            stamp = time.strftime('%Y%m%dT%H%M%S')
            kept = self.target.parent / f'{self.target.name}{_KEPT}{stamp}'
            k = 1
            while kept.exists() or kept.is_symlink():
                k += 1
                kept = self.target.parent / f'{self.target.name}{_KEPT}{stamp}-{k}'
            for name in changed:
                dst = kept / name
                dst.parent.mkdir(parents=True, exist_ok=True)
                os.rename(old / name, dst)
                self.kept.append(dst)
            print(f'{self.option} {_short(self.target)}: {len(changed)} file(s) changed since '
                  f'vibtx wrote them were kept, moved to {_short(kept)}: '
                  f'{", ".join(changed[:5])}{" ..." if len(changed) > 5 else ""}',
                  file=sys.stderr)
        shutil.rmtree(old, ignore_errors=True)

    def close(self) -> None:
        """Remove the uncommitted temporary output and release the lock."""
        with _uninterrupted():
            self._close()

    def _close(self) -> None:
        tmp, self._tmp, self._dir = self._dir, None, None
        if tmp is not None and tmp.is_file() and not tmp.is_symlink():
            tmp.unlink(missing_ok=True)
        elif tmp is not None and (tmp.exists() or tmp.is_symlink()):
            shutil.rmtree(tmp, ignore_errors=True)
        self._unlock()

    def __enter__(self) -> SafeOutput:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- internals ----------------------------------------------------------------------
    def _write_marker(self, folder: Path, *, complete: bool, files=None) -> None:
        doc = {'tool': 'vibtx', 'version': __version__, 'command': self.command,
               'complete': complete, 'files': dict(files or {})}
        write_json(folder / MARKER, doc)

    def _lock_path(self) -> Path:
        return self.target.parent / f'.{self.target.name}{_LOCK}'

    def _lock(self) -> None:
        path = self._lock_path()
        while True:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                os.close(fd)
                if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    raise OutputError(f'{self.option} {_short(self.target)}: another vibtx run '
                                      'is writing it now; try again when it has finished'
                                      ) from None
                raise
            # The lock file may have been removed by the run that held it: lock the
            # file that is there now, not an unlinked one.
            try:
                same = os.stat(path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                self._lock_fd = fd
                _OPEN.add(self)
                return
            os.close(fd)

    def _unlock(self) -> None:
        fd, self._lock_fd = self._lock_fd, None
        _OPEN.discard(self)
        if fd is None:
            return
        try:
            os.unlink(self._lock_path())
        except OSError:
            pass
        os.close(fd)

    def _clean_stale(self) -> None:
        """Remove temporary and set-aside folders an interrupted run of ours left."""
        parent, name = self.target.parent, self.target.name
        for tag in (_TMP, _OLD):
            for p in parent.glob(f'.{name}{tag}*'):
                if p.is_dir() and not p.is_symlink() and _marker(p) is not None:
                    if tag == _OLD:
                        self._remove_old(p)  # an earlier output: its changed files kept
                    else:
                        shutil.rmtree(p, ignore_errors=True)
                elif (self.kind == 'file' and tag == _TMP and p.is_file()
                      and not p.is_symlink()
                      and (p.stat().st_size == 0
                           or _ours(p, self._check['first_line'], self._check['signature'],
                                    self._check['ours']))):
                    p.unlink(missing_ok=True)  # a file of ours a killed run left
