"""Public signatures of the ROS-free core carry no ``Any`` (mypy checks the rest: make lint)."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import fmcw_radar.core as core

_ANY = re.compile(r'\bAny\b')


def _public_callables(module: object) -> list[tuple[str, object]]:
    """Functions and methods (``__init__`` included) defined in ``module``, by qualified name."""
    found: list[tuple[str, object]] = []
    for name, value in vars(module).items():
        if name.startswith('_') or getattr(value, '__module__', None) != module.__name__:
            continue
        if inspect.isfunction(value):
            found.append((name, value))
        elif inspect.isclass(value):
            found.append((name, value))  # its annotated attributes
            for attribute, member in vars(value).items():
                if attribute.startswith('_') and attribute != '__init__':
                    continue
                if isinstance(member, staticmethod | classmethod):
                    member = member.__func__
                if isinstance(member, property):
                    member = member.fget
                if inspect.isfunction(member):
                    found.append((f'{name}.{attribute}', member))
    return found


def test_public_core_signatures_carry_no_any() -> None:
    offenders = []
    for info in pkgutil.walk_packages(core.__path__, 'fmcw_radar.core.'):
        module = importlib.import_module(info.name)
        for label, item in _public_callables(module):
            for name, annotation in inspect.get_annotations(item).items():
                if not name.startswith('_') and _ANY.search(str(annotation)):
                    offenders.append(f'{info.name}.{label} {name}: {annotation}')
    assert not offenders, ('Any in public core signatures (use the concrete type, a Protocol, '
                           'or object):\n' + '\n'.join(offenders))


def test_the_check_sees_an_any() -> None:
    """The scan finds what it looks for (a module-level function annotated with Any)."""
    import types

    module = types.ModuleType('probe')
    source = 'from typing import Any\ndef f(x: Any) -> int:\n    return 0\n'
    exec(compile(source, 'probe', 'exec'), module.__dict__)
    module.f.__module__ = 'probe'
    (label, function), = _public_callables(module)
    assert label == 'f' and _ANY.search(str(inspect.get_annotations(function)['x']))
