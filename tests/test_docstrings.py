"""Every public module, function, class, method and property of the package has a docstring (issue 16:
the API reference is built from them by mkdocstrings, so an object without one is an empty entry)."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import elmap_cvx


def _modules() -> list:
    names = [elmap_cvx.__name__]
    names += [m.name for m in pkgutil.walk_packages(elmap_cvx.__path__, prefix="elmap_cvx.")]
    return [importlib.import_module(n) for n in names if n.rsplit(".", 1)[-1] != "__main__"]


def _public(name: str) -> bool:
    return not name.startswith("_")


def _undocumented() -> list[str]:
    missing = []
    for mod in _modules():
        if not (mod.__doc__ or "").strip():
            missing.append(mod.__name__)
        for name, obj in vars(mod).items():
            if not _public(name) or getattr(obj, "__module__", None) != mod.__name__:
                continue
            if not (inspect.isfunction(obj) or inspect.isclass(obj)):
                continue
            if not (inspect.getdoc(obj) or "").strip():
                missing.append(f"{mod.__name__}.{name}")
            if not inspect.isclass(obj):
                continue
            for attr, member in vars(obj).items():
                if not _public(attr):
                    continue
                func = member.fget if isinstance(member, property) else member
                if isinstance(func, (staticmethod, classmethod)):
                    func = func.__func__
                if inspect.isfunction(func) and not (func.__doc__ or "").strip():
                    missing.append(f"{mod.__name__}.{name}.{attr}")
    return missing


def test_every_public_object_has_a_docstring() -> None:
    missing = _undocumented()
    assert not missing, f"{len(missing)} public objects without a docstring: {missing}"


def test_the_check_sees_a_missing_docstring() -> None:
    """The walk above must find an undocumented public method (else the test passes vacuously)."""

    class Probe:
        def visible(self) -> None:
            pass

    Probe.__module__ = "elmap_cvx.constraints"
    import elmap_cvx.constraints as constraints

    constraints.Probe = Probe  # type: ignore[attr-defined]
    try:
        assert "elmap_cvx.constraints.Probe.visible" in _undocumented()
    finally:
        del constraints.Probe  # type: ignore[attr-defined]
