"""Keyword options as posefair.v1.SmoothingOptions and StreamConfig: every field of those
messages is a keyword of the same name, read by the field's descriptor (the proto is the one
list). None leaves a field unset.

Enum options take a member (posefair.RobustLoss.ROBUST_LOSS_HUBER), its number, or its name
with or without the prefix, in any case ("huber", "ROBUST_LOSS_HUBER").
"""
from __future__ import annotations

import inspect
import numbers
from typing import Any, List, Mapping, Optional, Union

from google.protobuf import descriptor as _descriptor

from posefair import _messages
from posefair.errors import invalid_argument
from posefair.v1 import posefair_pb2 as pb

_FieldDescriptor = _descriptor.FieldDescriptor
SMOOTHING_FIELDS = tuple(pb.SmoothingOptions.DESCRIPTOR.fields)
# StreamConfig's own settings; its track_names and options are the stream's arguments.
STREAM_FIELDS = tuple(f for f in pb.StreamConfig.DESCRIPTOR.fields
                      if f.name not in ("track_names", "options"))


def _enum_value(field, value: Any) -> int:
    kind = _messages.enum_type(field.enum_type)
    if isinstance(value, str):
        prefix = field.enum_type.values[0].name.rsplit("_", 1)[0] + "_"  # "ROBUST_LOSS_"
        key = value.upper()
        for name in (key, prefix + key):
            if name in kind.__members__:
                return int(kind[name])
        raise invalid_argument(f"option {field.name}: {value!r} is not one of "
                               + ", ".join(kind.__members__))
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        return int(value)  # a number the server may not know is its to refuse
    raise invalid_argument(f"option {field.name}: {value!r} is not a {kind.__name__}")


def _scalar_value(field, value: Any) -> Any:
    kind = field.type
    if kind == _FieldDescriptor.TYPE_BOOL:
        if isinstance(value, (bool, int)) and value in (0, 1):
            return bool(value)
    elif kind in (_FieldDescriptor.TYPE_DOUBLE, _FieldDescriptor.TYPE_FLOAT):
        if isinstance(value, numbers.Real) and not isinstance(value, bool):
            return float(value)  # NaN and infinities are the server's to refuse, by name
    elif isinstance(value, numbers.Integral) and not isinstance(value, bool):
        return int(value)
    raise invalid_argument(f"option {field.name}: {value!r} is not a "
                           f"{_messages._python_type(field).__name__}")


def fill(message, fields, options: Mapping[str, Any]) -> None:
    """Sets `message`'s fields from `options` (only names among `fields`; None: unset)."""
    by_name = {f.name: f for f in fields}
    for name, value in options.items():
        field = by_name.get(name)
        if field is None:
            raise TypeError(f"unknown option {name!r}; the options are "
                            + ", ".join(by_name))
        if value is None:
            continue
        if field.type == _FieldDescriptor.TYPE_ENUM:
            value = _enum_value(field, value)
        else:
            value = _scalar_value(field, value)
        setattr(message, name, value)


def smoothing_options(options: Mapping[str, Any]) -> pb.SmoothingOptions:
    """SmoothingOptions from keywords named as its fields."""
    message = pb.SmoothingOptions()
    fill(message, SMOOTHING_FIELDS, options)
    return message


def split_stream_options(options: Mapping[str, Any]) -> pb.StreamConfig:
    """StreamConfig from keywords: StreamConfig's own fields by name (`method` is the
    StreamMethod), every other one a SmoothingOptions field of config.options."""
    config = pb.StreamConfig()
    own = {f.name for f in STREAM_FIELDS}
    fill(config, STREAM_FIELDS, {k: v for k, v in options.items() if k in own})
    fill(config.options, SMOOTHING_FIELDS, {k: v for k, v in options.items() if k not in own})
    return config


def _annotation(field) -> Any:
    kind = _messages._python_type(field)
    if field.type == _FieldDescriptor.TYPE_ENUM:
        return Optional[Union[kind, str, int]]
    return Optional[kind]


def keyword_parameters(fields) -> List[inspect.Parameter]:
    """The fields as keyword-only parameters defaulting to None, for __signature__."""
    return [inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=None,
                              annotation=_annotation(f)) for f in fields]


def describe(fields) -> str:
    """One line per option for a docstring: name, type, enum values."""
    lines = []
    for f in fields:
        kind = _messages._python_type(f)
        text = f"  {f.name}: {kind.__name__}"
        if f.type == _FieldDescriptor.TYPE_ENUM:
            text += " (" + ", ".join(kind.__members__) + ")"
        lines.append(text)
    return "\n".join(lines)


def with_options(function, *field_lists):
    """Gives `function` (which takes **options) a signature and a docstring listing every option
    of `field_lists` as a keyword, so help() and editors show them."""
    signature = inspect.signature(function)
    params = [p for p in signature.parameters.values() if p.kind != inspect.Parameter.VAR_KEYWORD]
    seen = {p.name for p in params}
    for fields in field_lists:
        for p in keyword_parameters(fields):
            if p.name not in seen:
                params.append(p)
                seen.add(p.name)
    function.__signature__ = signature.replace(parameters=params)
    function.__doc__ = (function.__doc__ or "") + "\n    Options (docs/protocol.md):\n" + "\n".join(
        "    " + line for fields in field_lists for line in describe(fields).splitlines())
    return function
