"""Public names of a package, imported on first use (PEP 562).

``import certify`` and ``import octree`` stay fast: an entry point's module, and
with it Numba, SciPy or python-flint, is imported the first time the name is
used (``certify.certify_map``, ``from octree import build_map``), not when the
package is.

A public name never equals a submodule's name (the derivation is exported as
``derive_mechanism``, refinement as ``refine_map``): the import system binds a
submodule to its parent's attribute on first import, so a function under a
submodule's name would turn into the module. The rejected alternative, a
package class that refuses that binding, made ``import octree.refine as r``
and ``mock.patch("octree.refine.X")`` reach the function instead of the module.
"""
from __future__ import annotations

import importlib
import importlib.util
import sys


def attach(package: str, exports: dict[str, str]):
    """Make ``exports`` lazy attributes of ``package``.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    exports : dict
        Public name -> ``".submodule.attribute"`` (relative to the package) or
        ``"package.module.attribute"``.

    Returns
    -------
    (__getattr__, __dir__) : the package's module-level hooks (PEP 562).
    """
    module = sys.modules[package]
    clash = [n for n in exports if importlib.util.find_spec(f"{package}.{n}") is not None]
    if clash:
        raise ImportError(f"{package}: public names {clash} are also submodules")

    def __getattr__(name):
        where = exports.get(name)
        if where is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        sub, _, attr = where.rpartition(".")
        value = getattr(importlib.import_module(sub, package), attr)
        module.__dict__[name] = value
        return value

    def __dir__():
        return sorted(set(module.__dict__) | set(exports))

    return __getattr__, __dir__
