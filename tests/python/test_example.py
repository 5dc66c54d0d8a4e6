"""examples/cup_of_coffee.py runs against a server and writes a plausible picture."""

import subprocess
import sys

import numpy as np
from PIL import Image

from conftest import REPO


def test_cup_of_coffee(server, client, tmp_path):
    out = tmp_path / "cup.png"
    script = REPO / "python_client" / "examples" / "cup_of_coffee.py"
    result = subprocess.run([sys.executable, str(script), str(out), "--address",
                             server.address, "--width", "160", "--height", "120"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == str(out)
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size == (160, 120)
        pixels = np.asarray(im.convert("RGB")).astype(int)
    assert pixels.std() > 10  # not a blank image
    scene = client.scene
    cup = scene.find("Cup of Coffee")
    assert cup is not None and cup.kind == "union"
    foam = scene.find("Foam")
    assert foam["color"][0] > foam["color"][2]  # brownish
    handle = scene.find("Handle")
    assert handle.kind == "difference"
    assert [c.kind for c in handle.children] == ["rigid_transform", "cylinder"]
    assert handle.children[0].children[0].kind == "torus"
    # the inside is hollow above the foam and closed at the bottom
    d = client.distance([[0, 1.95, 0], [0, 0.15, 0], [0, 1.0, 0.0]])
    assert d[0] > 0 and d[1] < 0
    # one undo step brings the previous scene back
    assert client.undo() == "Cup of coffee"
    assert scene.find("Cup of Coffee") is None
