"""Options as tables: each field of an options dataclass is declared once, with
its default, its domain, its unit and its meaning, and everything else is made
from that one row: the bounds check (:class:`OptionTable`), the CLI flags
(``riskplan.cli.option_flags``) and the documentation tables (:func:`rows`).

Domains use the notation of the C++ option tables (an interval: ``"[0, 1]"``,
``"(0, inf)"``, ``"[1, 1000]"``) and are checked by the C++ core's one checker,
``riskplan._core.domain_problem``, so that AO-RRT's options (C++) and the
Python ones reject values with the same words. A tuple field's domain applies
to each element; ``length`` fixes its size. ``domain=""`` means no bound (a
nested options table, a name, a flag)::

    @dataclass(frozen=True)
    class SensorOptions(OptionTable):
        range_m: float = option(12.0, "(0, inf)", "m", "farthest return")
        bins: int = option(16, "[4, 4096]", "-", "bearing sectors")

        def cross_checks(self):      # optional: rules that relate fields
            return [] if self.bins % 4 == 0 else [f"bins must be a multiple of 4, got {self.bins}"]
"""

from __future__ import annotations

import dataclasses
from dataclasses import MISSING, dataclass
from typing import ClassVar

import numpy as np

from riskplan import _core


def option(default=MISSING, domain: str = "", unit: str = "-", doc: str = "", *, length: int | None = None,
           default_factory=MISSING):
    """A dataclass field with its table row: ``domain`` (interval text or ""), ``unit``, ``doc``; ``length``
    for a tuple of that many values."""
    metadata = {"domain": domain, "unit": unit, "doc": doc, "length": length}
    if default_factory is not MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def _value_problem(name: str, value, domain: str, kind) -> str:
    """One value against its field: the type its default has, and the domain."""
    if kind is bool:
        return "" if isinstance(value, bool) else f"{name} must be true or false, got {value!r}"
    if kind is int and (isinstance(value, bool) or not isinstance(value, int)):
        return f"{name} must be an integer, got {value!r}"
    if kind is float and (isinstance(value, bool) or not isinstance(value, (int, float))):
        return f"{name} must be a number, got {value!r}"
    if not domain:
        return ""
    if kind is int and not -(2 ** 53) <= value <= 2 ** 53:
        return f"{name} is out of range, got {value}"
    problem = _core.domain_problem(domain, float(value))
    return f"{name} {problem}" if problem else ""


def field_problems(obj) -> list:
    """Every field of the options dataclass ``obj`` that breaks its table row, as "name must be ..." texts."""
    problems = []
    for f in dataclasses.fields(obj):
        if "domain" not in f.metadata:
            continue
        value, domain, length = getattr(obj, f.name), f.metadata["domain"], f.metadata["length"]
        default = f.default if f.default is not MISSING else None
        if length is not None or isinstance(default, tuple):
            if not isinstance(value, (tuple, list, np.ndarray)) or (length is not None and len(value) != length):
                problems.append(f"{f.name} must be {length or 'a tuple of'} values, got {value!r}")
                continue
            if default and type(default[0]) not in (int, float, bool):
                continue  # a tuple of tuples (pairs): its table checks it in cross_checks
            kind = type(default[0]) if default else float
            problems += [p for v in value if (p := _value_problem(f.name, v, domain, kind))][:1]
        elif type(default) in (int, float, bool):
            kind = float if type(default) is float else type(default)
            if p := _value_problem(f.name, value, domain, kind):
                problems.append(p)
        elif domain and isinstance(value, (int, float)) and (p := _value_problem(f.name, value, domain, float)):
            problems.append(p)
    return problems


@dataclass(frozen=True)
class OptionTable:
    """Base of the options dataclasses: checks every field against its row after construction and raises one
    error naming the table and each problem. Subclasses may add ``cross_checks()`` (a list of texts), name
    themselves in messages (``table_name``, default the class name) and raise a ValueError subclass
    (``table_error``)."""

    table_name: ClassVar[str] = ""
    table_error: ClassVar[type] = ValueError

    def __post_init__(self):
        problems = field_problems(self)
        if not problems:
            problems = list(self.cross_checks())
        if problems:
            raise self.table_error(f"{self.table_name or type(self).__name__}: " + "; ".join(problems))

    def cross_checks(self) -> list:
        return []

    def to_dict(self) -> dict:
        """The options as plain data (nested tables as dicts, tuples as lists)."""
        return {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)}


def _plain(value):
    if hasattr(value, "to_dict"):
        return value.to_dict()
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def rows(cls) -> list:
    """[(name, default, domain, unit, doc)] of an options dataclass, the shape of ``_core.AoRrtOptions.fields()``."""
    out = []
    for f in dataclasses.fields(cls):
        if "domain" not in f.metadata:
            continue
        default = f.default if f.default is not MISSING else f.default_factory()
        out.append((f.name, default, f.metadata["domain"], f.metadata["unit"], f.metadata["doc"]))
    return out


def from_overrides(cls, overrides: dict | None, where: str = ""):
    """An options table from nested overrides ({"objective": {"w_risk": 5}}): nested tables from dicts, unknown
    keys refused with the names that exist (ValueError)."""
    overrides = dict(overrides or {})
    names = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(overrides) - set(names))
    if unknown:
        raise ValueError(f"{where or cls.__name__}: unknown option {unknown[0]!r} (known: {', '.join(names)})")
    kwargs = {}
    for key, value in overrides.items():
        f = names[key]
        default = f.default if f.default is not MISSING else (
            f.default_factory() if f.default_factory is not MISSING else None)
        if isinstance(value, dict) and dataclasses.is_dataclass(default):
            value = from_overrides(type(default), value, f"{where or cls.__name__}.{key}")
        elif isinstance(value, dict) and isinstance(default, _core.ControlOptions):
            value = _core.ControlOptions(**value)
        elif isinstance(value, list) and isinstance(default, tuple):
            value = tuple(value)
        kwargs[key] = value
    return cls(**kwargs)


__all__ = ["OptionTable", "field_problems", "from_overrides", "option", "rows"]
