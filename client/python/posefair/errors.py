"""posefair.Error: the one exception the package raises for a failed call.

It carries the gRPC status code and the server's message, which names the track, the frame and
the field (for example "track hmd: frame 7, field position: not finite"), and the request id
the call was sent with, which the server logs.
"""
from __future__ import annotations

import secrets
from typing import Optional

import grpc


class Error(Exception):
    """A posefair call failed.

    Attributes:
      code: the grpc.StatusCode (INVALID_ARGUMENT for bad input, checked here or by the server).
      message: the server's message (or this package's, for input it refused before sending).
      request_id: the x-request-id the call went with, or None when nothing was sent.
    """

    def __init__(self, code: grpc.StatusCode, message: str, request_id: Optional[str] = None):
        self.code = code
        self.message = message
        self.request_id = request_id
        text = f"{code.name}: {message}"
        if request_id:
            text += f" (request id {request_id})"
        super().__init__(text)


def invalid_argument(message: str) -> Error:
    """The error for input refused before anything is sent."""
    return Error(grpc.StatusCode.INVALID_ARGUMENT, message)


def from_rpc_error(error: grpc.RpcError, request_id: Optional[str]) -> Error:
    """A gRPC failure as an Error with the same code and message."""
    code = error.code() if hasattr(error, "code") else grpc.StatusCode.UNKNOWN
    details = error.details() if hasattr(error, "details") else str(error)
    return Error(code or grpc.StatusCode.UNKNOWN, details or "", request_id)


def went_away(error: Error) -> bool:
    """Whether a call failed because its server went away (UNAVAILABLE: draining or lost;
    CANCELLED: gRPC 1.51 ends calls that reach a server as it shuts down): such a call may be
    sent again, as client/client.h's ServerWentAway says."""
    return error.code in (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.CANCELLED)


def new_request_id() -> str:
    """16 hex digits, as the C++ client's ids."""
    return secrets.token_hex(8)
