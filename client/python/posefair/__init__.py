"""posefair: noise smoothing of motion (positions and unit quaternions) by the method of Hsieh
et al. (1997), from Python, on a posefair server (docs/python.md).

Example:
  import posefair
  with posefair.connect("127.0.0.1:50051") as client:     # token=..., tls_ca=...
      r = client.smooth(t, position=P, orientation=Q, position_cutoff_hz=6.0)
      r.position, r.orientation, r.diagnostics               # (n, 3), (n, 4) w first, typed
      rs = client.smooth_tracks({"hmd": posefair.Track(t, position=P, orientation=Q),
                                 "left": posefair.Track(t2, position=P2)}, automatic=True)
      for frames in client.stream(source, track_names=["hmd"], lag_seconds=0.05): ...
  with posefair.local() as client: ...                     # its own posefair-server

Every failure of a call raises posefair.Error (code, message, request_id).
"""
from posefair._messages import (CurveDiagnostics, Method, OutputSign, RobustLoss, SearchBound,
                                StreamMethod, StreamStats, Termination, TrackDiagnostics,
                                TrackStreamStats, WeightChoice)
from posefair.client import Client, connect, local
from posefair.errors import Error
from posefair.stream import Stream, StreamFrames
from posefair.tracks import Smoothed, Track

__all__ = [
    "Client", "connect", "local", "Error", "Track", "Smoothed", "Stream", "StreamFrames",
    "TrackDiagnostics", "CurveDiagnostics", "StreamStats", "TrackStreamStats", "Method",
    "OutputSign", "RobustLoss", "StreamMethod", "Termination", "WeightChoice", "SearchBound",
]
