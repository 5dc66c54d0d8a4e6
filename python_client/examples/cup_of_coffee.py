#!/usr/bin/env python3
"""The cup of coffee of thesis §5.8 (Fig. 5.15), modeled by script.

    cup    = a cylinder minus a smaller cylinder, both morphed toward a cone (eq. 3.18)
             for the sloped sides, the bulge the morph gives the base cut off by a
             half-space
    handle = a torus stood upright at the side of the cup, hyperized (its ring squared,
             §5.8) and cut where it would reach into the cup
    foam   = a thin light brown cylinder inside, just below the rim
    saucer = a flattened cylinder under the cup

The scene graph follows Fig. 5.15(f): a union of the cup (a difference of morphs), the
hyperized handle (a difference under a hyperize) and the foam. It replaces the server's
current scene (one undo step: ``client.undo()`` brings the old one back), renders it
with ``client.render`` and writes a PNG.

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
INNER_RADIUS = 0.87    # before the morph; the wall comes out about 0.1 thick
FLOOR = 0.39           # the inner cylinder's lift; the morph lowers its centre to a bowl
MORPH = (0.75, 0.25)   # weights of cylinder and cone (alpha = 0.75 in eq. 3.18)
SAUCER_HEIGHT = 0.1
HANDLE_HEIGHT = 0.1    # of the handle's centre above the cup's centre
PORCELAIN = (0.93, 0.92, 0.89)
FOAM = (0.80, 0.62, 0.42)    # light brown crema
TABLE = (0.45, 0.30, 0.20)


def sloped(scene, radius: float, lift: float, name: str) -> dfm.Node:
    """A cylinder of the cup's height, raised by ``lift``, morphed toward the cone that
    slopes the cup: apex 1.8 below the cup's bottom, its cap 0.7 above the rim (high
    enough that the cap never kinks the cup's side). The same cone for the outside and
    the inside keeps the wall even, since the morph moves both surfaces alike."""
    cylinder = scene.cylinder(radius=radius, height=CUP_HEIGHT, color=PORCELAIN,
                              name=name + " Cylinder").translate(0, lift, 0)
    cone = scene.cone(radius=1.6875, height=4.5, color=PORCELAIN,
                      name=name + " Cone").translate(0, -CUP_HEIGHT / 2 - 1.8, 0)
    return scene.morph(cylinder, cone, weights=(MORPH[0], MORPH[1], 0.0), name=name)


def build(scene) -> dfm.Node:
    """Builds the cup on a table (the half-space y <= 0); returns the cup's top node."""
    # Cup and handle are modeled around the cup's centre, then moved up as one.
    # (a) The cup: the sloped outside minus the sloped inside, lifted so that the cup is
    # open at the top and its floor is a shallow bowl; the half-space below the bottom
    # cuts away the bulge that the cone's inside gives the morphed base.
    outside = sloped(scene, CUP_RADIUS, 0.0, "Cup Outside")
    inside = sloped(scene, INNER_RADIUS, FLOOR, "Cup Inside")
    below = scene.half_space(axis=1, offset=-CUP_HEIGHT / 2, color=PORCELAIN, name="Below Cup")
    cup = scene.difference(outside, inside, below, name="Cup Body")

    # (b) The handle: a torus (lying in the x-z plane) turned upright about x and placed
    # with its centre on the cup's wall; the half inside the cup is cut away by a
    # cylinder about the cup's axis (the thesis subtracts a box: the cylinder follows the
    # round wall). Hyperize then squares the ring in its own plane (about z, through the
    # ring's centre), so it becomes a rounded-square loop. The cut passes close to that
    # centre, along the hyperize's axes, where the squaring moves nothing.
    ring = scene.torus(outer_radius=0.5, inner_radius=0.1, color=PORCELAIN,
                       name="Handle Ring")
    placed_ring = ring.rotate("x", 90)
    ring.translate(CUP_RADIUS, HANDLE_HEIGHT, 0)   # the same transform: rotate, then move
    cutter = scene.cylinder(radius=0.97, height=CUP_HEIGHT * 2, name="Handle Cutter")
    handle = scene.difference(placed_ring, cutter, name="Handle")
    squared = scene.hyperize(handle, exponent=4.0, axis=2,
                             center=(CUP_RADIUS, HANDLE_HEIGHT, 0), name="Handle Shape")

    # A small fillet where the handle meets the cup.
    body = scene.smooth_union(cup, squared, radius=0.05, name="Cup")
    placed_body = body.translate(0, SAUCER_HEIGHT + CUP_HEIGHT / 2, 0)

    # (c) The foam: a thin light brown disc filling the inside a little below the rim
    # (the morphed inside is 0.98 wide there).
    foam = scene.cylinder(radius=0.985, height=0.05, color=FOAM,
                          name="Foam").translate(0, SAUCER_HEIGHT + CUP_HEIGHT - 0.22, 0)

    # The saucer: a flattened cylinder with a rounded edge; the table under it all.
    disc = scene.cylinder(radius=1.75, height=SAUCER_HEIGHT - 0.04, color=PORCELAIN,
                          name="Saucer Disc")
    saucer = scene.dilate(disc, radius=0.02, name="Saucer").translate(0, SAUCER_HEIGHT / 2, 0)
    scene.half_space(axis=1, offset=0, color=TABLE, name="Table")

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
