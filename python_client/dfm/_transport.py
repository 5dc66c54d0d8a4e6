"""The connection under every module of the package: one gRPC channel to dfm-server, its
stub, the ``dfm-token`` metadata, the deadline of unary calls and the mapping of gRPC
failures to :class:`dfm.DfmError`.

The scene, viewers, events and mesh jobs talk to the server through a :class:`Transport`
and never through :class:`dfm.Client`, which only puts them together; so this module
imports nothing of the package but the stubs and the errors, and nothing imports the
client but the package itself.
"""

from typing import Optional

import grpc

from dfm._stubs import pb_grpc
from dfm.errors import Unavailable, from_rpc_error

CHANNEL_OPTIONS = [
    # Frames (RAW 4096 x 4096 is 48 MiB) and distance replies exceed gRPC's default 4 MiB;
    # the server enforces its own request limit (16 MiB) and says RESOURCE_EXHAUSTED.
    ("grpc.max_receive_message_length", -1),
    ("grpc.max_send_message_length", -1),
]

#: "Use the transport's own deadline" (``timeout``), as opposed to None (no deadline).
DEFAULT_TIMEOUT = object()


def check_address(address) -> None:
    """HOST:PORT (a name, an IPv4 address or a bracketed IPv6 one, and a port 1..65535);
    ValueError saying what is wrong otherwise, before anything waits on the network."""
    if not isinstance(address, str) or not address:
        raise ValueError(f"a dfm-server address is a 'HOST:PORT' string, got {address!r}")
    if address.startswith("unix:"):
        return
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port or (host.count(":") and not host.startswith("[")):
        raise ValueError(f"address {address!r} has no port: use HOST:PORT, "
                         f"e.g. 127.0.0.1:50051")
    if not port.isdigit() or not 1 <= int(port) <= 65535:
        raise ValueError(f"address {address!r}: the port must be a number in 1..65535, "
                         f"got {port!r}")


class Transport:
    """A channel to the server at ``address`` that is ready (or :class:`dfm.Unavailable`
    after ``timeout`` seconds). ``timeout`` is also the deadline of each unary call (None:
    none) and may be changed at any time. Closing it ends every call and stream on it."""

    def __init__(self, address: str, token: Optional[str] = None,
                 timeout: Optional[float] = 10.0):
        check_address(address)
        self.address = address
        self.timeout = timeout
        self.metadata = (("dfm-token", token),) if token else None
        self.closed = False
        self._pending = set()  # fire-and-forget calls in flight (call_async)
        self.channel = grpc.insecure_channel(address, options=CHANNEL_OPTIONS)
        try:
            grpc.channel_ready_future(self.channel).result(timeout=timeout)
        except grpc.FutureTimeoutError:
            self.channel.close()
            raise Unavailable(grpc.StatusCode.UNAVAILABLE,
                              f"no dfm-server answered at {address} within "
                              f"{timeout} s: is one running there? Start it with "
                              f"'dfm-server --listen {address}', or check the host and "
                              f"port (dfm-server listens on 127.0.0.1:50051 by default)"
                              ) from None
        except BaseException:
            self.channel.close()
            raise
        self.stub = pb_grpc.ModelerStub(self.channel)

    def deadline(self, timeout=DEFAULT_TIMEOUT) -> Optional[float]:
        """``timeout``, or the transport's own when it is :data:`DEFAULT_TIMEOUT`."""
        return self.timeout if timeout is DEFAULT_TIMEOUT else timeout

    def check_open(self) -> None:
        if self.closed:
            raise RuntimeError(f"this dfm client of {self.address} is closed")

    def call(self, method: str, request, timeout=DEFAULT_TIMEOUT):
        """The reply of the unary ``method`` (a Modeler RPC name); a failure raises the
        matching :class:`dfm.DfmError`."""
        self.check_open()
        try:
            return getattr(self.stub, method)(request, timeout=self.deadline(timeout),
                                              metadata=self.metadata)
        except grpc.RpcError as e:
            raise from_rpc_error(e) from None

    def call_async(self, method: str, request) -> None:
        """Fire and forget (frame acknowledgements): never blocks, errors are dropped,
        since a lost acknowledgement only delays the next frame until the stream ends."""
        if self.closed:
            return
        try:
            future = getattr(self.stub, method).future(request, timeout=self.timeout,
                                                       metadata=self.metadata)
        except (grpc.RpcError, ValueError):
            return  # the channel is closing
        # gRPC cancels a call whose future is garbage-collected: keep it until it is done.
        self._pending.add(future)
        future.add_done_callback(self._pending.discard)

    def stream(self, method: str, request, timeout: Optional[float] = None):
        """The call object of the server-streaming ``method`` (iterate it; its errors are
        :class:`grpc.RpcError`, see :func:`dfm.errors.from_rpc_error`). ``timeout``: the
        deadline of the whole stream (None: none)."""
        self.check_open()
        return getattr(self.stub, method)(request, timeout=timeout, metadata=self.metadata)

    def raw_unary(self, path: str):
        """A unary callable for ``path`` ("/dfm.v1.Modeler/QueryDistance") that sends and
        returns serialized bytes, for messages put together without protobuf."""
        return self.channel.unary_unary(path, request_serializer=None,
                                        response_deserializer=None)

    def close(self) -> None:
        """Closes the channel; idempotent."""
        if not self.closed:
            self.closed = True
            self.channel.close()
