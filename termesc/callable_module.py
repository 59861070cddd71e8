"""Stage packages that can be called like the functions of the public API they are named after.

``termesc.verify`` is a function of :mod:`termesc` until the package ``termesc.verify`` is
imported; Python then puts the package where the function was. Making the package callable
keeps ``termesc.verify(structure, document)`` working either way (the same for ``simulate``
and ``render``).

>>> import sys, types
>>> module = types.ModuleType("demo")
>>> sys.modules["demo"] = module
>>> make_callable("demo", lambda x: x + 1)
>>> sys.modules["demo"](41)
42
"""

from __future__ import annotations

import sys
import types
from collections.abc import Callable
from typing import Any


def make_callable(module_name: str, function: Callable[..., Any]) -> None:
    """Calling the module ``module_name`` calls ``function``."""

    class CallableModule(types.ModuleType):
        def __call__(self, *args: Any, **kwargs: Any) -> Any:
            return function(*args, **kwargs)

    CallableModule.__name__ = f"{module_name}.CallableModule"
    sys.modules[module_name].__class__ = CallableModule
