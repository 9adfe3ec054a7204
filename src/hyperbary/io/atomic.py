"""Outputs that are never half-written: :func:`atomic_output` and :func:`output_transaction`.

Every writer of the package (points, meshes, PNGs, warped images, animations,
the CLI's pictures) writes into a temporary file in the destination's folder
and renames it into place (``os.replace``, atomic on POSIX and Windows) only
when the writing succeeded; a failure removes the temporary file and leaves
whatever was at the destination untouched.

Inside :func:`output_transaction` the renames wait for the end of the block:
a command that writes several files either replaces all of them or none
(the CLI runs every command in one).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import threading
from pathlib import Path

__all__ = ["atomic_output", "output_transaction", "same_file"]

_state = threading.local()


def same_file(a, b):
    """Whether two paths name the same existing file (hard links and symlinks too)."""
    try:
        return os.path.samefile(a, b)
    except (OSError, TypeError, ValueError):
        return False


@contextlib.contextmanager
def output_transaction():
    """Defer the renames of every :func:`atomic_output` in the block to its successful end.

    Examples
    --------
    >>> import os, tempfile
    >>> d = tempfile.mkdtemp()
    >>> try:
    ...     with output_transaction():
    ...         with atomic_output(os.path.join(d, "a.txt")) as tmp:
    ...             _ = open(tmp, "w").write("a")
    ...         raise RuntimeError("the second output failed")
    ... except RuntimeError:
    ...     pass
    >>> os.listdir(d)                 # neither a.txt nor a temporary file
    []
    """
    outer = getattr(_state, "pending", None)
    if outer is not None:                 # nested: the outermost transaction commits
        yield
        return
    _state.pending = []
    try:
        yield
    except BaseException:
        for tmp, _ in _state.pending:
            _remove(tmp)
        raise
    else:
        pending = _state.pending
        for i, (tmp, dest) in enumerate(pending):
            try:
                os.replace(tmp, dest)
            except OSError:
                for t, _ in pending[i:]:
                    _remove(t)
                raise
    finally:
        _state.pending = None


def _remove(path):
    with contextlib.suppress(OSError):
        os.unlink(path)


@contextlib.contextmanager
def atomic_output(path):
    """A temporary path beside ``path``, renamed to ``path`` when the block succeeds.

    The temporary name keeps ``path``'s suffix (writers that choose the
    format by suffix still work) and starts with a dot.  On an exception the
    temporary file is removed and ``path`` is untouched.

    Yields
    ------
    pathlib.Path

    Examples
    --------
    >>> import os, tempfile
    >>> p = os.path.join(tempfile.mkdtemp(), "out.txt")
    >>> _ = open(p, "w").write("kept")
    >>> try:
    ...     with atomic_output(p) as tmp:
    ...         _ = open(tmp, "w").write("half")
    ...         raise ValueError("failed while writing")
    ... except ValueError:
    ...     pass
    >>> open(p).read(), sorted(os.listdir(os.path.dirname(p)))
    ('kept', ['out.txt'])
    """
    dest = Path(path)
    if dest.is_dir():
        raise IsADirectoryError(f"output {dest} is a directory")
    folder = dest.parent if str(dest.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=f".tmp{dest.suffix}", dir=folder)
    os.close(fd)
    tmp = Path(tmp)
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(tmp, 0o666 & ~mask)          # the permissions a plain open() would have given
    try:
        yield tmp
    except BaseException:
        _remove(tmp)
        raise
    pending = getattr(_state, "pending", None)
    if pending is not None:
        pending.append((tmp, dest))
        return
    try:
        os.replace(tmp, dest)
    except OSError:
        _remove(tmp)
        raise
