"""Command-line options generated from the config dataclasses' fields.

A config field's attribute docstring (the string literal on the line after it) is its one
description: :func:`add_fields` makes it the option's help text, the field's default the
option's default (shown in the help), its annotation the option's type (``bool``: a flag) and,
where the field has a fixed set of values (the class's ``CHOICES`` or a ``Literal``), its
choices. So an option that sets a config field is described and defaulted in one place.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import functools
import inspect
import re
import textwrap
import types
import typing
from collections.abc import Iterable, Mapping


@functools.cache
def field_docs(cls: type) -> dict[str, str]:
    """``{field: docstring}`` of a dataclass, each docstring on one line."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    node = tree.body[0]
    assert isinstance(node, ast.ClassDef), cls
    body = node.body
    docs = {}
    for node, after in zip(body, body[1:]):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(after, ast.Expr)
            and isinstance(after.value, ast.Constant)
            and isinstance(after.value.value, str)
        ):
            docs[node.target.id] = " ".join(after.value.value.split())
    return docs


def field_doc(cls: type, name: str) -> str:
    docs = field_docs(cls)
    if name not in docs:
        raise KeyError(f"{cls.__name__}.{name} has no attribute docstring")
    return docs[name]


def field_default(cls: type, name: str):
    """The default of a dataclass field (None where it has none)."""
    f = _fields(cls)[name]
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return None


def add_fields(
    parser,
    cls: type,
    names: Mapping[str, str] | Iterable[str],
    **overrides: dict,
) -> None:
    """Add one option per field of ``cls`` in ``names`` (``{field: flag}``, or field names
    whose flag is ``--field-name``). ``overrides[field]`` holds ``add_argument`` arguments that
    replace the generated ones (a bounded ``type``, ``default=None`` for "not given"...), and
    two of its own: ``more``, text appended to the docstring, and ``default_text``, what the
    help says the default is when that is not the value itself."""
    flags = dict(names) if isinstance(names, Mapping) else {n: _flag(n) for n in names}
    unknown = set(overrides) - set(flags)
    if unknown:
        raise TypeError(f"overrides of fields not added: {', '.join(sorted(unknown))}")
    for name, flag in flags.items():
        kw = option_kwargs(cls, name, **overrides.get(name, {}))
        parser.add_argument(flag, **kw)


def option_kwargs(cls: type, name: str, more: str = "", default_text: str | None = None, **kw):
    """The ``add_argument`` keyword arguments of field ``name`` (see :func:`add_fields`)."""
    hint = typing.get_type_hints(cls)[name]
    default = kw.get("default", None if kw.get("required") else field_default(cls, name))
    base, literal = _base_type(hint)
    choices = getattr(cls, "CHOICES", {}).get(name, literal)
    out: dict = {}
    if base is bool and "type" not in kw and "action" not in kw:
        out["action"] = argparse.BooleanOptionalAction if default else "store_true"
    elif "action" not in kw or kw["action"] in ("store", "append"):
        if "type" not in kw and choices is None:
            if base not in (int, float, str):
                raise TypeError(f"{cls.__name__}.{name}: give the option a type")
            if base is not str:  # argparse's own: the text as it is
                out["type"] = base
        if choices is not None:
            out["choices"] = list(choices)
    if not kw.get("required"):
        out["default"] = default
    text = field_doc(cls, name)
    if default is None:  # "...; None: X" says what unset means: the default shown
        text, unset = _none_clause(text)
        default_text = unset if default_text is None else default_text
    text += more
    if default_text is not None:
        text += f" (default: {default_text})"
    elif default is not None and default is not False:
        text += f" (default: {_show(default)})"
    out["help"] = text.replace("%", "%%")
    out.update(kw)
    return out


def _none_clause(doc: str) -> tuple[str, str | None]:
    """``doc`` without its closing ``; None: X`` or ``(None: X)`` clause, and ``X`` (None
    where it has none): the help shows it as the default."""
    m = re.search(r"(?:; None: (?P<a>[^;]+)|\s*\(None: (?P<b>[^()]+)\))$", doc)
    if m is None:
        return doc, None
    return doc[: m.start()], m.group("a") or m.group("b")


def add_alias(parser, new: str, old: str) -> None:
    """``old``, a hidden second spelling of the option ``new`` (same destination and parsing;
    kept so that existing scripts still work)."""
    action = next(a for a in parser._actions if new in a.option_strings)
    kw: dict = {"dest": action.dest, "default": argparse.SUPPRESS, "help": argparse.SUPPRESS}
    if isinstance(action, argparse._StoreAction):
        kw.update(type=action.type, choices=action.choices, metavar=action.metavar)
    else:
        kw["action"] = type(action)
    parser.add_argument(old, **kw)


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


@functools.cache
def _fields(cls: type) -> dict[str, dataclasses.Field]:
    return {f.name: f for f in dataclasses.fields(cls)}


def _base_type(hint) -> tuple[object, tuple | None]:
    """``(type, Literal values or None)`` of an annotation, ``X | None`` read as ``X``."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(args) == 1:
            hint = args[0]
    if typing.get_origin(hint) is typing.Literal:
        values = typing.get_args(hint)
        return type(values[0]), values
    return hint, None


def _show(value) -> str:
    if isinstance(value, (tuple, list)):
        return ",".join(_show(v) for v in value)
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)
