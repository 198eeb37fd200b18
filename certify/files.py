"""Files written whole or not at all."""
from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager


@contextmanager
def replaced(path, suffix: str = "", binary: bool = True):
    """A file object whose contents replace ``path`` when the block ends.

    It is a temporary file in ``path``'s folder (created if missing), renamed
    over ``path`` on success, so a reader never sees a half-written file and
    an interrupted writer leaves none; on any exception it is removed.
    ``tempfile.mkstemp`` makes the file private (0600): it gets the user's
    usual mode (``0666`` minus the umask) before the rename.

    Examples
    --------
    >>> import os, tempfile
    >>> p = os.path.join(tempfile.mkdtemp(), "a.txt")
    >>> with replaced(p, binary=False) as fh:
    ...     _ = fh.write("whole")
    >>> open(p).read()
    'whole'
    """
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".udom-", suffix=suffix, dir=folder)
    try:
        with os.fdopen(fd, "wb" if binary else "w") as fh:
            yield fh
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
