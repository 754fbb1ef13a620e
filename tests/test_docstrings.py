"""Every public function and method of the packages documents each of its parameters by name (in the spirit of
python-control's docstring test): a reader of ``help()`` learns what every argument is."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import pytest

PACKAGES = ("plant", "drrac_ctrl")


def _modules():
    for package in PACKAGES:
        root = importlib.import_module(package)
        yield root
        for info in pkgutil.walk_packages(root.__path__, prefix=f"{package}."):
            if info.name.endswith("__main__"):
                continue
            yield importlib.import_module(info.name)


def _public_callables():
    seen = set()
    for module in _modules():
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                continue
            if inspect.isfunction(obj):
                items = [(f"{module.__name__}.{name}", obj)]
            elif inspect.isclass(obj):
                items = [
                    (f"{module.__name__}.{name}.{attr}", fn)
                    for attr, fn in vars(obj).items()
                    if not attr.startswith("_") and inspect.isfunction(fn)
                ]
            else:
                continue
            for qualname, fn in items:
                if id(fn) not in seen:
                    seen.add(id(fn))
                    yield qualname, fn


def _undocumented(fn) -> list[str]:
    doc = inspect.getdoc(fn) or ""
    params = [p for p in inspect.signature(fn).parameters.values() if p.name not in ("self", "cls")]
    return [p.name for p in params if not re.search(rf"(?<![\w.]){re.escape(p.name.lstrip('*'))}\b", doc)]


CALLABLES = sorted(_public_callables())


@pytest.mark.parametrize("qualname,fn", CALLABLES, ids=[q for q, _ in CALLABLES])
def test_public_callable_documents_its_parameters(qualname, fn):
    assert inspect.getdoc(fn), f"{qualname} has no docstring"
    missing = _undocumented(fn)
    assert not missing, f"{qualname}: the docstring does not name {', '.join(missing)}"
