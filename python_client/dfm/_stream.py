"""A cancellable iterator over a server-streaming gRPC call, with timeouts.

A daemon thread reads the call into a queue, so that waiting for the next message can
time out (gRPC's own iterators block without a limit) and so that ``cancel()`` works from
any thread.
"""

import queue
import threading
from typing import Callable, Generic, Optional, TypeVar

import grpc

from dfm.errors import from_rpc_error

T = TypeVar("T")
_END = object()


class _State:
    cancelled = False


def _pump(call, out: "queue.Queue", state: _State) -> None:
    try:
        for message in call:
            out.put(message)
        out.put(_END)
    except grpc.RpcError as e:
        out.put(_END if state.cancelled else from_rpc_error(e))
    except BaseException as e:  # noqa: BLE001 — handed to the reader
        out.put(e)


class Stream(Generic[T]):
    """Iterates over the messages of a streaming call, converted by ``convert``.

    ``timeout`` (seconds, None = wait forever) ends the iteration when no message arrives
    in time (the call is then cancelled). :meth:`get` waits for one message with its own
    timeout and raises :class:`TimeoutError` instead. :meth:`cancel` (also :meth:`close`,
    leaving a ``with`` block, or garbage collection) cancels the call. Errors from the
    server surface as :class:`dfm.DfmError`.
    """

    def __init__(self, call, convert: Callable[[object], T], timeout: Optional[float] = None,
                 name: str = "dfm-stream", on_take: Optional[Callable[[object], None]] = None):
        self._call = call
        self._convert = convert
        self._on_take = on_take  # told of each message handed out (frame acknowledgement)
        self.timeout = timeout
        self._queue: "queue.Queue" = queue.Queue()
        self._state = _State()
        self._finished = False
        # The thread holds no reference to the Stream, so dropping the Stream (e.g. after
        # `break` in a for loop) garbage-collects it, and __del__ cancels the call.
        self._thread = threading.Thread(target=_pump, args=(call, self._queue, self._state),
                                        name=name, daemon=True)
        self._thread.start()

    def get(self, timeout: Optional[float] = None) -> T:
        """The next message; TimeoutError when none arrives within ``timeout`` seconds,
        EOFError when the stream has ended (or was cancelled)."""
        if self._finished:
            raise EOFError("the stream has ended")
        try:
            item = self._queue.get(timeout=timeout)
        except queue.Empty:
            raise TimeoutError(f"no message within {timeout} s") from None
        if item is _END:
            self._finished = True
            raise EOFError("the stream has ended")
        if isinstance(item, BaseException):
            self._finished = True
            self._cancel_call()
            raise item
        if self._on_take is not None:
            self._on_take(item)
        return self._convert(item)

    def __iter__(self) -> "Stream[T]":
        return self

    def __next__(self) -> T:
        try:
            return self.get(self.timeout)
        except EOFError:
            raise StopIteration from None
        except TimeoutError:
            self.cancel()
            raise StopIteration from None

    def _cancel_call(self) -> None:
        try:
            self._call.cancel()
        except Exception:  # noqa: BLE001 — already finished or channel closed
            pass

    def cancel(self) -> None:
        """Cancels the call; iteration then ends."""
        if not self._state.cancelled:
            self._state.cancelled = True
            self._cancel_call()
        self._finished = True

    close = cancel

    @property
    def cancelled(self) -> bool:
        """True once :meth:`cancel` was called."""
        return self._state.cancelled

    def __enter__(self) -> "Stream[T]":
        return self

    def __exit__(self, *exc) -> None:
        self.cancel()

    def __del__(self) -> None:
        try:
            self.cancel()
        except Exception:  # noqa: BLE001
            pass
