"""Distance queries through the Python client: points per second, end to end.

Starts its own dfm-server on a free loopback port for each scene, builds the scene
through the Python API, and times ``client.distance`` and ``client.distance_and_nodes``
on a million float64 points (numpy's default dtype, so the client's conversion counts).

    PYTHONPATH=python_client /usr/bin/python3 bench/distance_client_bench.py \
        [--server build/server/tools/dfm-server] [--points 1000000] [--repeat 5] \
        [--scenes demo,1000,file:10000]

Scenes: ``demo`` (the server's built-in demo scene) and N (N spheres, each under its own
rigid_transform made by ``node.translate``, on a square grid in the x-z plane, radius
0.4, spacing 1, on the minimal two-light scene), or file:N (the same scene loaded as one
scene file, quicker for large N). Points are uniform in the scene's box
grown by 1. Prints one line per scene and call: best and median rate of the repeats. A server that
refuses an object (a parameter-slot cap) gets the scene of the objects it took, and the
line names their number.
"""

import argparse
import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "python_client"))
import dfm  # noqa: E402

_LISTENING = re.compile(rb"dfm-server: listening on (\S+):(\d+)")
EMPTY_SCENE = REPO / "tests" / "python" / "data" / "empty_scene.json"


def start_server(binary: str, *args: str):
    proc = subprocess.Popen([binary, "--listen", "127.0.0.1:0", "--backend", "auto", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                            stdin=subprocess.DEVNULL)
    for line in proc.stdout:
        m = _LISTENING.search(line)
        if m:
            return proc, f"{m.group(1).decode()}:{m.group(2).decode()}"
    raise RuntimeError(f"{binary} exited before listening")


def build_spheres(client, n: int):
    side = math.ceil(math.sqrt(n))
    t0 = time.perf_counter()
    built = 0
    for i in range(n):
        try:
            s = client.scene.sphere(radius=0.4)
        except dfm.FailedPrecondition as e:  # a server with a parameter-slot cap
            print(f"  the server refused object {i + 1}: {e}", flush=True)
            break
        try:
            s.translate(i % side - side / 2, 0.4, i // side - side / 2)
        except dfm.FailedPrecondition as e:
            print(f"  the server refused the transform of object {i + 1}: {e}", flush=True)
            s.delete()
            break
        built += 1
    half = side / 2 + 1
    return built, (-half, -1.0, -half), (half, 2.0, half), time.perf_counter() - t0


def load_spheres(client, n: int):
    """The same scene as build_spheres, as one scene file (LoadScene): quicker for large
    N than n x 2 edits."""
    import json
    side = math.ceil(math.sqrt(n))
    scene = json.loads(EMPTY_SCENE.read_text())
    objects = scene["root"]["children"][0]["children"]
    next_id = scene["next_id"]
    for i in range(n):
        objects.append({"id": next_id, "kind": "rigid_transform", "name": f"Move {i}",
                        "params": {"translation": [i % side - side / 2, 0.4,
                                                   i // side - side / 2]},
                        "children": [{"id": next_id + 1, "kind": "sphere",
                                      "name": f"Ball {i}", "params": {"radius": 0.4}}]})
        next_id += 2
    scene["next_id"] = next_id
    t0 = time.perf_counter()
    client.loads(json.dumps(scene))
    half = side / 2 + 1
    return n, (-half, -1.0, -half), (half, 2.0, half), time.perf_counter() - t0


def wait_until_idle(pid: int, limit_s: float = 600.0) -> float:
    """Waits until the server process uses under 20% of a core over a second (a shader
    compile after the edits would otherwise share the CPUs with the queries). Returns the
    seconds waited."""
    def cpu_s() -> float:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < limit_s:
        before = cpu_s()
        time.sleep(1.0)
        if cpu_s() - before < 0.2:
            break
    return time.perf_counter() - t0


def rate(fn, pts, repeat):
    fn(pts[:1000])  # warm the channel
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn(pts)
        times.append(time.perf_counter() - t0)
    times.sort()
    return len(pts) / times[0], len(pts) / times[len(times) // 2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--server", default=str(REPO / "build" / "server" / "tools" / "dfm-server"))
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--scenes", default="demo,1000")
    args = ap.parse_args()
    rng = np.random.default_rng(17)
    for name in args.scenes.split(","):
        if name == "demo":
            proc, address = start_server(args.server)
        else:
            proc, address = start_server(args.server, "--scene", str(EMPTY_SCENE))
        try:
            with dfm.connect(address, timeout=600) as client:
                lo, hi, build_s, objects = (-4.0, -1.0, -4.0), (4.0, 3.0, 4.0), 0.0, name
                if name.startswith("file:"):
                    built, lo, hi, build_s = load_spheres(client, int(name[5:]))
                    objects = str(built)
                elif name != "demo":
                    built, lo, hi, build_s = build_spheres(client, int(name))
                    objects = str(built)
                if os.path.exists(f"/proc/{proc.pid}/stat"):
                    waited = wait_until_idle(proc.pid)
                    if waited > 2:
                        print(f"  (waited {waited:.0f} s for the server to go idle)", flush=True)
                pts = rng.uniform(lo, hi, size=(args.points, 3))  # float64
                for label, fn in (("distance", client.distance),
                                  ("distance_and_nodes", client.distance_and_nodes)):
                    best, median = rate(fn, pts, args.repeat)
                    print(f"scene {objects:>6}  {label:<19} {args.points} points: "
                          f"best {best / 1e6:6.2f} M/s  median {median / 1e6:6.2f} M/s"
                          + (f"  (scene built in {build_s:.1f} s)" if build_s else ""),
                          flush=True)
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:  # still compiling a large scene's shader
                proc.kill()
                proc.wait()


if __name__ == "__main__":
    main()
