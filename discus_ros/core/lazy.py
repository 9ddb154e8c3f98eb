"""
Package faces that import their modules on first use (PEP 562).

A face (a package's ``__init__.py``) names the package's public API; with
:func:`lazy_face` a name is imported from the module defining it when first used and kept
in the package's namespace, so importing a package, or one of its modules, costs no more
than that module.
"""

import importlib
import sys


def lazy_face(package, names):
    """
    Return the ``__getattr__`` and ``__dir__`` of a package face.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    names : dict
        Each public name -> the module of the package defining it (``'solve'`` for
        ``package.solve``).

    """
    def __getattr__(name):
        module = names.get(name)
        if module is None:
            raise AttributeError(f'module {package!r} has no attribute {name!r}')
        value = getattr(importlib.import_module(f'{package}.{module}'), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__():
        return sorted(set(names) | set(vars(sys.modules[package])))
    return __getattr__, __dir__
