"""``shapedna demo``: the whole pipeline on generated shapes, with a SQLite store.

A collection of exact surfaces (built-in shapes and random B-spline patches)
is fingerprinted into the store (what is already there is not recomputed),
then three suspects are identified against it — a moved, scaled, degree-raised
and re-meshed copy of a stored B-spline patch, a polyhedral mesh of the sphere
(another representation), and a shape that is not in the store — and the
collection is drawn as an MDS map.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from .argument_types import EIGENVALUE_COUNT, ELEMENT_DEGREE

__all__ = ["add_demo_parser", "cmd_demo"]

#: Built-in exact shapes of the demo collection.
DEMO_SHAPES = (
    "sphere",
    "ellipsoid:a=1,b=1,c=1.3",
    "ellipsoid:a=1,b=0.8,c=1.2",
    "torus:R=2,r=1",
    "torus:R=2,r=0.6",
    "cylinder:radius=1,height=2",
    "cylinder:radius=1,height=3",
    "hemisphere",
    "cap:radius=1,angle=1",
    "disk",
    "annulus:a=0.5,b=1",
    "square",
    "rectangle:a=1,b=2",
)
#: Seeds of the random B-spline patches in the collection.
DEMO_PATCH_SEEDS = (1, 2, 3, 4)


def add_demo_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``shapedna demo``."""
    dm = sub.add_parser(
        "demo",
        help="fingerprint generated shapes into a SQLite store, identify copies, draw the MDS map",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    dm.add_argument("--db", default="shapedna-demo.sqlite", help="store file (default shapedna-demo.sqlite)")
    dm.add_argument("--plot", default="shapedna-demo.png", help="MDS figure (.png/.svg; default shapedna-demo.png)")
    dm.add_argument(
        "-p", "--degree", type=ELEMENT_DEGREE, default=2, help="element degree (default 2; errors from p+1)"
    )
    dm.add_argument("-k", type=EIGENVALUE_COUNT, default=30, help="eigenvalues per shape (default 30)")
    dm.set_defaults(func=cmd_demo)


def _patch(seed: int):
    from ..geometry.parametric.nurbs import random_bspline_patch

    return dataclasses.replace(random_bspline_patch(seed), name=f"random-bspline-patch-{seed}")


def cmd_demo(args: argparse.Namespace) -> int:
    """Run the demo; returns 0 when every suspect gets the expected verdict."""
    from ..compute import compute_spectrum
    from ..fingerprint import classical_mds
    from ..geometry import load_shape
    from ..store import identify
    from .inputs import open_store

    t0 = time.perf_counter()
    options = {"k": args.k, "degree": args.degree, "estimate_errors": True}
    collection = {name: name for name in DEMO_SHAPES}
    collection |= {f"random-bspline-patch-{s}": _patch(s).to_surface() for s in DEMO_PATCH_SEEDS}
    with open_store(args.db, readonly=False) as db:
        print(
            f"# 1. fingerprint {len(collection)} shapes into {db.location} "
            f"(P{args.degree}, k = {args.k}, error estimates)"
        )
        for name, shape in collection.items():
            if db.has_source(name, args.degree, "neumann", args.k, with_errors=True):
                print(f"   {name:<32} already stored")
                continue
            t = time.perf_counter()
            spectrum = compute_spectrum(shape, **options)
            sid = db.add(spectrum, name=name, tags=("demo",))
            print(f"   {name:<32} #{sid:<3} {spectrum.n_dofs:>6} DOFs  {time.perf_counter() - t:5.2f} s")

        rotation = _rotation(0.3, 1.1, -0.4)
        copy = _patch(2).elevate_degree(0).insert_knot(0.37, 1).transformed(3.5 * rotation, np.array([5.0, -2.0, 1.0]))
        suspects = [
            (
                "random-bspline-patch-2 moved, ×3.5, degree raised, knot inserted, re-meshed",
                copy.to_surface(h=0.06),
                "random-bspline-patch-2",
            ),
            (
                f"icosphere (polyhedral mesh, P{args.degree}), rotated",
                load_shape("icosphere", resolution=4).transformed(rotation),
                "sphere",
            ),
            ("torus:R=2,r=0.8 (not in the store)", "torus:R=2,r=0.8", None),
        ]
        print("# 2. identify suspects")
        ok = True
        for label, shape, expected in suspects:
            spectrum = compute_spectrum(shape, k=args.k, degree=args.degree, estimate_errors=True)
            result = identify(spectrum, db)
            best = result.match or result.candidates[0]
            runner = result.runner_up
            verdict = f"copy of {result.match.name}" if result.match else result.verdict
            print(f"   {label}")
            print(
                f"      → {verdict}: nearest {best.name} at {best.distance:.3g} "
                f"({_bounds(best)}, τ {best.threshold:g}); "
                f"runner-up {runner.name} at {runner.distance:.3g} ({_bounds(runner)})"
            )
            ok &= (result.match.name if result.match else None) == expected
        print("# 3. MDS map of the collection")
        ids, d = db.pairwise_distances(problem=(2, False))
        rows = {r.id: r for r in db.all()}
        labels = [rows[i].name for i in ids]
        coords, explained = classical_mds(d)
    from ..plot import plot_mds

    groups = ["B-spline patch" if x.startswith("random-bspline") else x.split(":")[0] for x in labels]
    path, _ = plot_mds(coords, labels, args.plot, explained=explained, groups=groups)
    print(f"   wrote {path} ({100 * explained:.0f} % of the variance in 2-D)")
    print(f"# done in {time.perf_counter() - t0:.1f} s; {'all verdicts as expected' if ok else 'UNEXPECTED VERDICT'}")
    return 0 if ok else 1


def _bounds(c) -> str:
    """The bounds of a candidate's exact distance, as the verdict line gives them."""
    high = "∞" if c.distance_high is None else f"{c.distance_high:.2g}"
    return f"exact within {c.distance_low:.2g}–{high}"


def _rotation(a: float, b: float, c: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("xyz", [a, b, c]).as_matrix()
