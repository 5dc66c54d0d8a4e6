"""The connection under every module of the package: one gRPC channel to dfm-server, its
stub, the ``dfm-token`` metadata, the deadline of unary calls and the mapping of gRPC
failures to :class:`dfm.DfmError`.

The scene, viewers, events and mesh jobs talk to the server through a :class:`Transport`
and never through :class:`dfm.Client`, which only puts them together; so this module
imports nothing of the package but the stubs and the errors, and nothing imports the
client but the package itself.
"""

import os
import socket
import ssl
import threading
import time
from typing import Optional, Union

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


def read_ca_cert(ca_cert: Union[str, os.PathLike]) -> bytes:
    """The PEM bytes of the file ``ca_cert``; ValueError naming the file when it cannot be
    read or holds no certificate."""
    try:
        with open(ca_cert, "rb") as f:
            pem = f.read(1 << 20)
    except OSError as e:
        raise ValueError(f"ca_cert {str(ca_cert)!r}: cannot read it: {e.strerror}") from None
    if b"-----BEGIN CERTIFICATE-----" not in pem:
        raise ValueError(f"ca_cert {str(ca_cert)!r} holds no PEM certificate (the server's "
                         f"--tls-cert file, or the CA that signed it)")
    return pem


def _tls_probe(address: str, ca_pem: Optional[bytes], wait: float = 2.0):
    """What one TLS handshake with ``address`` says about a channel that failed to
    connect: (speaks_tls, verify_error). speaks_tls is None when nothing answered (no
    server yet), False when the server answered but not in TLS, True when it completed a
    handshake; verify_error is why its certificate does not verify against ``ca_pem``
    (None when it does or when ``ca_pem`` is None)."""
    host, _, port = address.rpartition(":")
    host = host.strip("[]")
    try:
        sock = socket.create_connection((host, int(port)), timeout=wait)
    except (OSError, ValueError):
        return None, None

    def handshake(context) -> None:
        with context.wrap_socket(sock, server_hostname=host) as tls:
            tls.do_handshake()

    try:
        anything = ssl.SSLContext(ssl.PROTOCOL_TLS_CLIENT)
        anything.check_hostname = False
        anything.verify_mode = ssl.CERT_NONE
        anything.set_alpn_protocols(["h2"])
        handshake(anything)
    except (ssl.SSLError, OSError):
        return False, None  # a plaintext HTTP/2 server drops a ClientHello
    finally:
        sock.close()
    if ca_pem is None:
        return True, None
    try:
        sock = socket.create_connection((host, int(port)), timeout=wait)
    except OSError:
        return True, None
    try:
        checked = ssl.create_default_context(cadata=ca_pem.decode("ascii", "replace"))
        checked.set_alpn_protocols(["h2"])
        handshake(checked)
    except ssl.SSLCertVerificationError as e:
        return True, e.verify_message or str(e)
    except (ssl.SSLError, OSError):
        pass
    finally:
        sock.close()
    return True, None


class Transport:
    """A channel to the server at ``address`` that is ready (or :class:`dfm.Unavailable`
    after ``timeout`` seconds). ``timeout`` is also the deadline of each unary call (None:
    none) and may be changed at any time. Closing it ends every call and stream on it.

    ``ca_cert``: the path of a PEM certificate (the server's ``--tls-cert``, or the CA
    that signed it); the channel then speaks TLS and checks the server against it. A
    channel whose TLS expectation does not match the server fails at once with a message
    saying so, instead of waiting ``timeout`` seconds."""

    def __init__(self, address: str, token: Optional[str] = None,
                 timeout: Optional[float] = 10.0,
                 ca_cert: Optional[Union[str, os.PathLike]] = None):
        check_address(address)
        self.address = address
        self.timeout = timeout
        self.metadata = (("dfm-token", token),) if token else None
        self.closed = False
        self._pending = set()  # fire-and-forget calls in flight (call_async)
        ca_pem = read_ca_cert(ca_cert) if ca_cert is not None else None
        if ca_pem is None:
            self.channel = grpc.insecure_channel(address, options=CHANNEL_OPTIONS)
        else:
            self.channel = grpc.secure_channel(
                address, grpc.ssl_channel_credentials(root_certificates=ca_pem),
                options=CHANNEL_OPTIONS)
        try:
            self._wait_ready(ca_cert, ca_pem)
        except BaseException:
            self.channel.close()
            raise
        self.stub = pb_grpc.ModelerStub(self.channel)

    def _wait_ready(self, ca_cert, ca_pem: Optional[bytes]) -> None:
        """Waits for the channel to be ready. Each failed connection attempt is looked
        at with :func:`_tls_probe`: a TLS mismatch raises at once; anything else (no
        server yet) keeps waiting until ``timeout``."""
        address, timeout = self.address, self.timeout
        changed = threading.Condition()
        states = []

        def watch(state) -> None:
            with changed:
                states.append(state)
                changed.notify_all()

        deadline = None if timeout is None else time.monotonic() + timeout
        self.channel.subscribe(watch, try_to_connect=True)
        try:
            while True:
                with changed:
                    while not states:
                        left = None if deadline is None else deadline - time.monotonic()
                        if left is not None and left <= 0:
                            raise Unavailable(
                                grpc.StatusCode.UNAVAILABLE,
                                f"no dfm-server answered at {address} within "
                                f"{timeout} s: is one running there? Start it with "
                                f"'dfm-server --listen {address}', or check the host and "
                                f"port (dfm-server listens on 127.0.0.1:50051 by default)")
                        changed.wait(left)
                    seen, states[:] = list(states), []
                if grpc.ChannelConnectivity.READY in seen:
                    return
                if grpc.ChannelConnectivity.TRANSIENT_FAILURE in seen:
                    self._explain_failure(ca_cert, ca_pem)
        finally:
            self.channel.unsubscribe(watch)

    def _explain_failure(self, ca_cert, ca_pem: Optional[bytes]) -> None:
        """Raises :class:`dfm.Unavailable` when a failed connection was a TLS mismatch."""
        address = self.address
        if address.startswith("unix:"):
            return
        speaks_tls, verify_error = _tls_probe(address, ca_pem)
        if speaks_tls and ca_pem is None:
            raise Unavailable(grpc.StatusCode.UNAVAILABLE,
                              f"the dfm-server at {address} speaks TLS and this client "
                              f"connected in plaintext: pass ca_cert=PATH, the server's "
                              f"certificate (its --tls-cert file) or the CA that signed it, "
                              f"e.g. dfm.connect({address!r}, token=..., ca_cert='cert.pem')")
        if speaks_tls is False and ca_pem is not None:
            raise Unavailable(grpc.StatusCode.UNAVAILABLE,
                              f"the dfm-server at {address} does not speak TLS but "
                              f"ca_cert={str(ca_cert)!r} asks for it: connect without "
                              f"ca_cert, or start the server with --tls-cert and --tls-key")
        if speaks_tls and verify_error:
            raise Unavailable(grpc.StatusCode.UNAVAILABLE,
                              f"the TLS certificate of the dfm-server at {address} does not "
                              f"verify against ca_cert={str(ca_cert)!r}: {verify_error} "
                              f"(the certificate must name the host you connect to, e.g. "
                              f"subjectAltName=IP:127.0.0.1 or DNS:gpu-box)")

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
