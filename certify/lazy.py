"""Public names of a package, imported on first use (PEP 562).

``import certify`` and ``import octree`` stay fast: an entry point's module, and
with it Numba, SciPy or python-flint, is imported the first time the name is
used (``certify.certify_map``, ``from octree import build_map``), not when the
package is.

Two public functions share their name with a submodule: ``certify.derive`` and
``octree.refine``. Python binds a submodule to its parent's attribute when the
submodule is first imported, which would turn ``certify.derive`` into the module
after any ``from certify.derive import ...``; :func:`attach` keeps the function
under the name. The modules stay importable as usual
(``from certify.derive import discriminant_factors``); only
``import certify.derive as d`` gives the function (it reads the attribute).
"""
from __future__ import annotations

import importlib
import sys
import types


class _Package(types.ModuleType):
    """A package whose public functions keep the names of same-named submodules."""

    def __setattr__(self, name, value):
        # the import system's binding of a submodule (importlib._bootstrap) is
        # skipped for a name that is a public function of the package
        if isinstance(value, types.ModuleType) and name in self.__dict__.get(
                "_lazy_exports", {}):
            return
        super().__setattr__(name, value)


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
    module.__class__ = _Package
    module.__dict__["_lazy_exports"] = dict(exports)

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
