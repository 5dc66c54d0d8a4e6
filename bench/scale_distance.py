"""Distance-query throughput through the real ``dfm`` Python client, for scale_bench.

    PYTHONPATH=python_client /usr/bin/python3 bench/scale_distance.py HOST:PORT \
        --points 1000000 --reps 3 --box XMIN YMIN ZMIN XMAX YMAX ZMAX

Draws the points uniformly in the box (a fixed seed), calls ``client.distance`` on all of
them ``reps`` times and prints ``seconds: t1 t2 ...`` (wall time of each call, from the
numpy array in to the distances out); scale_bench reads that line.
"""

import argparse
import sys
import time

import numpy as np

import dfm


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("address")
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--timeout", type=float, default=900.0, help="per call, seconds")
    parser.add_argument("--box", type=float, nargs=6, required=True,
                        metavar=("XMIN", "YMIN", "ZMIN", "XMAX", "YMAX", "ZMAX"))
    args = parser.parse_args()

    lo = np.array(args.box[:3], dtype=np.float64)
    hi = np.array(args.box[3:], dtype=np.float64)
    rng = np.random.default_rng(17)
    points = (lo + (hi - lo) * rng.random((args.points, 3))).astype(np.float32)

    seconds = []
    with dfm.connect(args.address, timeout=args.timeout) as client:
        for _ in range(args.reps):
            t0 = time.perf_counter()
            d = client.distance(points)
            seconds.append(time.perf_counter() - t0)
            if d.shape != (args.points,) or not np.isfinite(d).all():
                print(f"scale_distance: {d.shape} distances, finite: {np.isfinite(d).all()}",
                      file=sys.stderr)
                return 1
    print("seconds: " + " ".join(f"{s:.6f}" for s in seconds))
    return 0


if __name__ == "__main__":
    sys.exit(main())
