"""A posefair-server of the caller's own on a free loopback port, for posefair.local().

It starts the server with --listen 127.0.0.1:0, reads the port the server prints, and on stop
sends SIGTERM (the server drains its calls), then SIGKILL after a grace period. Servers still
running at interpreter exit are stopped then.
"""
from __future__ import annotations

import atexit
import collections
import os
import re
import shutil
import subprocess
import threading
import weakref
from typing import Deque, List, Optional, Sequence

import grpc

from posefair import _build
from posefair.errors import Error

_LISTENING = re.compile(r"posefair-server: listening on \S+ \(port (\d+)\)")
_RUNNING: "weakref.WeakSet[LocalServer]" = weakref.WeakSet()


def find_server(path: Optional[str] = None) -> str:
    """The posefair-server to run: `path`, else $POSEFAIR_SERVER, else the one on PATH, else the
    one this package was built beside. One named (path or $POSEFAIR_SERVER) must be there."""
    for named, how in ((path, "server_binary"), (os.environ.get("POSEFAIR_SERVER"),
                                                 "$POSEFAIR_SERVER")):
        if named:
            if os.path.isfile(named) and os.access(named, os.X_OK):
                return named
            raise Error(grpc.StatusCode.FAILED_PRECONDITION,
                        f"{how} {named}: not an executable file")
    for candidate in (shutil.which("posefair-server"), _build.SERVER_BINARY):
        if candidate and os.access(candidate, os.X_OK):
            return candidate
    raise Error(grpc.StatusCode.FAILED_PRECONDITION,
                "no posefair-server found: install it (scripts/install-python.sh), put it on "
                "PATH or name it with server_binary= or $POSEFAIR_SERVER")


class LocalServer:
    """A running posefair-server process. Class invariant: port is set once start() returns."""

    def __init__(self, binary: Optional[str] = None, args: Sequence[str] = (),
                 startup_timeout: float = 30.0, grace_seconds: float = 2.0) -> None:
        self.binary = find_server(binary)
        self.args = list(args)
        self.startup_timeout = startup_timeout
        self.grace_seconds = grace_seconds
        self.port: Optional[int] = None
        self.process: Optional[subprocess.Popen] = None
        self._lines: Deque[str] = collections.deque(maxlen=200)
        self._ready = threading.Event()
        self._reader: Optional[threading.Thread] = None

    @property
    def target(self) -> str:
        return f"127.0.0.1:{self.port}"

    def lines(self) -> List[str]:
        """The server's recent log lines (stderr)."""
        return list(self._lines)

    def start(self) -> "LocalServer":
        command = [self.binary, "--listen", "127.0.0.1:0",
                   "--grace_seconds", str(self.grace_seconds), *self.args]
        self.process = subprocess.Popen(command, stdin=subprocess.DEVNULL,
                                        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                        text=True, errors="replace", start_new_session=True)
        _RUNNING.add(self)
        self._reader = threading.Thread(target=self._read, daemon=True,
                                        name="posefair-server log")
        self._reader.start()
        if not self._ready.wait(self.startup_timeout) or self.port is None:
            tail = "; ".join(self.lines()[-5:])
            code = self.process.poll()
            if code is None and self._reader is not None and not self._reader.is_alive():
                try:  # its log ended: the server is exiting
                    code = self.process.wait(5)
                except subprocess.TimeoutExpired:
                    pass
            self.stop()
            state = (f"exited with code {code}" if code is not None else
                     f"did not report its port within {self.startup_timeout} s")
            raise Error(grpc.StatusCode.UNAVAILABLE, f"{self.binary} {state}: {tail}")
        return self

    def _read(self) -> None:
        assert self.process is not None and self.process.stderr is not None
        for line in self.process.stderr:
            line = line.rstrip("\n")
            self._lines.append(line)
            match = _LISTENING.search(line)
            if match and self.port is None:
                self.port = int(match.group(1))
                self._ready.set()
        self._ready.set()  # the server ended: start() stops waiting

    def stop(self) -> None:
        """Ends the server (SIGTERM, then SIGKILL after the grace period) and waits for it."""
        process, self.process = self.process, None
        if process is None:
            return
        if process.poll() is None:
            process.terminate()
            try:
                process.wait(self.grace_seconds + 5)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        if self._reader is not None:
            self._reader.join(5)
        if process.stderr is not None:
            process.stderr.close()
        _RUNNING.discard(self)


@atexit.register
def _stop_all() -> None:
    for server in list(_RUNNING):
        server.stop()
