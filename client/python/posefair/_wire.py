"""The protobuf wire form of posefair.v1 messages that carry frames, built and read with numpy.

A track's columns are packed repeated doubles: on the wire, a tag, a length and the values as
little-endian bytes. Encoding copies each numpy array's bytes once; decoding makes arrays
straight from the received bytes. The generated classes would instead convert every value to
and from a Python float (about 10x slower here, docs/python.md); they still encode and decode
everything else (options, per-track options, pins, diagnostics, stats). Message bytes may be
concatenated: protobuf merges them, which is how those parts join the columns.
"""
from __future__ import annotations

from typing import Iterator, List, Optional, Sequence, Tuple

import numpy as np

_F8 = np.dtype("<f8")

# Field numbers (proto/posefair/v1/posefair.proto).
TRACK_NAME, TRACK_TIME, TRACK_POSITION, TRACK_ORIENTATION, TRACK_WEIGHT = 1, 2, 3, 4, 5
_LENGTH_DELIMITED, _FIXED64, _VARINT, _FIXED32 = 2, 1, 0, 5


def varint(value: int) -> bytes:
    """The base-128 varint of a non-negative integer."""
    out = bytearray()
    while value > 0x7F:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


class Pieces:
    """A message under construction as a list of byte pieces and their total length, so nested
    messages are joined once, at the end."""

    def __init__(self) -> None:
        self.parts: List[bytes] = []
        self.size = 0

    def add(self, data) -> None:
        if len(data):
            self.parts.append(data)
            self.size += len(data)

    def add_field(self, number: int, payload) -> None:
        """A length-delimited field: bytes, a message's Pieces, or a float64 array."""
        if isinstance(payload, Pieces):
            self.add(varint(number << 3 | _LENGTH_DELIMITED) + varint(payload.size))
            self.parts.extend(payload.parts)
            self.size += payload.size
            return
        if isinstance(payload, np.ndarray):
            payload = np.ascontiguousarray(payload, dtype=_F8).data.cast("B")
        self.add(varint(number << 3 | _LENGTH_DELIMITED) + varint(len(payload)))
        self.add(payload)

    def join(self) -> bytes:
        return b"".join(self.parts)


def track_pieces(name: str, time: np.ndarray, position: Optional[np.ndarray],
                 orientation: Optional[np.ndarray], weight: Optional[np.ndarray],
                 rest: bytes = b"") -> Pieces:
    """A Track: name and columns, then `rest` (a serialized Track with other fields set)."""
    track = Pieces()
    track.add_field(TRACK_NAME, name.encode("utf-8"))
    for number, column in ((TRACK_TIME, time), (TRACK_POSITION, position),
                           (TRACK_ORIENTATION, orientation), (TRACK_WEIGHT, weight)):
        if column is not None and column.size:
            track.add_field(number, column)
    track.add(rest)
    return track


def fields(data: memoryview, begin: int = 0, end: Optional[int] = None
           ) -> Iterator[Tuple[int, int, object]]:
    """(field number, wire type, value) of each field in data[begin:end]; a length-delimited
    value is its (begin, end) span, a fixed64 one its offset."""
    pos, end = begin, len(data) if end is None else end
    while pos < end:
        key, pos = _read_varint(data, pos)
        number, wire = key >> 3, key & 7
        if wire == _LENGTH_DELIMITED:
            length, pos = _read_varint(data, pos)
            yield number, wire, (pos, pos + length)
            pos += length
        elif wire == _FIXED64:
            yield number, wire, pos
            pos += 8
        elif wire == _VARINT:
            value, pos = _read_varint(data, pos)
            yield number, wire, value
        elif wire == _FIXED32:
            yield number, wire, pos
            pos += 4
        else:
            raise ValueError(f"unsupported wire type {wire} at byte {pos}")
        if pos > end:
            raise ValueError("a field runs past the end of its message")


def _read_varint(data: memoryview, pos: int) -> Tuple[int, int]:
    result, shift = 0, 0
    while True:
        byte = data[pos]
        pos += 1
        result |= (byte & 0x7F) << shift
        if byte < 0x80:
            return result, pos
        shift += 7


class DecodedTrack:
    """A Track read off the wire: its name and columns as flat float64 arrays (each a fresh,
    writable array), empty where absent."""

    __slots__ = ("name", "time", "position", "orientation", "weight")

    def __init__(self) -> None:
        self.name = ""
        self.time = self.position = self.orientation = self.weight = _EMPTY


_EMPTY = np.zeros(0)
_COLUMNS = {TRACK_TIME: "time", TRACK_POSITION: "position",
            TRACK_ORIENTATION: "orientation", TRACK_WEIGHT: "weight"}


def decode_track(data: memoryview, span: Tuple[int, int]) -> DecodedTrack:
    """The Track in data[span]; a column sent unpacked (one value per field) is read too."""
    track = DecodedTrack()
    columns = {}
    for number, wire, value in fields(data, *span):
        if number == TRACK_NAME and wire == _LENGTH_DELIMITED:
            track.name = bytes(data[value[0]:value[1]]).decode("utf-8")
        elif number in _COLUMNS and wire == _LENGTH_DELIMITED:
            begin, end = value
            columns.setdefault(number, []).append(
                np.frombuffer(data, _F8, (end - begin) // 8, begin))
        elif number in _COLUMNS and wire == _FIXED64:
            columns.setdefault(number, []).append(np.frombuffer(data, _F8, 1, value))
    for number, parts in columns.items():
        setattr(track, _COLUMNS[number], np.concatenate(parts) if len(parts) > 1 else parts[0].copy())
    return track


def message_fields(data: bytes, wanted: Sequence[int]) -> Iterator[Tuple[int, Tuple[int, int]]]:
    """(field number, span) of the top-level length-delimited fields of `data` in `wanted`."""
    view = memoryview(data)
    for number, wire, value in fields(view):
        if number in wanted and wire == _LENGTH_DELIMITED:
            yield number, value
