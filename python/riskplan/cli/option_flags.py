"""Command-line flags made from option tables, so that a flag's help, default
and domain are the option's own (``_core.AoRrtOptions.fields()`` and
``riskplan.option_table.rows``) rather than retyped:

    flags = option_flags(parser, _core.AoRrtOptions.fields(), {"risk_weight": "--risk-weight"})
    overrides(args, flags)   # {"risk_weight": 5.0} for the flags given

A flag's value is checked by the options it becomes (one validator); its help
shows the option's unit, domain and default. A dotted ``path`` puts the value
into nested overrides (``"objective.w_risk"`` -> {"objective": {"w_risk": v}}).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class OptionFlag:
    flag: str          # "--scp-risk-weight"
    path: str          # where the value goes in the overrides: "objective.w_risk"
    dest: str          # argparse's attribute


def _type(default):
    if isinstance(default, bool):
        return None
    return type(default) if isinstance(default, (int, float, str)) else float


def _shown(default) -> str:
    if isinstance(default, tuple):
        return " ".join(_shown(v) for v in default)
    return f"{default:g}" if isinstance(default, float) else str(default)


def option_flags(parser, rows, flags: dict, prefix: str = "", choices: dict | None = None,
                 metavars: dict | None = None, keep_defaults: bool = False) -> list:
    """Add one flag per entry of ``flags`` ({field name: flag}) from the table ``rows`` [(name, default,
    domain, unit, doc)]; ``prefix`` is the dotted path of the table in the overrides ("objective."). A boolean
    field becomes a switch that sets it to the opposite of its default; a tuple field takes as many values.
    ``keep_defaults``: the flag's value is the field's default when not given (else None: "not given").
    Returns the OptionFlag list."""
    table = {r[0]: r for r in rows}
    out = []
    for name, flag in flags.items():
        _, default, domain, unit, doc = table[name]
        dest = (prefix + name).replace(".", "__")
        facts = [x for x in (unit if unit != "-" else "", domain, f"default {_shown(default)}") if x]
        help_text = f"{doc} ({'; '.join(facts)})".replace("%", "%%")
        value = default if keep_defaults else None
        if isinstance(default, bool):  # a switch says what giving it does: it turns the field the other way
            switch = f"turn off ({name}, on by default)" if default else f"turn on ({name}, off by default)"
            parser.add_argument(flag, dest=dest, action="store_const", const=not default, default=value,
                                help=f"{switch}: {doc}".replace("%", "%%"))
        elif isinstance(default, tuple):
            parser.add_argument(flag, dest=dest, type=_type(default[0]), nargs=len(default), default=value,
                                help=help_text, metavar=(metavars or {}).get(name))
        else:
            parser.add_argument(flag, dest=dest, type=_type(default), default=value, help=help_text,
                                choices=(choices or {}).get(name), metavar=(metavars or {}).get(name))
        out.append(OptionFlag(flag, prefix + name, dest))
    return out


def overrides(args, flags: list, into: dict | None = None) -> dict:
    """The nested overrides of the flags that were given (a copy of ``into`` with them set)."""
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in (into or {}).items()}
    for f in flags:
        value = getattr(args, f.dest)
        if value is None:
            continue
        value = tuple(value) if isinstance(value, list) else value
        *outer, last = f.path.split(".")
        node = out
        for key in outer:
            node = node.setdefault(key, {})
        node[last] = value
    return out


def options_from_flags(cls, args, flags: list, **more):
    """``cls(**overrides, **more)`` from the flags given; a value its table refuses is reported with the flag that
    set it ("--drift-per-m: SigmaRule: drift_per_m must be in [0, inf), got -1") as a RiskplanError."""
    from riskplan.errors import RiskplanError

    try:
        return cls(**overrides(args, flags), **more)
    except ValueError as e:
        named = [f.flag for f in flags if getattr(args, f.dest) is not None and f.path.split(".")[-1] in str(e)]
        raise RiskplanError(f"{', '.join(named)}: {e}" if named else str(e)) from None
