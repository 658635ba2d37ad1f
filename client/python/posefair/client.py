"""posefair.Client: the MotionSmoother service from Python, numpy arrays in and out.

Smooth for calls that fit one message, SmoothChunked (by itself) for larger ones, SmoothStream
for live frames; the same rules as the C++ client (client/client.h): chunk size and threshold
from proto/posefair/v1/chunking.h, retries from proto/posefair/v1/service_config.json.

Example:
  with posefair.connect("127.0.0.1:50051", token_file="token") as client:
      r = client.smooth(t, position=P, orientation=Q, position_cutoff_hz=6.0)
      r.position, r.orientation, r.diagnostics.position.cutoff_hz
"""
from __future__ import annotations

import json
import os
import time as _time
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import grpc
import numpy as np

from posefair import _build, _messages, _options, _wire
from posefair._local import LocalServer
from posefair.errors import Error, from_rpc_error, invalid_argument, new_request_id, went_away
from posefair.stream import Stream
from posefair.tracks import Smoothed, Track, encode, smoothed
from posefair.v1 import posefair_pb2 as pb

_SERVICE = "/posefair.v1.MotionSmoother/"
_SERVICE_CONFIG = os.path.join(os.path.dirname(__file__), "service_config.json")
TrackSet = Union[Mapping[str, Track], Sequence[Tuple[str, Track]]]


def _read_token(path: str) -> str:
    """The first token of a token file (one per line, '#' comments), as the C++ client reads."""
    try:
        with open(path, encoding="utf-8") as f:
            for line in f:
                line = line.strip()
                if line and not line.startswith("#"):
                    return line
    except OSError as e:
        raise invalid_argument(f"cannot read {path}: {e.strerror}") from None
    raise invalid_argument(f"{path}: no token")


def _read_file(path: str) -> bytes:
    try:
        with open(path, "rb") as f:
            return f.read()
    except OSError as e:
        raise invalid_argument(f"cannot read {path}: {e.strerror}") from None


class _ResendPolicy:
    """When a chunked call whose server went away is sent again: the retry policy of the
    service config (attempts, backoff), which the channel applies to Smooth itself."""

    def __init__(self, config: Mapping[str, Any]) -> None:
        policy = config["methodConfig"][0]["retryPolicy"]
        self.attempts = int(policy["maxAttempts"])
        self.initial = float(policy["initialBackoff"].rstrip("s"))
        self.most = float(policy["maxBackoff"].rstrip("s"))
        self.multiplier = float(policy["backoffMultiplier"])

    def backoff(self, attempt: int) -> float:
        return min(self.initial * self.multiplier ** (attempt - 1), self.most)


class Client:
    """A connection to a posefair server. Use as a context manager, or call close().

    Args:
      target: any gRPC target ("host:port", "dns:///host:port", "ipv4:a:p,b:p"); calls are
        balanced over every address it resolves to.
      token / token_file: the bearer token the server's --auth_token_file holds.
      tls_ca: PEM CAs to trust (TLS); tls_cert, tls_key: a client certificate (mutual TLS);
        tls_server_name: the name to expect in the server's certificate.
      timeout: default seconds per call (each call may give its own).
    """

    def __init__(self, target: str, *, token: Optional[str] = None,
                 token_file: Optional[str] = None, tls_ca: Optional[str] = None,
                 tls_cert: Optional[str] = None, tls_key: Optional[str] = None,
                 tls_server_name: Optional[str] = None, timeout: float = 600.0,
                 local_server: Optional[LocalServer] = None) -> None:
        if token and token_file:
            raise invalid_argument("give token or token_file, not both")
        self._token = _read_token(token_file) if token_file else token
        self.timeout = timeout
        self.target = target
        self.local_server = local_server
        with open(_SERVICE_CONFIG, encoding="utf-8") as f:
            config_text = f.read()
        self._resend = _ResendPolicy(json.loads(config_text))
        args = [("grpc.service_config", config_text), ("grpc.enable_retries", 1),
                ("grpc.max_receive_message_length", -1)]
        if bool(tls_cert) != bool(tls_key):
            raise invalid_argument("a client certificate needs its key (and the key its "
                                   "certificate)")
        if tls_ca:
            credentials = grpc.ssl_channel_credentials(
                root_certificates=_read_file(tls_ca),
                private_key=_read_file(tls_key) if tls_key else None,
                certificate_chain=_read_file(tls_cert) if tls_cert else None)
            if tls_server_name:
                args.append(("grpc.ssl_target_name_override", tls_server_name))
            self._channel = grpc.secure_channel(target, credentials, options=args)
        elif tls_cert:
            raise invalid_argument("a client certificate needs TLS: give the CA to trust too")
        else:
            self._channel = grpc.insecure_channel(target, options=args)
        raw = dict(request_serializer=None, response_deserializer=None)
        self._smooth = self._channel.unary_unary(_SERVICE + "Smooth", **raw)
        self._chunked = self._channel.stream_stream(_SERVICE + "SmoothChunked", **raw)
        self._stream = self._channel.stream_stream(_SERVICE + "SmoothStream", **raw)

    # Connection ----------------------------------------------------------------------------

    def close(self) -> None:
        """Closes the channel, and stops the server if posefair.local() started it."""
        self._channel.close()
        if self.local_server is not None:
            self.local_server.stop()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def metadata(self) -> Tuple[List[Tuple[str, str]], str]:
        """A call's metadata (authorization, a new x-request-id) and that id."""
        request_id = new_request_id()
        metadata = [("x-request-id", request_id)]
        if self._token:
            metadata.append(("authorization", "Bearer " + self._token))
        return metadata, request_id

    # Batch ---------------------------------------------------------------------------------

    def smooth(self, time: Any, *, position: Any = None, orientation: Any = None,
               weight: Any = None, pinned_frames: Any = None, name: str = "track",
               timeout: Optional[float] = None, **options: Any) -> Smoothed:
        """Smooths one track; returns its Smoothed (every frame, diagnostics).

        Args:
          time: (n,) seconds; position (n, 3); orientation (n, 4) w first; weight (n,);
            pinned_frames: frame indices held exactly (see posefair.Track).
          name: the track's name in errors and diagnostics.
          timeout: seconds for the call (default: the client's).
          options: SmoothingOptions fields, by name (below). None of alpha, beta and the
            cutoffs: automatic (GCV), with a Huber loss and splits at tracking losses.

        Raises:
          posefair.Error: with the gRPC code and the server's message (track, frame, field).
        """
        track = Track(time, position=position, orientation=orientation, weight=weight,
                      pinned_frames=pinned_frames)
        return self.smooth_tracks({name: track}, timeout=timeout, **options)[name]

    def smooth_tracks(self, tracks: TrackSet, *, timeout: Optional[float] = None,
                      **options: Any) -> Dict[str, Smoothed]:
        """Smooths several tracks in one call; returns {name: Smoothed} in the given order.

        Args:
          tracks: {name: posefair.Track} or [(name, Track)]; a Track's own options replace
            the call's for that track.
          timeout: seconds for the call (default: the client's).
          options: SmoothingOptions fields, by name (below).

        Raises:
          posefair.Error: with the gRPC code and the server's message (track, frame, field).
        """
        named = list(tracks.items()) if isinstance(tracks, Mapping) else list(tracks)
        if len({name for name, _ in named}) != len(named):
            raise invalid_argument("track names must be distinct")
        common = _options.smoothing_options(options).SerializeToString()
        timeout = self.timeout if timeout is None else timeout
        request = _wire.Pieces()
        for name, track in named:
            request.add_field(1, encode(name, track))
        request.add_field(2, common)
        if request.size > _build.MAX_UNCHUNKED_REQUEST_BYTES:
            return self._smooth_chunked(named, common, timeout)
        metadata, request_id = self.metadata()
        try:
            reply = self._smooth(request.join(), timeout=timeout, metadata=metadata)
        except grpc.RpcError as e:
            raise from_rpc_error(e, request_id) from None
        return self._results(named, [reply], {1: "tracks", 2: "diagnostics"}, request_id)

    def _smooth_chunked(self, named: List[Tuple[str, Track]], common: bytes,
                        timeout: float) -> Dict[str, Smoothed]:
        """One SmoothChunked call, sent again whole while its server went away (it kept nothing
        of the upload, and the call is a pure function of it) and the deadline allows."""
        deadline = _time.monotonic() + timeout
        for attempt in range(1, self._resend.attempts + 1):
            metadata, request_id = self.metadata()
            try:
                replies = self._chunked(self._chunks(named, common),
                                        timeout=max(deadline - _time.monotonic(), 0.0),
                                        metadata=metadata)
                return self._results(named, list(replies), {2: "tracks", 3: "diagnostics"},
                                     request_id)
            except grpc.RpcError as e:
                error = from_rpc_error(e, request_id)
            pause = self._resend.backoff(attempt)
            if (not went_away(error) or attempt == self._resend.attempts or
                    _time.monotonic() + pause >= deadline):
                raise error
            _time.sleep(pause)
        raise AssertionError("unreachable")

    @staticmethod
    def _chunks(named: List[Tuple[str, Track]], common: bytes) -> Iterable[bytes]:
        """SmoothChunk messages: each track in runs of FRAMES_PER_CHUNK frames, the call's
        options in the first chunk, a track's options in its first."""
        first = True
        for name, track in named:
            n, begin = track.frames, 0
            while True:
                end = min(n, begin + _build.FRAMES_PER_CHUNK)
                chunk = _wire.Pieces()
                if first:
                    chunk.add_field(1, common)
                    first = False
                chunk.add_field(2, encode(name, track, begin, end, with_options=begin == 0))
                yield chunk.join()
                begin = end
                if begin >= n:
                    break

    @staticmethod
    def _results(named: List[Tuple[str, Track]], replies: List[bytes], numbers: Dict[int, str],
                 request_id: str) -> Dict[str, Smoothed]:
        """The tracks of the replies (runs of one track joined in order) with diagnostics."""
        parts: Dict[str, List[_wire.DecodedTrack]] = {}
        diagnostics: Dict[str, Any] = {}
        for reply in replies:
            view = memoryview(reply)
            for number, span in _wire.message_fields(reply, numbers):
                if numbers[number] == "tracks":
                    decoded = _wire.decode_track(view, span)
                    parts.setdefault(decoded.name, []).append(decoded)
                else:
                    message = pb.TrackDiagnostics.FromString(bytes(view[span[0]:span[1]]))
                    diagnostics[message.name] = _messages.to_dataclass(message)
        out: Dict[str, Smoothed] = {}
        for name, track in named:
            runs = parts.get(name)
            if not runs:
                raise Error(grpc.StatusCode.INTERNAL,
                            f"the server returned no frames for track {name}", request_id)
            whole = runs[0]
            if len(runs) > 1:
                for column in ("time", "position", "orientation"):
                    setattr(whole, column, np.concatenate([getattr(r, column) for r in runs]))
            if whole.time.shape[0] != track.frames:
                raise Error(grpc.StatusCode.INTERNAL,
                            f"the server returned {whole.time.shape[0]} frames of track {name} "
                            f"for {track.frames}", request_id)
            out[name] = smoothed(whole, track.position is not None,
                                 track.orientation is not None, diagnostics.get(name))
        return out

    # Live ----------------------------------------------------------------------------------

    def stream(self, source: Iterable[Any], *, track_names: Optional[Sequence[str]] = None,
               timeout: Optional[float] = None, **options: Any) -> Stream:
        """Streams live frames; iterate the result for the smoothed frames as they become final.

        Args:
          source: an iterable of new frames, each item a posefair.Track (with one track name)
            or {name: Track}: runs of consecutive frames (one frame: a scalar time and 1-D
            columns). The stream half-closes when it ends, and every pending frame comes back.
          track_names: the stream's tracks (empty: as they first appear).
          timeout: seconds for the whole stream (default: none).
          options: StreamConfig fields (lag_seconds, lag_frames, method: the StreamMethod, ...)
            and SmoothingOptions fields (position_cutoff_hz, ...), by name (below).

        Returns:
          A posefair.Stream: iterating it yields {name: Smoothed} per server response (each
          frame exactly once, per track in order); its .stats is the newest StreamStats.
        """
        config = _options.split_stream_options(options)
        config.track_names.extend(track_names or ())
        metadata, request_id = self.metadata()
        return Stream(self._stream, config, source, list(track_names or ()), timeout,
                      metadata, request_id)


_options.with_options(Client.smooth, _options.SMOOTHING_FIELDS)
_options.with_options(Client.smooth_tracks, _options.SMOOTHING_FIELDS)
_options.with_options(Client.stream, _options.STREAM_FIELDS, _options.SMOOTHING_FIELDS)


def connect(target: str, **kwargs: Any) -> Client:
    """A Client of the server at `target`; keywords as Client's (token, token_file, tls_ca,
    tls_cert, tls_key, tls_server_name, timeout)."""
    return Client(target, **kwargs)


def local(*, server_binary: Optional[str] = None, args: Sequence[str] = (),
          startup_timeout: float = 30.0, **kwargs: Any) -> Client:
    """A Client of a posefair-server started for it on a free loopback port, stopped by
    close() (or the with block's end).

    Args:
      server_binary: the server to run (default: $POSEFAIR_SERVER, PATH, then the build's).
      args: more server flags, for example ["--worker_threads", "2"].
      startup_timeout: seconds to wait for the server to listen.
      kwargs: as Client's.
    """
    server = LocalServer(server_binary, args, startup_timeout).start()
    try:
        return Client(server.target, local_server=server, **kwargs)
    except BaseException:
        server.stop()
        raise
