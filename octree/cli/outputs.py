"""Output paths: one check for every command, before any computation.

A command declares its outputs (``set_defaults(outputs={attribute: kind})``);
:func:`check_outputs` refuses a path that cannot be written in one line, so a
long run never fails at its last step.
"""
from __future__ import annotations

from certify.errors import InputError

#: what an output may be: a map file, a picture, or a folder of files
MAP_FILE, PLOT_FILE, FOLDER = "map", "plot", "folder"


def _plot_formats() -> dict:
    """The file formats matplotlib can write (extension -> description).

    On a fresh machine the first import of matplotlib builds its font cache and
    says so on stderr; that line would come before our one-line refusal, so the
    font manager's log is silenced for this import.
    """
    import logging
    log = logging.getLogger("matplotlib.font_manager")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        from matplotlib.backend_bases import FigureCanvasBase
    finally:
        log.setLevel(level)
    return FigureCanvasBase.get_supported_filetypes()


def _writable_folder(folder: str, what: str) -> None:
    import os
    import tempfile
    if not os.path.isdir(folder):
        raise InputError(f"{what}: the folder {folder} does not exist; create it first "
                         "or choose another path")
    try:
        # the one reliable test (permissions, read-only or special file systems):
        # create and remove a file where the output will go
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise InputError(f"{what}: cannot create a file in the folder {folder} "
                         f"({exc.strerror or exc}); choose another path")


def check_output(path: str, kind: str, option: str = "-o") -> None:
    """Refuse an output path that cannot be written, before any computation.

    Parameters
    ----------
    path : str
        The path the user gave.
    kind : ``MAP_FILE`` (a ``.npz`` map), ``PLOT_FILE`` (a picture in a format
        matplotlib writes: .png, .pdf, .svg, ...), ``FOLDER`` (created if
        missing, inside an existing folder), or an extension such as
        ``".parquet"`` for a file of another writer.
    option : str
        The option's name, for the message.

    Raises
    ------
    InputError
        The folder is missing or not writable, the path is a folder where a
        file is wanted (or a file where a folder is), or the extension is not
        one the writer supports.
    """
    import os
    what = f"{option} {path}"
    full = os.path.abspath(os.path.expanduser(path))
    if kind == FOLDER:
        if os.path.exists(full) and not os.path.isdir(full):
            raise InputError(f"{what}: is a file; {option} takes a folder")
        _writable_folder(full if os.path.isdir(full) else os.path.dirname(full), what)
        return
    if os.path.isdir(full):
        raise InputError(f"{what}: is a folder; {option} takes a file name")
    ext = os.path.splitext(full)[1].lower().lstrip(".")
    if kind == MAP_FILE and ext != "npz":
        raise InputError(f"{what}: a map is saved as .npz; use e.g. {option} map.npz")
    if kind.startswith(".") and ext != kind[1:].lower():
        raise InputError(f"{what}: this output is written as {kind}; use e.g. "
                         f"{option} out{kind}")
    # the usual formats need no import of matplotlib (half a second)
    if kind == PLOT_FILE and ext not in ("png", "pdf", "svg"):
        formats = _plot_formats()
        if ext not in formats:
            raise InputError(f"{what}: pictures are written as .png, .pdf, .svg (or "
                             f"{', '.join('.' + f for f in sorted(formats) if f not in ('png', 'pdf', 'svg'))}), "
                             f"not {'.' + ext if ext else 'a file without extension'}")
    _writable_folder(os.path.dirname(full), what)
    if os.path.exists(full) and not os.access(full, os.W_OK):
        raise InputError(f"{what}: the file exists and is not writable")


def check_outputs(args) -> None:
    """Every output of the command (its ``outputs`` default: attribute -> kind)."""
    for attr, kind in getattr(args, "outputs", {}).items():
        value = getattr(args, attr, None)
        if value:
            option = "--" + attr if attr != "output" else "-o"
            check_output(value, kind, option)
