"""posefair.Stream: one live SmoothStream call, iterated for the smoothed frames.

The source is read on gRPC's request thread: the config goes first, then each item of new
frames as one StreamRequest. A source that raises (or gives a frame this package refuses)
cancels the call, and iterating the Stream raises that error, not the cancellation.
"""
from __future__ import annotations

import threading
from typing import Any, Dict, Iterable, Iterator, List, Mapping, Optional, Tuple

import grpc
import numpy as np

from posefair import _messages, _wire
from posefair.errors import from_rpc_error, invalid_argument
from posefair.tracks import Smoothed, Track, encode, smoothed
from posefair.v1 import posefair_pb2 as pb


def _joined(a: Smoothed, b: Smoothed) -> Smoothed:
    """Two runs of one track's frames, in order, as one."""
    join = lambda x, y: None if x is None else np.concatenate([x, y])  # noqa: E731
    return Smoothed(a.name, join(a.time, b.time), join(a.position, b.position),
                    join(a.orientation, b.orientation))


class StreamFrames(dict):
    """{track name: Smoothed} of one server response; .stats is its StreamStats (or None)."""

    stats: Any = None


class Stream:
    """A live stream. Iterate it (once) for StreamFrames; .stats is the newest StreamStats,
    which after the last frame counts every track's frames in and out. cancel() ends it."""

    def __init__(self, method, config: pb.StreamConfig, source: Iterable[Any],
                 track_names: List[str], timeout: Optional[float],
                 metadata: List[Tuple[str, str]], request_id: str) -> None:
        self._method = method
        self._config = config
        self._source = source
        self._names = track_names
        self._timeout = timeout
        self._metadata = metadata
        self.request_id = request_id
        self.stats: Any = None
        self._call = None
        self._source_error: Optional[BaseException] = None
        self._columns: Dict[str, Tuple[bool, bool]] = {}  # per track: has position, orientation
        self._lock = threading.Lock()

    def cancel(self) -> None:
        if self._call is not None:
            self._call.cancel()

    def _requests(self) -> Iterator[bytes]:
        first = _wire.Pieces()
        first.add_field(1, self._config.SerializeToString())
        yield first.join()
        try:
            for item in self._source:
                yield self._request(item)
        except GeneratorExit:  # gRPC closes the source when the call has ended
            raise
        except BaseException as e:  # noqa: B902 - any failure of the source ends the call
            self._source_error = e
            if self._call is not None:
                self._call.cancel()

    def _request(self, item: Any) -> bytes:
        if isinstance(item, Track):
            if len(self._names) != 1:
                raise invalid_argument("a source item that is one Track needs exactly one "
                                       "track name (track_names=[...]); give {name: Track}")
            item = {self._names[0]: item}
        if not isinstance(item, Mapping):
            raise invalid_argument(f"a source item must be a posefair.Track or {{name: Track}}, "
                                   f"not {type(item).__name__}")
        request = _wire.Pieces()
        for name, track in item.items():
            if not isinstance(track, Track):
                raise invalid_argument(f"track {name}: frames must be a posefair.Track")
            with self._lock:
                self._columns.setdefault(name, (track.position is not None,
                                                track.orientation is not None))
            request.add_field(2, encode(name, track))
        return request.join()

    def __iter__(self) -> Iterator[StreamFrames]:
        if self._call is not None:
            raise RuntimeError("a posefair.Stream is iterated once")
        self._call = self._method(self._requests(), timeout=self._timeout,
                                  metadata=self._metadata)
        try:
            for reply in self._call:
                frames = self._frames(reply)
                if frames:
                    yield frames
        except grpc.RpcError as e:
            if self._source_error is not None:
                raise self._source_error from None
            raise from_rpc_error(e, self.request_id) from None
        if self._source_error is not None:
            raise self._source_error

    def _frames(self, reply: bytes) -> StreamFrames:
        out = StreamFrames()
        view = memoryview(reply)
        for number, span in _wire.message_fields(reply, (1, 2)):
            if number == 1:
                decoded = _wire.decode_track(view, span)
                with self._lock:
                    has_position, has_orientation = self._columns.get(decoded.name,
                                                                      (True, True))
                run = smoothed(decoded, has_position and decoded.position.size > 0,
                               has_orientation and decoded.orientation.size > 0)
                out[run.name] = _joined(out[run.name], run) if run.name in out else run
            else:
                self.stats = _messages.to_dataclass(
                    pb.StreamStats.FromString(bytes(view[span[0]:span[1]])))
        out.stats = self.stats
        return out
