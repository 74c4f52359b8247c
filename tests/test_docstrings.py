"""Docstrings of the public API, checked as python-control checks its own.

Every public function, class and method reachable from a module's ``__all__`` has a docstring,
and a numpydoc ``Parameters`` section that names each of its parameters when it takes any.
(ruff's pydocstyle rules, numpy convention, check the form in ``make test``.)
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import pytest

import electrolocation

#: Optional dependencies: modules that need them are checked only when they import.
_OPTIONAL = ("gymnasium", "stable_baselines3", "dask", "distributed", "zarr", "slycot",
             "skfem", "triangle", "nidaqmx", "serial", "linuxcnc")


def _modules():
    for info in pkgutil.walk_packages(electrolocation.__path__, "electrolocation."):
        if any(part.startswith("_") for part in info.name.split(".")[1:]):
            continue
        try:
            yield importlib.import_module(info.name)
        except ImportError as error:
            if getattr(error, "name", "") and error.name.split(".")[0] in _OPTIONAL:
                continue
            raise


def _documented_names(doc: str) -> set[str]:
    match = re.search(r"^\s*Parameters\n\s*-{3,}\n(.*?)(?:^\s*\n\s*\S[^\n]*\n\s*-{3,}\n|\Z)",
                      doc, flags=re.M | re.S)
    if not match:
        return set()
    names: set[str] = set()
    for line in match.group(1).splitlines():
        head = re.match(r"^\s{0,8}(\*{0,2}[A-Za-z_][\w, *]*?)\s*(?::|$)", line)
        if head and not line.startswith(" " * 9):
            for name in head.group(1).split(","):
                names.add(name.strip().lstrip("*"))
    return names


def _parameters(obj) -> list[str]:
    try:
        signature = inspect.signature(obj)
    except (TypeError, ValueError):
        return []
    return [name for name, p in signature.parameters.items()
            if name not in ("self", "cls") and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
            and not name.startswith("_")]


def _public_objects():
    seen: set[int] = set()
    for module in _modules():
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name, None)
            if obj is None or id(obj) in seen or not (inspect.isfunction(obj)
                                                      or inspect.isclass(obj)):
                continue
            if not getattr(obj, "__module__", "").startswith("electrolocation"):
                continue
            seen.add(id(obj))
            yield f"{obj.__module__}.{obj.__qualname__}", obj
            if inspect.isclass(obj):
                for attr, member in vars(obj).items():
                    if attr.startswith("_") or not inspect.isfunction(member):
                        continue
                    yield f"{obj.__module__}.{obj.__qualname__}.{attr}", member


def _problems() -> list[str]:
    found = []
    for label, obj in _public_objects():
        doc = inspect.getdoc(obj) if not inspect.isclass(obj) else obj.__doc__
        if not doc or not doc.strip():
            found.append(f"{label}: no docstring")
            continue
        doc = inspect.cleandoc(doc)
        target = obj
        if inspect.isclass(obj):
            if issubclass(obj, BaseException) or _is_protocol(obj):
                continue
            target = obj.__init__ if "__init__" in vars(obj) else obj
            if _is_pydantic(obj):
                continue  # fields are documented by their Field(description=...)
        wanted = _parameters(target)
        if not wanted:
            continue
        missing = [name for name in wanted if name not in _documented_names(doc)]
        if missing:
            found.append(f"{label}: Parameters section lacks {', '.join(missing)}")
    return found


def _is_protocol(cls) -> bool:
    return bool(getattr(cls, "_is_protocol", False))


def _is_pydantic(cls) -> bool:
    return hasattr(cls, "model_fields")


def test_public_api_is_documented_with_its_parameters():
    problems = _problems()
    assert not problems, f"{len(problems)} docstring problems:\n" + "\n".join(problems)


@pytest.mark.parametrize("doc, names", [
    ("Summary.\n\nParameters\n----------\na : int\n    First.\nb, c : float\n    Two.\n",
     {"a", "b", "c"}),
    ("Summary.\n\nParameters\n----------\nx\n    Bare name.\n\nReturns\n-------\nint\n",
     {"x"}),
    ("Summary without sections.", set()),
])
def test_the_parameters_parser_reads_numpydoc(doc, names):
    assert _documented_names(doc) == names
