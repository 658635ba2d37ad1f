"""The posefair Python package against a real posefair-server (client/python/posefair).

Run by ctest with Debian's python3: PYTHONPATH holds build/python; POSEFAIR_SERVER and
POSEFAIR_CPP_ROUNDTRIP name the built server and the C++ client reference
(tests/python/cpp_client_roundtrip.cc).
"""
import inspect
import os
import pydoc
import re
import socket
import subprocess
import tempfile
import unittest
import urllib.request

import grpc
import numpy as np

import posefair
from posefair import _local, _options, _wire, tracks
from posefair.v1 import posefair_pb2 as pb

SERVER = os.environ["POSEFAIR_SERVER"]
CPP_ROUNDTRIP = os.environ["POSEFAIR_CPP_ROUNDTRIP"]


def motion(n, rate=100.0, seed=1, jitter=0.0, noise=0.002):
    """A seeded noisy motion: times, (n, 3) positions, (n, 4) unit quaternions (w first)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate + (rng.uniform(0, jitter / rate, n) if jitter else 0.0)
    t = np.sort(t)
    p = np.c_[np.sin(t), np.cos(0.7 * t), 0.1 * t] + rng.normal(0, noise, (n, 3))
    axis = np.c_[np.cos(0.3 * t), np.sin(0.3 * t), np.full(n, 0.5)]
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    angle = 0.8 * np.sin(0.5 * t) + rng.normal(0, 0.01, n)
    q = np.c_[np.cos(angle / 2), axis * np.sin(angle / 2)[:, None]]
    q[rng.random(n) < 0.1] *= -1  # sign flips, as trackers send them
    return t, p, q


def reference_request(tracks, options):
    """The same call as the package makes, built with the generated classes alone."""
    request = pb.SmoothRequest(options=_options.smoothing_options(options))
    for name, track in tracks.items():
        message = request.tracks.add(name=name, time=track.time.tolist())
        if track.position is not None:
            message.position.extend(track.position.ravel().tolist())
        if track.orientation is not None:
            message.orientation.extend(track.orientation.ravel().tolist())
        if track.weight is not None:
            message.weight.extend(track.weight.tolist())
        if track.pinned_frames is not None:
            message.pinned_frames.extend(track.pinned_frames.tolist())
        if track.options:
            message.options.CopyFrom(_options.smoothing_options(track.options))
    return request


def cpp_client_smooth(target, request):
    """posefair::Client's response to `request`, through cpp_client_roundtrip."""
    with tempfile.TemporaryDirectory() as work:
        path_in, path_out = os.path.join(work, "in.pb"), os.path.join(work, "out.pb")
        with open(path_in, "wb") as f:
            f.write(request.SerializeToString())
        done = subprocess.run([CPP_ROUNDTRIP, "--target", target, "--request", path_in,
                               "--response", path_out], capture_output=True, text=True)
        if done.returncode != 0:
            raise AssertionError(f"C++ client failed: {done.stderr}")
        with open(path_out, "rb") as f:
            return pb.SmoothResponse.FromString(f.read())


def bits(array):
    return np.ascontiguousarray(array, dtype=np.float64).view(np.uint64)


def metric(server, name, **labels):
    """A counter's value from the server's /metrics (0 when absent)."""
    url = next(re.search(r"metrics at (\S+)", line).group(1) for line in server.lines()
               if "metrics at" in line)
    text = urllib.request.urlopen(url, timeout=10).read().decode()
    total = 0.0
    for line in text.splitlines():
        if line.startswith(name + "{") and all(f'{k}="{v}"' in line for k, v in labels.items()):
            total += float(line.rsplit(" ", 1)[1])
    return total


class ServerTest(unittest.TestCase):
    """One server for the class, with metrics, so tests can see which RPC a call used."""

    @classmethod
    def setUpClass(cls):
        cls.server = _local.LocalServer(SERVER, ["--metrics_listen", "127.0.0.1:0"]).start()
        cls.client = posefair.connect(cls.server.target)

    @classmethod
    def tearDownClass(cls):
        cls.client.close()
        cls.server.stop()


class BatchTest(ServerTest):

    def assert_same_as_cpp(self, tracks, **options):
        ours = self.client.smooth_tracks(tracks, **options)
        theirs = cpp_client_smooth(self.server.target, reference_request(tracks, options))
        self.assertEqual(list(ours), [t.name for t in theirs.tracks])
        for track, diagnostics in zip(theirs.tracks, theirs.diagnostics):
            got = ours[track.name]
            self.assertTrue(np.array_equal(bits(got.time), bits(track.time)), track.name)
            if tracks[track.name].position is not None:
                self.assertTrue(np.array_equal(bits(got.position.ravel()), bits(track.position)),
                                track.name)
            if tracks[track.name].orientation is not None:
                self.assertTrue(np.array_equal(bits(got.orientation.ravel()),
                                               bits(track.orientation)), track.name)
            diagnostics.solve_seconds = 0.0
            mine = posefair.TrackDiagnostics(**{**got.diagnostics.__dict__, "solve_seconds": 0.0})
            self.assertEqual(mine, posefair._messages.to_dataclass(diagnostics))
        return ours

    def test_named_cutoffs_match_the_cpp_client_bit_for_bit(self):
        t, p, q = motion(3000)
        self.assert_same_as_cpp({"hmd": posefair.Track(t, position=p, orientation=q)},
                                position_cutoff_hz=6.0, orientation_cutoff_hz=4.0)

    def test_automatic_weights_pins_and_track_options_match_bit_for_bit(self):
        t, p, q = motion(2500, jitter=0.3, seed=2)
        weight = np.random.default_rng(3).uniform(0.2, 1.0, t.size)
        weight[100:140] = 0.0
        tracks = {
            "hmd": posefair.Track(t, position=p, orientation=q, weight=weight,
                                  pinned_frames=[0, 500, 2499]),
            "left": posefair.Track(t[:1200], position=p[:1200],
                                   options={"position_cutoff_hz": 3.0, "robust_loss": "cauchy"}),
            "right": posefair.Track(t, orientation=q, options={"output_sign": "MATCH_INPUT"}),
        }
        ours = self.assert_same_as_cpp(tracks, automatic=True)
        self.assertTrue(np.array_equal(ours["hmd"].position[[0, 500, 2499]], p[[0, 500, 2499]]))
        self.assertEqual(ours["left"].diagnostics.position.robust_loss,
                         posefair.RobustLoss.ROBUST_LOSS_CAUCHY)
        self.assertIsNone(ours["left"].orientation)
        self.assertIsNone(ours["right"].position)

    def test_two_hundred_thousand_frames_go_through_smooth_chunked(self):
        t, p, q = motion(200_000, rate=1000.0, seed=4)
        before = metric(self.server, "posefair_requests_total", rpc="SmoothChunked", code="OK")
        smooth_before = metric(self.server, "posefair_requests_total", rpc="Smooth")
        ours = self.assert_same_as_cpp({"mocap": posefair.Track(t, position=p, orientation=q)},
                                       position_cutoff_hz=8.0, orientation_cutoff_hz=8.0)
        # One chunked call from us and one from the C++ client; no Smooth.
        self.assertEqual(metric(self.server, "posefair_requests_total", rpc="SmoothChunked",
                                code="OK") - before, 2)
        self.assertEqual(metric(self.server, "posefair_requests_total", rpc="Smooth"),
                         smooth_before)
        self.assertEqual(ours["mocap"].position.shape, (200_000, 3))
        self.assertTrue(np.array_equal(ours["mocap"].time, t))

    def test_smooth_returns_one_track(self):
        t, p, _ = motion(500)
        r = self.client.smooth(t, position=p, alpha=1e-4)
        self.assertEqual(r.position.shape, (500, 3))
        self.assertIsNone(r.orientation)
        self.assertEqual(r.diagnostics.position.smoothing_weight, 1e-4)
        self.assertEqual(r.diagnostics.position.weight_choice, posefair.WeightChoice.WEIGHT_CHOICE_NAMED)
        self.assertTrue(r.position.flags.writeable)


class StreamTest(ServerTest):

    def check_every_frame_once_in_order(self, stream, sent):
        got = {}
        for frames in stream:
            self.assertIsInstance(frames, posefair.StreamFrames)
            for name, run in frames.items():
                got.setdefault(name, []).append(run)
        for name, (t, p, q) in sent.items():
            runs = got[name]
            self.assertTrue(np.array_equal(np.concatenate([r.time for r in runs]), t), name)
            if p is not None:
                self.assertEqual(np.concatenate([r.position for r in runs]).shape, p.shape)
            if q is not None:
                out = np.concatenate([r.orientation for r in runs])
                self.assertEqual(out.shape, q.shape)
                np.testing.assert_allclose(np.linalg.norm(out, axis=1), 1.0, atol=1e-9)
        by_name = {s.name: s for s in stream.stats.tracks}
        for name, (t, _, _) in sent.items():
            self.assertEqual((by_name[name].frames_in, by_name[name].frames_out), (t.size, t.size))

    def test_frames_from_a_generator_come_back_once_and_in_order(self):
        t, p, q = motion(1500, jitter=0.4, seed=5)
        t2, p2, _ = motion(900, rate=60.0, seed=6)

        def source():  # one frame per message, two tracks interleaved
            j = 0
            for i in range(t.size):
                yield {"hmd": posefair.Track(t[i], position=p[i], orientation=q[i])}
                while j < t2.size and t2[j] <= t[i]:
                    yield {"left": posefair.Track(t2[j], position=p2[j])}
                    j += 1
            for k in range(j, t2.size):
                yield {"left": posefair.Track(t2[k], position=p2[k])}

        stream = self.client.stream(source(), track_names=["hmd", "left"], lag_seconds=0.05,
                                    position_cutoff_hz=5.0)
        self.check_every_frame_once_in_order(stream, {"hmd": (t, p, q), "left": (t2, p2, None)})

    def test_runs_of_frames_and_the_one_euro_filter(self):
        t, p, q = motion(1000, seed=7)
        runs = (posefair.Track(t[i:i + 37], position=p[i:i + 37], orientation=q[i:i + 37])
                for i in range(0, t.size, 37))
        stream = self.client.stream(runs, track_names=["hmd"], method="one_euro")
        self.check_every_frame_once_in_order(stream, {"hmd": (t, p, q)})


class ErrorTest(ServerTest):

    def assert_error(self, code, pattern, call, *args, **kwargs):
        with self.assertRaises(posefair.Error) as caught:
            result = call(*args, **kwargs)
            if isinstance(result, posefair.Stream):
                list(result)
        error = caught.exception
        self.assertEqual(error.code, code, str(error))
        self.assertRegex(error.message, pattern)
        return error

    def test_a_bad_frame_names_track_frame_and_field(self):
        t, p, q = motion(400)
        p[7, 1] = np.nan
        error = self.assert_error(grpc.StatusCode.INVALID_ARGUMENT,
                                  r"track \"hmd\".*frame 7, field position",
                                  self.client.smooth, t, position=p, name="hmd")
        self.assertRegex(error.request_id, r"^[0-9a-f]{16}$")
        self.assertIn(error.request_id, str(error))
        t[50] = t[49] - 1.0
        self.assert_error(grpc.StatusCode.INVALID_ARGUMENT, r"frame 50, field time",
                          self.client.smooth, t, orientation=q)

    def test_a_bad_frame_of_a_chunked_call_is_counted_over_the_track(self):
        t, p, _ = motion(200_000, rate=1000.0)
        p[150_000, 0] = np.inf
        self.assert_error(grpc.StatusCode.INVALID_ARGUMENT, r"frame 150000, field position",
                          self.client.smooth, t, position=p, position_cutoff_hz=5.0)

    def test_bad_options_are_named(self):
        t, p, _ = motion(300)
        self.assert_error(grpc.StatusCode.INVALID_ARGUMENT, "position_cutoff_hz",
                          self.client.smooth, t, position=p, position_cutoff_hz=-2.0)
        self.assert_error(grpc.StatusCode.INVALID_ARGUMENT, "robust_loss",
                          self.client.smooth, t, position=p, robust_loss=99)
        error = self.assert_error(grpc.StatusCode.INVALID_ARGUMENT, "robust_loss: 'hubber'",
                                  self.client.smooth, t, position=p, robust_loss="hubber")
        self.assertIsNone(error.request_id)  # refused before sending
        with self.assertRaisesRegex(TypeError, "unknown option 'cutoff'"):
            self.client.smooth(t, position=p, cutoff=3.0)

    def test_columns_that_do_not_fit_the_times_are_refused_before_sending(self):
        t, p, q = motion(100)
        self.assert_error(grpc.StatusCode.INVALID_ARGUMENT,
                          r"track hmd: position must be \(100, 3\).*\(99, 3\)",
                          self.client.smooth, t, position=p[:99], name="hmd")
        self.assert_error(grpc.StatusCode.INVALID_ARGUMENT, r"orientation must be \(100, 4\)",
                          self.client.smooth, t, orientation=q[:, :3])
        self.assert_error(grpc.StatusCode.INVALID_ARGUMENT, "pinned_frames must be frame indices",
                          posefair.Track, t, position=p, pinned_frames=[1.5])

    def test_pins_out_of_range_are_the_servers_to_name(self):
        t, p, _ = motion(100)
        self.assert_error(grpc.StatusCode.INVALID_ARGUMENT, "pinned",
                          self.client.smooth, t, position=p, pinned_frames=[5, 100])

    def test_deadline_unavailable_and_limits(self):
        t, p, q = motion(200_000, rate=1000.0)
        self.assert_error(grpc.StatusCode.DEADLINE_EXCEEDED, ".",
                          self.client.smooth, t, position=p, orientation=q, timeout=0.001)
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            closed = s.getsockname()[1]
        with posefair.connect(f"127.0.0.1:{closed}", timeout=2.0) as nobody:
            self.assert_error(grpc.StatusCode.UNAVAILABLE, ".", nobody.smooth, t[:10],
                              position=p[:10])
        with posefair.local(server_binary=SERVER, args=["--max_frames_per_request", "100"]) as small:
            self.assert_error(grpc.StatusCode.RESOURCE_EXHAUSTED, "max_frames_per_request",
                              small.smooth, t[:200], position=p[:200])

    def test_tokens(self):
        with tempfile.NamedTemporaryFile("w", suffix=".tokens") as tokens:
            tokens.write("# posefair tokens\nsecret-one\n")
            tokens.flush()
            with posefair.local(server_binary=SERVER,
                                args=["--auth_token_file", tokens.name]) as anonymous:
                t, p, _ = motion(100)
                self.assert_error(grpc.StatusCode.UNAUTHENTICATED, ".", anonymous.smooth, t,
                                  position=p)
                with posefair.connect(anonymous.target, token="wrong") as wrong:
                    self.assert_error(grpc.StatusCode.UNAUTHENTICATED, ".", wrong.smooth, t,
                                      position=p)
                with posefair.connect(anonymous.target, token_file=tokens.name) as right:
                    self.assertEqual(right.smooth(t, position=p).position.shape, (100, 3))

    def test_stream_errors(self):
        t, p, _ = motion(300)
        p[20, 2] = np.nan
        frames = (posefair.Track(t[i], position=p[i]) for i in range(t.size))
        self.assert_error(grpc.StatusCode.INVALID_ARGUMENT, r"frame 20.*position",
                          self.client.stream, frames, track_names=["hmd"])
        self.assert_error(grpc.StatusCode.INVALID_ARGUMENT, "one track name",
                          self.client.stream, iter([posefair.Track(0.0, position=[0, 0, 0])]),
                          track_names=["a", "b"])
        self.assert_error(grpc.StatusCode.INVALID_ARGUMENT, "lag_seconds",
                          self.client.stream, iter([]), lag_seconds=-1.0)

        def failing():
            yield posefair.Track(0.0, position=[0, 0, 0])
            raise ValueError("the tracker went away")

        with self.assertRaisesRegex(ValueError, "the tracker went away"):
            list(self.client.stream(failing(), track_names=["hmd"]))


class LocalTest(unittest.TestCase):

    def assert_gone(self, pid, port):
        with self.assertRaises(ProcessLookupError):
            os.kill(pid, 0)
        with socket.socket() as s:
            self.assertNotEqual(s.connect_ex(("127.0.0.1", port)), 0)

    def test_local_stops_its_server(self):
        with posefair.local(server_binary=SERVER) as client:
            server = client.local_server
            pid, port = server.process.pid, server.port
            t, p, _ = motion(200)
            self.assertEqual(client.smooth(t, position=p).position.shape, (200, 3))
        self.assert_gone(pid, port)

    def test_local_stops_its_server_when_the_block_raises(self):
        with self.assertRaises(KeyError):
            with posefair.local(server_binary=SERVER) as client:
                pid, port = client.local_server.process.pid, client.local_server.port
                raise KeyError("user code failed")
        self.assert_gone(pid, port)

    def test_a_server_that_cannot_start_is_an_error(self):
        with self.assertRaisesRegex(posefair.Error, "exited with code"):
            posefair.local(server_binary=SERVER, args=["--no_such_flag"])

    def test_a_named_server_that_is_not_there_is_an_error(self):
        # Named, it is the one to run: not another found on PATH or in the build.
        with self.assertRaisesRegex(posefair.Error, "server_binary /nonexistent/posefair-server"):
            posefair.local(server_binary="/nonexistent/posefair-server")


class WireTest(unittest.TestCase):
    """The numpy codec (posefair._wire) against the generated classes, byte for byte."""

    def test_tracks_encode_as_the_generated_classes_do(self):
        t, p, q = motion(1000, seed=8)
        track = posefair.Track(t, position=p, orientation=q, weight=np.linspace(0, 1, 1000),
                               pinned_frames=[3, 999], options={"alpha": 2e-5})
        ours = tracks.encode("hmd", track).join()
        reference = reference_request({"hmd": track}, {}).tracks[0].SerializeToString()
        self.assertEqual(ours, reference)
        run = tracks.encode("hmd", track, 500, 1000).join()
        self.assertEqual(list(pb.Track.FromString(run).pinned_frames), [499])
        self.assertTrue(np.array_equal(pb.Track.FromString(run).time, t[500:]))

    def test_decoding_reads_packed_and_unpacked_columns(self):
        t, p, _ = motion(50, seed=9)
        packed = pb.Track(name="a", time=t, position=p.ravel())
        decoded = _wire.decode_track(memoryview(packed.SerializeToString()),
                                              (0, packed.ByteSize()))
        self.assertEqual(decoded.name, "a")
        self.assertTrue(np.array_equal(decoded.time, t))
        self.assertTrue(np.array_equal(decoded.position, p.ravel()))
        # The same values one field each (wire type 1), as another encoder may send them.
        unpacked = b"".join(bytes([0x11]) + v.tobytes() for v in t.astype("<f8"))
        decoded = _wire.decode_track(memoryview(unpacked), (0, len(unpacked)))
        self.assertTrue(np.array_equal(decoded.time, t))


class InterfaceTest(unittest.TestCase):

    def test_every_option_is_a_documented_keyword(self):
        for function, fields in ((posefair.Client.smooth, _options.SMOOTHING_FIELDS),
                                 (posefair.Client.smooth_tracks, _options.SMOOTHING_FIELDS),
                                 (posefair.Client.stream,
                                  _options.STREAM_FIELDS + _options.SMOOTHING_FIELDS)):
            parameters = inspect.signature(function).parameters
            text = pydoc.render_doc(function)
            for field in fields:
                if function is posefair.Client.stream and field.name == "method" and \
                        field.containing_type.name == "SmoothingOptions":
                    continue  # a stream's method is the StreamMethod
                self.assertIn(field.name, parameters, function.__name__)
                self.assertIn(field.name, text)

    def test_every_keyword_reaches_its_field(self):
        samples = {"DOUBLE": 0.25, "INT32": 7, "BOOL": True, "ENUM": 2}
        for fields, build, message_of in (
                (_options.SMOOTHING_FIELDS, _options.smoothing_options, lambda m: m),
                (_options.STREAM_FIELDS, _options.split_stream_options, lambda m: m)):
            for field in fields:
                kind = next(k for k in samples if getattr(field, "TYPE_" + k) == field.type)
                message = message_of(build({field.name: samples[kind]}))
                self.assertEqual(getattr(message, field.name), samples[kind], field.name)

    def test_a_lag_of_zero_is_sent(self):
        # lag_seconds=0 asks for no lag; left out, the server's default 0.1 s.
        self.assertTrue(_options.split_stream_options({"lag_seconds": 0}).HasField("lag_seconds"))
        self.assertFalse(_options.split_stream_options({}).HasField("lag_seconds"))

    def test_help_shows_the_package(self):
        text = pydoc.render_doc(posefair)
        for name in ("connect", "local", "Track", "Error", "smooth_tracks"):
            self.assertIn(name, text)


if __name__ == "__main__":
    unittest.main(verbosity=2)
