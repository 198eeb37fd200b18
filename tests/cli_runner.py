"""``udom ...`` run in this process: the same ``octree.cli.main`` a terminal runs,
without a new interpreter importing Numba and loading every kernel again (a
few seconds a call). The result has what the tests read of a subprocess:
``returncode``, ``stdout`` and ``stderr``. The entry point itself
(``python -m octree``) is tested by a subprocess in tests/test_new_user.py."""
import contextlib
import io
import subprocess

from octree.cli import main


def udom(*args):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main([str(a) for a in args])
        except SystemExit as exc:          # argparse's own errors and --help
            rc = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    return subprocess.CompletedProcess(list(args), rc, out.getvalue(), err.getvalue())
