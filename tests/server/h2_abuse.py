#!/usr/bin/env python3
"""Raw HTTP/2 abuse of a posefair-server on loopback, for the abuse tests (abuse_test.py).

What a careless client or an attacker sends that no gRPC library would: calls that open and
never send a message, HEADERS + RST_STREAM in a loop (rapid reset, CVE-2023-44487), a header
block that never ends (CONTINUATION flood), and idle TCP connections in bulk. Every loop is
bounded in count and time, and only loopback addresses are accepted as targets.

Usage: h2_abuse.py MODE HOST PORT [--seconds S] [--count N] [--source ADDR]
  MODE: idle-calls | rapid-reset | continuation | connections
"""
import argparse
import ipaddress
import socket
import struct
import sys
import threading
import time

PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n"
DATA, HEADERS, RST_STREAM, SETTINGS, PING, GOAWAY, CONTINUATION = 0, 1, 3, 4, 6, 7, 9
END_STREAM, ACK, END_HEADERS = 0x1, 0x1, 0x4
CANCEL = 8


def frame(kind, flags, stream, payload=b""):
    return struct.pack(">I", len(payload))[1:] + bytes([kind, flags]) + struct.pack(">I", stream) + payload


def literal(name, value):
    """HPACK literal header field without indexing, new name, no Huffman (RFC 7541 6.2.2)."""
    def string(s):
        b = s.encode()
        assert len(b) < 127
        return bytes([len(b)]) + b
    return b"\x00" + string(name) + string(value)


def header_block(path, authority):
    return b"".join(literal(n, v) for n, v in [
        (":method", "POST"), (":scheme", "http"), (":path", path), (":authority", authority),
        ("content-type", "application/grpc"), ("te", "trailers")])


class Connection:
    """One HTTP/2 connection; a reader thread answers SETTINGS and PING and drops the rest."""

    def __init__(self, host, port, source=None):
        self.sock = socket.create_connection((host, port), timeout=5,
                                             source_address=(source, 0) if source else None)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.closed = False
        self.goaway = False
        self.lock = threading.Lock()
        self.send(PREFACE + frame(SETTINGS, 0, 0))
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()
        self.next_stream = 1

    def send(self, data):
        with self.lock:
            self.sock.sendall(data)

    def _read(self):
        buf = b""
        try:
            while True:
                chunk = self.sock.recv(65536)
                if not chunk:
                    break
                buf += chunk
                while len(buf) >= 9:
                    length = int.from_bytes(buf[:3], "big")
                    if len(buf) < 9 + length:
                        break
                    kind, flags = buf[3], buf[4]
                    payload = buf[9:9 + length]
                    buf = buf[9 + length:]
                    if kind == SETTINGS and not flags & ACK:
                        self.send(frame(SETTINGS, ACK, 0))
                    elif kind == PING and not flags & ACK:
                        self.send(frame(PING, ACK, 0, payload))
                    elif kind == GOAWAY:
                        self.goaway = True
        except OSError:
            pass
        self.closed = True

    def open_stream(self, path, end_headers=True):
        stream = self.next_stream
        self.next_stream += 2
        block = header_block(path, "localhost")
        self.send(frame(HEADERS, END_HEADERS if end_headers else 0, stream, block))
        return stream

    def close(self):
        try:
            self.sock.close()
        except OSError:
            pass


def reconnect(args, end):
    """A new connection, retried while the server restarts; None once `end` has passed."""
    while time.monotonic() < end:
        try:
            return Connection(args.host, args.port, args.source)
        except OSError:
            time.sleep(0.05)
    return None


def idle_calls(args):
    """`count` SmoothChunked calls that open and never send a chunk, held for `seconds`."""
    conns, opened = [], 0
    while opened < args.count:
        c = Connection(args.host, args.port, args.source)
        conns.append(c)
        for _ in range(min(50, args.count - opened)):
            c.open_stream("/posefair.v1.MotionSmoother/SmoothChunked")
            opened += 1
    time.sleep(args.seconds)
    for c in conns:
        c.close()
    print(f"idle-calls: {opened} calls held {args.seconds} s")


def rapid_reset(args):
    """HEADERS then RST_STREAM, as fast as the socket takes them, for `seconds`."""
    end = time.monotonic() + args.seconds
    sent = reconnects = 0
    c = Connection(args.host, args.port, args.source)
    while c is not None and time.monotonic() < end and sent < args.count:
        try:
            stream = c.open_stream(args.path)
            c.send(frame(RST_STREAM, 0, stream, struct.pack(">I", CANCEL)))
            sent += 1
        except OSError:
            reconnects += 1
            c.close()
            c = reconnect(args, end)
    if c is not None:
        c.close()
    print(f"rapid-reset: {sent} streams reset, {reconnects} reconnects")


def continuation(args):
    """HEADERS without END_HEADERS, then CONTINUATION frames that never end the block."""
    end = time.monotonic() + args.seconds
    sent = 0
    c = Connection(args.host, args.port, args.source)
    stream = c.open_stream("/posefair.v1.MotionSmoother/Smooth", end_headers=False)
    filler = literal("x-filler", "a" * 100) * 150  # ~16 KB of header block per frame
    try:
        while time.monotonic() < end and sent < args.count and not c.closed:
            c.send(frame(CONTINUATION, 0, stream, filler))
            sent += len(filler)
    except OSError:
        pass
    closed = c.closed or c.goaway
    c.close()
    print(f"continuation: {sent} bytes sent, server closed the connection: {closed}")


def connections(args):
    """`count` TCP connections with the HTTP/2 preface, held for `seconds`, then closed."""
    socks, refused = [], 0
    for _ in range(args.count):
        try:
            s = socket.create_connection((args.host, args.port), timeout=2,
                                         source_address=(args.source, 0) if args.source else None)
            s.sendall(PREFACE + frame(SETTINGS, 0, 0))
            socks.append(s)
        except OSError:
            refused += 1
    time.sleep(args.seconds)
    for s in socks:
        s.close()
    print(f"connections: {len(socks)} held {args.seconds} s, {refused} failed")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("mode", choices=["idle-calls", "rapid-reset", "continuation", "connections"])
    p.add_argument("host")
    p.add_argument("port", type=int)
    p.add_argument("--seconds", type=float, default=5)
    p.add_argument("--count", type=int, default=10_000_000)
    p.add_argument("--source", default=None)
    p.add_argument("--path", default="/posefair.v1.MotionSmoother/Smooth",
                   help="the method rapid-reset opens")
    args = p.parse_args()
    if not ipaddress.ip_address(args.host).is_loopback:
        sys.exit("h2_abuse.py attacks loopback addresses only")
    args.seconds = min(args.seconds, 60)
    {"idle-calls": idle_calls, "rapid-reset": rapid_reset, "continuation": continuation,
     "connections": connections}[args.mode](args)


if __name__ == "__main__":
    main()
