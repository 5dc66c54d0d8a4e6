"""Docs that run (issue 15): every ```python block of python_client/README.md runs, in
order, in one namespace, against a real dfm-server on the built-in demo scene, the way a
reader pastes them one after the other. The example files the README names (an image,
a bump map, a sky, a mesh) are made or copied into a scratch folder first. The only
rewrite is the address: the README's addresses become the test server's. A block that
stops working fails here with its number, its first line and the error."""

import re
import shutil
import textwrap

import numpy as np
import pytest
from PIL import Image

from conftest import REPO, ServerProcess

README = REPO / "python_client" / "README.md"


def python_blocks(text: str):
    """(line number, code) of every fenced python block, dedented (some sit in lists)."""
    out = []
    for m in re.finditer(r"^([ \t]*)```python\n(.*?)^[ \t]*```", text, re.S | re.M):
        out.append((text.count("\n", 0, m.start()) + 1, textwrap.dedent(m.group(2))))
    return out


@pytest.fixture
def readme_server():
    # The demo scene, as `dfm-server` serves it by default; the shader block needs
    # custom shaders allowed.
    s = ServerProcess("--allow-custom-shaders")
    yield s
    s.stop()


def test_every_python_block_of_the_readme_runs_in_order(readme_server, tmp_path, monkeypatch):
    blocks = python_blocks(README.read_text())
    assert len(blocks) >= 20, "the README's examples were not found"
    monkeypatch.chdir(tmp_path)
    rng = np.random.default_rng(1)
    Image.fromarray(rng.integers(0, 255, (32, 64, 3), dtype=np.uint8)).save("latlong.png")
    Image.fromarray(rng.integers(0, 255, (32, 32), dtype=np.uint8)).save("bumps.png")
    Image.fromarray(rng.integers(0, 255, (32, 64, 3), dtype=np.uint8)).save("sky.jpg")
    shutil.copy(REPO / "tests" / "data" / "meshes" / "stanford-bunny.obj", "bunny.obj")
    address = readme_server.address
    namespace = {}
    try:
        for line, code in blocks:
            code = re.sub(r'"(127\.0\.0\.1|10\.0\.0\.5):50051"', f'"{address}"', code)
            code = code.replace("dfm.connect()", f'dfm.connect("{address}")')
            try:
                exec(compile(code, f"{README.name}:{line}", "exec"), namespace)
            except Exception as e:  # noqa: BLE001 - the failure names the block
                first = code.strip().splitlines()[0]
                pytest.fail(f"README block at line {line} ({first!r}) failed: "
                            f"{type(e).__name__}: {e}", pytrace=False)
    finally:
        client = namespace.get("client")
        if client is not None:
            client.close()
    # What the blocks wrote is there.
    for name in ("slice.png", "ball.off", "cup.json", "top.png"):
        assert (tmp_path / name).stat().st_size > 0, name
