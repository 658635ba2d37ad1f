"""Python types made from the proto's descriptors, so the proto stays the one source: an IntEnum
per posefair.v1 enum and a frozen dataclass per diagnostics and stats message.

Example:
  d = result.diagnostics                  # a TrackDiagnostics dataclass
  d.position.cutoff_hz, d.position.robust_loss is RobustLoss.ROBUST_LOSS_HUBER
"""
from __future__ import annotations

import dataclasses
import enum
from typing import Any, Dict

from google.protobuf import descriptor as _descriptor

from posefair.v1 import posefair_pb2 as pb

_FieldDescriptor = _descriptor.FieldDescriptor
_ENUMS: Dict[str, type] = {}
_CLASSES: Dict[str, type] = {}


def enum_type(enum_descriptor) -> type:
    """The IntEnum of a proto enum, its members named as in the proto."""
    name = enum_descriptor.name
    if name not in _ENUMS:
        _ENUMS[name] = enum.IntEnum(name, [(v.name, v.number) for v in enum_descriptor.values],
                                    module=__name__.rsplit(".", 1)[0])
    return _ENUMS[name]


def _python_type(field) -> Any:
    if field.type == _FieldDescriptor.TYPE_MESSAGE:
        kind = dataclass_type(field.message_type)
    elif field.type == _FieldDescriptor.TYPE_ENUM:
        kind = enum_type(field.enum_type)
    elif field.type in (_FieldDescriptor.TYPE_DOUBLE, _FieldDescriptor.TYPE_FLOAT):
        kind = float
    elif field.type == _FieldDescriptor.TYPE_BOOL:
        kind = bool
    elif field.type == _FieldDescriptor.TYPE_STRING:
        kind = str
    else:
        kind = int
    return tuple if field.label == _FieldDescriptor.LABEL_REPEATED else kind


def dataclass_type(message_descriptor) -> type:
    """A frozen dataclass with the message's fields, documented as the proto's."""
    name = message_descriptor.name
    if name not in _CLASSES:
        fields = [(f.name, _python_type(f), dataclasses.field(default=None))
                  for f in message_descriptor.fields]
        cls = dataclasses.make_dataclass(name, fields, frozen=True)
        cls.__module__ = __name__.rsplit(".", 1)[0]
        cls.__doc__ = (f"posefair.v1.{name} (proto/posefair/v1/posefair.proto, "
                       "docs/protocol.md): " + ", ".join(f.name for f in message_descriptor.fields))
        _CLASSES[name] = cls
    return _CLASSES[name]


def to_dataclass(message) -> Any:
    """A message as its dataclass: enums as IntEnum members, repeated fields as tuples."""
    values = {}
    for field in message.DESCRIPTOR.fields:
        value = getattr(message, field.name)
        repeated = field.label == _FieldDescriptor.LABEL_REPEATED
        if field.type == _FieldDescriptor.TYPE_MESSAGE:
            value = (tuple(to_dataclass(v) for v in value) if repeated else
                     to_dataclass(value) if message.HasField(field.name) else None)
        elif field.type == _FieldDescriptor.TYPE_ENUM:
            kind = enum_type(field.enum_type)
            value = (tuple(_member(kind, v) for v in value) if repeated else
                     _member(kind, value))
        elif repeated:
            value = tuple(value)
        values[field.name] = value
    return dataclass_type(message.DESCRIPTOR)(**values)


def _member(kind: type, number: int) -> Any:
    """The enum member, or the plain number for a value this package's proto does not know."""
    try:
        return kind(number)
    except ValueError:
        return number


# The proto's enums, exported by the package.
Method = enum_type(pb.Method.DESCRIPTOR)
OutputSign = enum_type(pb.OutputSign.DESCRIPTOR)
RobustLoss = enum_type(pb.RobustLoss.DESCRIPTOR)
StreamMethod = enum_type(pb.StreamMethod.DESCRIPTOR)
Termination = enum_type(pb.Termination.DESCRIPTOR)
WeightChoice = enum_type(pb.WeightChoice.DESCRIPTOR)
SearchBound = enum_type(pb.SearchBound.DESCRIPTOR)
TrackDiagnostics = dataclass_type(pb.TrackDiagnostics.DESCRIPTOR)
CurveDiagnostics = dataclass_type(pb.CurveDiagnostics.DESCRIPTOR)
StreamStats = dataclass_type(pb.StreamStats.DESCRIPTOR)
TrackStreamStats = dataclass_type(pb.TrackStreamStats.DESCRIPTOR)
