"""Exceptions: every error the server returns surfaces as a :class:`DfmError`.

The subclass follows the gRPC status code (``INVALID_ARGUMENT`` → :class:`InvalidArgument`,
``NOT_FOUND`` → :class:`NotFound`...). ``.code`` is the :class:`grpc.StatusCode`,
``.message`` the server's reason ("radius must be in [0.0001, 10000], got -1"), which is
also ``str(error)``.

Bad input that the client can recognise without asking the server (an unknown node kind
or parameter name, a vector with the wrong number of components, points that are not an
(N, 3) array) raises ``ValueError`` or ``TypeError`` before anything is sent.
"""

from typing import Dict, Optional, Type

import grpc


class DfmError(Exception):
    """An error returned by dfm-server (or the transport): ``.code`` and ``.message``."""

    def __init__(self, code: grpc.StatusCode, message: str,
                 rpc_error: Optional[grpc.RpcError] = None):
        super().__init__(message)
        self.code = code
        self.message = message
        self.rpc_error = rpc_error

    def __str__(self) -> str:
        return self.message

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.code.name}: {self.message!r})"


class Cancelled(DfmError):
    """CANCELLED: the call was cancelled (usually by this client)."""


class Unknown(DfmError):
    """UNKNOWN."""


class InvalidArgument(DfmError):
    """INVALID_ARGUMENT: bad input; the message says which value and why."""


class DeadlineExceeded(DfmError):
    """DEADLINE_EXCEEDED: the call took longer than the client's timeout."""


class NotFound(DfmError):
    """NOT_FOUND: an unknown node or viewer."""


class AlreadyExists(DfmError):
    """ALREADY_EXISTS."""


class PermissionDenied(DfmError):
    """PERMISSION_DENIED."""


class ResourceExhausted(DfmError):
    """RESOURCE_EXHAUSTED: a message or scene over the server's size limits."""


class FailedPrecondition(DfmError):
    """FAILED_PRECONDITION: e.g. nothing to undo, or a shader that does not link."""


class Aborted(DfmError):
    """ABORTED."""


class OutOfRange(DfmError):
    """OUT_OF_RANGE."""


class Unimplemented(DfmError):
    """UNIMPLEMENTED: the server does not offer this call."""


class Internal(DfmError):
    """INTERNAL: a server-side failure."""


class Unavailable(DfmError):
    """UNAVAILABLE: no server at the address (or the connection dropped)."""


class DataLoss(DfmError):
    """DATA_LOSS."""


class Unauthenticated(DfmError):
    """UNAUTHENTICATED: the call lacked the server's token (``dfm-token`` metadata)."""


_BY_CODE: Dict[grpc.StatusCode, Type[DfmError]] = {
    grpc.StatusCode.CANCELLED: Cancelled,
    grpc.StatusCode.UNKNOWN: Unknown,
    grpc.StatusCode.INVALID_ARGUMENT: InvalidArgument,
    grpc.StatusCode.DEADLINE_EXCEEDED: DeadlineExceeded,
    grpc.StatusCode.NOT_FOUND: NotFound,
    grpc.StatusCode.ALREADY_EXISTS: AlreadyExists,
    grpc.StatusCode.PERMISSION_DENIED: PermissionDenied,
    grpc.StatusCode.RESOURCE_EXHAUSTED: ResourceExhausted,
    grpc.StatusCode.FAILED_PRECONDITION: FailedPrecondition,
    grpc.StatusCode.ABORTED: Aborted,
    grpc.StatusCode.OUT_OF_RANGE: OutOfRange,
    grpc.StatusCode.UNIMPLEMENTED: Unimplemented,
    grpc.StatusCode.INTERNAL: Internal,
    grpc.StatusCode.UNAVAILABLE: Unavailable,
    grpc.StatusCode.DATA_LOSS: DataLoss,
    grpc.StatusCode.UNAUTHENTICATED: Unauthenticated,
}


def error_for(code: grpc.StatusCode, message: str,
              rpc_error: Optional[grpc.RpcError] = None) -> DfmError:
    """The :class:`DfmError` subclass for ``code``."""
    return _BY_CODE.get(code, DfmError)(code, message, rpc_error)


def from_rpc_error(error: grpc.RpcError) -> DfmError:
    """Converts a :class:`grpc.RpcError` into the matching :class:`DfmError`."""
    code = error.code() if hasattr(error, "code") else grpc.StatusCode.UNKNOWN
    details = error.details() if hasattr(error, "details") else None
    if code is None:
        code = grpc.StatusCode.UNKNOWN
    return error_for(code, details or code.name.lower().replace("_", " "), error)
