"""Locates the gRPC stubs generated from ``proto/dfm.proto`` at build time.

The stubs (``dfm_pb2.py`` and ``dfm_pb2_grpc.py``) are build outputs, never committed. They
import each other as top-level modules, so their folder goes on ``sys.path``: the folder
named by the environment variable ``DFM_STUBS_DIR`` when it is set, else
``<repository>/build/python`` (two levels above this package).
"""

import os
import sys

_DEFAULT_DIR = os.path.normpath(
    os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "build", "python"))


def _stubs_dir() -> str:
    return os.environ.get("DFM_STUBS_DIR") or _DEFAULT_DIR


def _load():
    directory = _stubs_dir()
    if os.path.isfile(os.path.join(directory, "dfm_pb2.py")) and directory not in sys.path:
        sys.path.insert(0, directory)
    try:
        import dfm_pb2  # noqa: F401  (generated)
        import dfm_pb2_grpc  # noqa: F401
    except ImportError as e:
        raise ImportError(
            "dfm: cannot import the generated gRPC stubs dfm_pb2 / dfm_pb2_grpc "
            f"({e}). Looked in DFM_STUBS_DIR={os.environ.get('DFM_STUBS_DIR', '(unset)')!r} "
            f"and in the build tree {_DEFAULT_DIR!r}. Build the project (the stubs are "
            "generated into build/python) or set DFM_STUBS_DIR to the folder holding "
            "dfm_pb2.py.") from e
    return dfm_pb2, dfm_pb2_grpc


pb, pb_grpc = _load()

__all__ = ["pb", "pb_grpc"]
