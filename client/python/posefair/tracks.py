"""posefair.Track (a motion to smooth, as numpy arrays) and posefair.Smoothed (what comes back).

Class invariant of Track after construction: time is a 1-D float64 array of n frames; position
is None or (n, 3), orientation None or (n, 4) scalar first (w, x, y, z), weight None or (n,),
pinned_frames None or 1-D int64, each a float64/int64 array (a frame may be given as one
scalar time and 1-D columns). Shapes are checked when the track is sent, naming it.
"""
from __future__ import annotations

import dataclasses
from typing import Any, Mapping, Optional

import numpy as np

from posefair import _options, _wire
from posefair.errors import invalid_argument
from posefair.v1 import posefair_pb2 as pb

ArrayLike = Any


def _column(value: Optional[ArrayLike], width: int) -> Optional[np.ndarray]:
    if value is None:
        return None
    array = np.asarray(value, dtype=np.float64)
    if width and array.ndim == 1 and array.size == width:
        array = array.reshape(1, width)  # one frame
    return array


@dataclasses.dataclass
class Track:
    """One rigid body's frames: times in seconds, positions in metres, unit quaternions.

    Args:
      time: (n,) seconds, non-decreasing (equal times: several measurements of one instant).
      position: (n, 3) x, y, z, or None.
      orientation: (n, 4) w, x, y, z (scalar first), or None.
      weight: (n,) confidence >= 0 (0: a missing frame), or None for all 1.
      pinned_frames: indices of frames held exactly (keys an animator set), or None.
      options: this track's own options over the call's, as keywords of SmoothingOptions
        (for example {"position_cutoff_hz": 3.0}), or None.

    Example:
      posefair.Track(t, position=P, orientation=Q, weight=confidence)
    """

    time: ArrayLike
    position: Optional[ArrayLike] = None
    orientation: Optional[ArrayLike] = None
    weight: Optional[ArrayLike] = None
    pinned_frames: Optional[ArrayLike] = None
    options: Optional[Mapping[str, Any]] = None

    def __post_init__(self) -> None:
        self.time = np.atleast_1d(np.asarray(self.time, dtype=np.float64))
        self.position = _column(self.position, 3)
        self.orientation = _column(self.orientation, 4)
        self.weight = None if self.weight is None else np.atleast_1d(
            np.asarray(self.weight, dtype=np.float64))
        if self.pinned_frames is not None:
            pins = np.atleast_1d(np.asarray(self.pinned_frames))
            if pins.size and not np.issubdtype(pins.dtype, np.integer):
                raise invalid_argument(f"pinned_frames must be frame indices, not {pins.dtype}")
            self.pinned_frames = pins.astype(np.int64)

    @property
    def frames(self) -> int:
        return int(self.time.shape[0])


@dataclasses.dataclass
class Smoothed:
    """A smoothed track: every input frame, in order.

    Attributes:
      name: the track's name.
      time: (n,) seconds, the input's.
      position: (n, 3), or None when the track had no positions.
      orientation: (n, 4) unit quaternions, w first, or None.
      diagnostics: a posefair.TrackDiagnostics (batch calls), None for stream frames.
    """

    name: str
    time: np.ndarray
    position: Optional[np.ndarray]
    orientation: Optional[np.ndarray]
    diagnostics: Any = None


def check(name: str, track: Track) -> None:
    """Refuses, naming the track and field, a track whose columns do not fit its times."""
    n = track.frames
    if track.time.ndim != 1:
        raise invalid_argument(f"track {name}: time must be 1-D, has shape {track.time.shape}")
    for field, column, width in (("position", track.position, 3),
                                 ("orientation", track.orientation, 4)):
        if column is not None and column.shape != (n, width):
            raise invalid_argument(f"track {name}: {field} must be ({n}, {width}) for {n} "
                                   f"frames, has shape {column.shape}")
    if track.weight is not None and track.weight.shape != (n,):
        raise invalid_argument(f"track {name}: weight must be ({n},) for {n} frames, has "
                               f"shape {track.weight.shape}")
    if track.position is None and track.orientation is None and n:
        raise invalid_argument(f"track {name}: neither position nor orientation")


def encode(name: str, track: Track, begin: int = 0, end: Optional[int] = None,
           with_options: bool = True) -> _wire.Pieces:
    """The Track message of frames [begin, end) (all by default): columns, the pins in that
    range counted from `begin` (with the last run also every pin out of range, so the server
    judges the list as given), and, if `with_options`, the track's options."""
    check(name, track)
    n = track.frames
    end = n if end is None else end
    rest = pb.Track()
    if track.pinned_frames is not None and track.pinned_frames.size:
        pins = track.pinned_frames
        keep = (pins >= begin) & (pins < end)
        if end == n:
            keep |= (pins < 0) | (pins >= n)
        rest.pinned_frames.extend((pins[keep] - begin).tolist())
    if with_options and track.options:
        rest.options.CopyFrom(_options.smoothing_options(track.options))
    cut = slice(begin, end)
    return _wire.track_pieces(
        name, track.time[cut],
        None if track.position is None else track.position[cut],
        None if track.orientation is None else track.orientation[cut],
        None if track.weight is None else track.weight[cut],
        rest.SerializeToString())


def smoothed(decoded: _wire.DecodedTrack, has_position: bool, has_orientation: bool,
             diagnostics: Any = None) -> Smoothed:
    """A decoded track with its columns in (n, 3) and (n, 4) form."""
    return Smoothed(
        name=decoded.name, time=decoded.time,
        position=decoded.position.reshape(-1, 3) if has_position else None,
        orientation=decoded.orientation.reshape(-1, 4) if has_orientation else None,
        diagnostics=diagnostics)
