"""The options several ``udom`` commands share, each declared once: the mechanism
(``--mechanism``, ``--param``, ``--mode``), the RPR-2PRR's ``--geometry``, a design
grid's (``udom atlas``, ``udom cells``), a picture's ``--plot`` and the report's
``--json`` and ``--quiet``. Each function adds its options to one sub-command's parser,
in the order its ``--help`` lists them; an option one command alone has stays with it."""
from __future__ import annotations

BUILT_INS = "rpr2prr, the default; 3rpr; fivebar"


def add_mechanism_option(p, built_ins: str = BUILT_INS) -> None:
    """``--mechanism``: a built-in by name or a ``.toml`` file; ``built_ins``, the
    names a command takes (``udom cells`` derives the RPR-2PRR's structure only)."""
    p.add_argument("--mechanism", default=None,
                   help=f"a built-in ({built_ins}) or a .toml file (see docs/mechanisms.md)")


def add_mechanism_options(p, modes: bool = False) -> None:
    """``--mechanism`` and its ``--param``; with ``modes``, ``--mode`` (one working
    mode of a workspace map)."""
    add_mechanism_option(p)
    p.add_argument("--param", default=None,
                   help="geometry parameters NAME=VALUE,... (exact decimals or "
                   "fractions; for rpr2prr the same as --geometry)")
    if modes:
        p.add_argument("--mode", type=int, default=0,
                       help="working mode of a workspace map (index into 'udom derive'"
                       "'s list; default 0; all modes agree where the derivation "
                       "proves it)")


def add_design_options(p, vary_help: str, built_ins: str = BUILT_INS) -> None:
    """A grid or plane of designs: ``--mechanism``, the parameters that vary
    (``--vary``, required, read by the command) and the ``--param`` held fixed."""
    add_mechanism_option(p, built_ins)
    p.add_argument("--vary", required=True, help=vary_help)
    p.add_argument("--param", default=None,
                   help="the other parameters, fixed: NAME=VALUE,... (default: the "
                        "mechanism's)")


def add_geometry_option(p) -> None:
    """The RPR-2PRR's ``--geometry`` (the paper's robot; another mechanism takes
    ``--param``)."""
    p.add_argument("--geometry", help="l2=3,l3=3,a=1,b=1 (the paper's, default)")


def add_plot_option(p, what: str) -> None:
    """``--plot FILE``: ``what`` (e.g. "draw the slice") to a picture; the command's
    ``outputs`` default names it for :func:`octree.cli.outputs.check_outputs`."""
    p.add_argument("--plot", default=None, help=f"{what} to FILE.png (or .pdf, .svg)")


def add_json_option(p) -> None:
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")


def add_quiet_option(p) -> None:
    p.add_argument("--quiet", action="store_true", help="no progress display")


def add_report_options(p) -> None:
    """``--json`` and ``--quiet``, in that order."""
    add_json_option(p)
    add_quiet_option(p)
