#!/usr/bin/env python3
"""The cup of coffee of thesis §5.8 (Fig. 5.15), modeled by script from existing nodes.

    cup    = cylinder minus a slightly smaller cylinder moved upward (a difference)
    handle = a torus stood upright at the side of the cup, minus the part inside the cup
    foam   = a thin light brown cylinder inside, just below the rim
    saucer = a flattened cylinder under the cup

It replaces the server's current scene (one undo step: ``client.undo()`` brings the old
one back), renders it with ``client.render`` and writes a PNG.

    PYTHONPATH=python_client /usr/bin/python3 python_client/examples/cup_of_coffee.py \
        [cup_of_coffee.png] [--address 127.0.0.1:50051] [--width 800 --height 600]
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import dfm  # noqa: E402

CUP_RADIUS = 1.0
CUP_HEIGHT = 2.0
WALL = 0.12            # wall thickness
BOTTOM = 0.16          # bottom thickness
SAUCER_HEIGHT = 0.1
PORCELAIN = (0.93, 0.92, 0.89)
FOAM = (0.80, 0.62, 0.42)    # light brown crema
TABLE = (0.45, 0.30, 0.20)


def build(scene) -> dfm.Node:
    """Builds the cup on a table (the plane y = 0); returns the cup's top node."""
    # Cup and handle are modeled around the cup's centre, then moved up as one.
    # The cup: an outer cylinder minus an inner one moved up by the bottom's thickness,
    # so that it sticks out above the rim and the cup is open. The smooth difference
    # rounds the rim.
    outer = scene.cylinder(radius=CUP_RADIUS, height=CUP_HEIGHT, color=PORCELAIN,
                           name="Cup Outside")
    inner = scene.cylinder(radius=CUP_RADIUS - WALL, height=CUP_HEIGHT, color=PORCELAIN,
                           name="Cup Inside").translate(0, BOTTOM, 0)
    cup = scene.smooth_difference(outer, inner, radius=0.03, name="Cup Body")

    # The handle: a torus (lying in the x-z plane) turned upright about x and placed at
    # the side; the half inside the cup is cut away by a cylinder as wide as the cup.
    ring = scene.torus(outer_radius=0.5, inner_radius=0.1, color=PORCELAIN,
                       name="Handle Ring")
    placed_ring = ring.rotate("x", 90)
    ring.translate(CUP_RADIUS, 0.1, 0)       # the same transform: rotate, then move
    cutter = scene.cylinder(radius=CUP_RADIUS - WALL / 2, height=CUP_HEIGHT * 2,
                            name="Handle Cutter")
    handle = scene.difference(placed_ring, cutter, name="Handle")

    # A small fillet where the handle meets the cup.
    body = scene.smooth_union(cup, handle, radius=0.06, name="Cup")
    placed_body = body.translate(0, SAUCER_HEIGHT + CUP_HEIGHT / 2, 0)

    # The foam: a thin light brown disc filling the inside, a little below the rim.
    foam = scene.cylinder(radius=CUP_RADIUS - WALL + 0.01, height=0.05, color=FOAM,
                          name="Foam").translate(0, SAUCER_HEIGHT + CUP_HEIGHT - 0.22, 0)

    # The saucer: a flattened cylinder with a rounded edge; the table under it all.
    disc = scene.cylinder(radius=1.75, height=SAUCER_HEIGHT - 0.04, color=PORCELAIN,
                          name="Saucer Disc")
    saucer = scene.dilate(disc, radius=0.02, name="Saucer").translate(0, SAUCER_HEIGHT / 2, 0)
    scene.plane(normal=(0, 1, 0), offset=0, color=TABLE, name="Table")

    return scene.union(placed_body, foam, saucer, name="Cup of Coffee")


def light(scene) -> None:
    scene.light(name="Key Light", position=(4, 8, 6), intensity=0.95, shadow=2,
                penumbra=12)
    scene.light(name="Fill Light", position=(-6, 4, 3), intensity=0.3,
                color=(0.8, 0.85, 1.0), shadow=0)
    scene.lighting.set(background=(0.82, 0.80, 0.76), ambient=(0.16, 0.15, 0.14))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("output", nargs="?", default="cup_of_coffee.png",
                        help="PNG to write (default cup_of_coffee.png)")
    parser.add_argument("--address", default=dfm.DEFAULT_ADDRESS,
                        help=f"dfm-server address (default {dfm.DEFAULT_ADDRESS})")
    parser.add_argument("--token", default=None, help="the server's token, if it has one")
    parser.add_argument("--width", type=int, default=800)
    parser.add_argument("--height", type=int, default=600)
    args = parser.parse_args(argv)

    with dfm.connect(args.address, token=args.token, timeout=60) as client:
        with client.group("Cup of coffee"):
            client.scene.clear(lights=True)
            build(client.scene)
            light(client.scene)
        camera = dfm.Camera(eye=(3.0, 4.4, 5.0), target=(0.25, 0.9, 0), fov_y=36)
        frame = client.render_frame(args.width, args.height, camera, encoding="png")
        frame.save(args.output)
    print(args.output)
    return 0


if __name__ == "__main__":
    sys.exit(main())
