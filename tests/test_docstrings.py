"""The public API's docstrings in one style, numpydoc's, so that a documentation site
renders them: a Parameters section where there are parameters, Returns where there
is a value, Attributes for a record's fields, and Examples (which the doctests run).
The agent protocols' methods are interfaces: their sections, without examples."""

from __future__ import annotations

import dataclasses
import importlib
import inspect
from typing import Any

import pytest

import qlearn
from qlearn.application import applications
from qlearn.protocol import Agent, TableAgent

APPS = tuple(app.name for app in applications())


def _public() -> list[tuple[str, Any]]:
    """Every name of qlearn.__all__ and of each app's, and their classes' public methods."""
    modules = [("", qlearn)] + [
        (f"{a}.", importlib.import_module(f"qlearn.apps.{a}")) for a in APPS
    ]
    out = []
    for prefix, module in modules:
        out += _names(prefix, module)
    return out


def _names(prefix: str, module: Any) -> list[tuple[str, Any]]:
    out = []
    for name in module.__all__:
        obj = getattr(module, name)
        if name.startswith("__") or not callable(obj):
            continue
        name = prefix + name
        out.append((name, obj))
        if inspect.isclass(obj):
            for m, f in vars(obj).items():
                if not m.startswith("_") and (inspect.isfunction(f) or isinstance(f, classmethod)):
                    out.append((f"{name}.{m}", getattr(obj, m)))
    return out


def _missing(qualname: str, obj: Any) -> list[str]:
    doc = inspect.getdoc(obj) or ""
    has = {s for s in ("Parameters", "Returns", "Attributes", "Examples") if f"{s}\n---" in doc}
    protocol_method = qualname.split(".")[0] in ("Agent", "TableAgent") and "." in qualname
    wanted = set() if protocol_method else {"Examples"}
    if inspect.isclass(obj):
        if dataclasses.is_dataclass(obj) and not issubclass(obj, Exception):
            wanted.add("Attributes")
        elif obj not in (Agent, TableAgent) and not issubclass(obj, Exception):
            if len(inspect.signature(obj).parameters) > 0:
                wanted.add("Parameters")
        return sorted(wanted - has)
    sig = inspect.signature(obj)
    if [p for p in sig.parameters if p not in ("self", "cls")]:
        wanted.add("Parameters")
    if sig.return_annotation not in (None, "None", inspect.Signature.empty):
        wanted.add("Returns")
    return sorted(wanted - has)


PUBLIC = _public()


def test_the_public_api_is_all_here():
    names = {n for n, _ in PUBLIC}
    assert {"TabularAgent.fit", "value_iteration", "FiniteMDP.from_arrays", "DQN.fit"} <= names
    assert {"traffic.TrafficSignalEnv.step", "tictactoe.verify", "news.NewsProblem"} <= names


@pytest.mark.parametrize("qualname,obj", PUBLIC, ids=[n for n, _ in PUBLIC])
def test_every_public_name_has_numpydoc_sections(qualname, obj):
    assert not _missing(qualname, obj), f"{qualname} lacks {_missing(qualname, obj)}"


def test_the_check_can_fail():
    def undocumented(x: int) -> int:
        """Only a summary."""
        return x

    assert _missing("undocumented", undocumented) == ["Examples", "Parameters", "Returns"]
