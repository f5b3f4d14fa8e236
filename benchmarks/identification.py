"""Identification of copies on a real collection: the confusion table of ``identify`` at P1 and P2.

A store is built from ``--store N`` meshes of FOLDER (fixed, seeded splits; all
reported), every stored shape is disguised, and every disguised copy and every
mesh left out of the store (a non-member) is identified against it::

    python benchmarks/identification.py ../shared/data/meshes --store 6
    python benchmarks/identification.py CGAL/data/meshes --store 12 --splits 3    # see cgal_sweep.py for CGAL

Disguises (each also rotated, scaled by a random factor in [0.3, 3], moved and
renumbered — vertices and triangles in a random order):

``moved``
    the mesh itself (rigid motion, uniform scale, renumbering only);
``subdivided``
    midpoint subdivision (each triangle into four; the same polyhedron), when
    the subdivided mesh stays under the vertex cap;
``noisy``
    every vertex moved along its normal by N(0, σ²), σ = 10⁻³ × the mean edge length;
``decimated``
    half the triangles removed by quadric edge collapse (``fast_simplification``, extra ``bench``):
    another polyhedron, reported as its own class (a copy, no copy or undetermined may each be right).

``--same A=B;C=D`` names files that are one surface (renumbered or re-meshed copies in the
collection itself): a suspect matched to any file of its group is right, and a non-member whose
group has a stored file is a "stored alias" that should be found.  Where P1 and P2 both run, the P1
table has a second version "after --refine": each undetermined suspect decided again with the P2
spectra of itself and of its undecided candidates, as ``identify --refine`` does.  ``db query``'s
first hit is scored too (the original, or a file of its group, first).

Every undetermined suspect is then matched against its undecided stored shapes' meshes as
``identify`` does (:func:`shapedna.fingerprint.RatioBound.between`: a cell-for-cell map proves the
eigenvalue ratio; ``--no-map`` leaves it out), and the tables count the copies so proven.

The rule's constants (τ, κ, the minimum number of values) are the library's,
fixed before this runs.  Expected: 0 false copies (a non-member called a copy,
or a copy called a copy of the wrong shape), every disguised copy "copy of the
right shape", few non-members undetermined at P2.  The time printed is the whole run's.  Each spectrum is computed
once per degree (cached in ``--cache``) and reused across splits; files that
cannot be read, have several components, or exceed ``--max-vertices`` are listed
and left out.  ``--pairs`` decides given pairs of files directly (different
meshes of one shape, e.g. ``bear.off:bear_bis.off``).
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.util
import json
import logging
import pickle
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

MESH_SUFFIXES = (".off", ".ply", ".stl", ".obj")
DISGUISES = ("moved", "subdivided", "noisy", "decimated")
#: Copies that are the stored surface itself: "copy of the right shape" is the one right answer.
SAME_SURFACE = ("moved", "subdivided", "noisy")
CLASSES = (*DISGUISES, "non-member", "stored alias")
OUTCOMES = ("copy (right)", "copy (WRONG)", "no copy", "undetermined")


def _quiet() -> None:
    logging.disable(logging.CRITICAL)
    warnings.simplefilter("ignore")


def _rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def subdivide(points: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Midpoint subdivision: every triangle into four, the new vertices at the edge midpoints (same polyhedron)."""
    edges = np.sort(np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    unique, inverse = np.unique(edges, axis=0, return_inverse=True)
    mid = len(points) + inverse.reshape(3, -1).T  # midpoint of edges (01, 12, 20) of each face
    pts = np.vstack([points, points[unique].mean(axis=1)])
    a, b, c = faces.T
    ab, bc, ca = mid.T
    tri = np.vstack([np.c_[a, ab, ca], np.c_[ab, b, bc], np.c_[ca, bc, c], np.c_[ab, bc, ca]])
    return pts, tri


def vertex_normals(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals."""
    n = np.cross(points[faces[:, 1]] - points[faces[:, 0]], points[faces[:, 2]] - points[faces[:, 0]])
    out = np.zeros_like(points)
    for j in range(3):
        np.add.at(out, faces[:, j], n)
    return out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-300)


def disguise(points: np.ndarray, faces: np.ndarray, kind: str, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """One disguised copy (see the module docstring), reproducible from ``seed``."""
    rng = np.random.default_rng(seed)
    if kind == "subdivided":
        points, faces = subdivide(points, faces)
    elif kind == "decimated":
        import fast_simplification  # extra "bench"

        points, faces = fast_simplification.simplify(  # writable C-ordered copies (it refuses read-only arrays)
            np.array(points, dtype=np.float64, order="C"),
            np.array(faces, dtype=np.int64, order="C"),
            target_reduction=0.5,
        )
    elif kind == "noisy":
        e = np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
        sigma = 1e-3 * np.linalg.norm(points[e[:, 0]] - points[e[:, 1]], axis=1).mean()
        points = points + rng.normal(0.0, sigma, size=(len(points), 1)) * vertex_normals(points, faces)
    scale = float(np.exp(rng.uniform(np.log(0.3), np.log(3.0))))
    points = scale * points @ _rotation(rng).T + rng.normal(size=3) * 10.0
    perm = rng.permutation(len(points))
    inverse = np.empty_like(perm)
    inverse[perm] = np.arange(len(perm))
    return points[perm], inverse[faces][rng.permutation(len(faces))]


def load(path: str) -> tuple[np.ndarray, np.ndarray, str]:
    """The welded, checked triangle mesh of a file, or the reason it is left out (empty arrays)."""
    _quiet()
    from shapedna.geometry import load_shape

    try:
        shape = load_shape(path)
        mesh = shape.as_triangle_mesh()
        if shape.n_components != 1:
            return np.zeros((0, 3)), np.zeros((0, 3), int), f"{shape.n_components} components"
        if shape.dim != 2:
            return np.zeros((0, 3)), np.zeros((0, 3), int), "not a surface"
        shape.validate()
        return np.asarray(mesh.points), np.asarray(mesh.cells), ""
    except Exception as err:  # the point: every file is either used or listed with its reason
        return np.zeros((0, 3)), np.zeros((0, 3), int), f"{type(err).__name__}: {str(err)[:80]}"


def compute(task: tuple) -> tuple[str, object]:
    """``(key, Spectrum or error text)`` of one (file, disguise, degree) computation."""
    _quiet()
    from shapedna import compute_spectrum
    from shapedna.geometry import TriangleMesh

    key, path, kind, seed, degree, k, *levels = task
    points, faces, why = load(path)
    if why:
        return key, why
    try:
        if kind != "original":
            points, faces = disguise(points, faces, kind, seed)
        mesh = TriangleMesh(points, faces, source=f"{Path(path).name} {kind}")
        if levels and levels[0]:  # --refine's midpoint subdivision of suspect and stored shape alike
            mesh = mesh.subdivided(levels[0])
        return key, compute_spectrum(mesh, k=k, degree=degree, estimate_errors=True)
    except Exception as err:  # recorded and reported, never silent
        return key, f"{type(err).__name__}: {str(err)[:120]}"


def _cache_file(cache: Path, key: str) -> Path:
    """Where a computation's result is kept: keyed by the task and by how this shapedna reads and solves."""
    from shapedna import __version__
    from shapedna.geometry.read_options import READ_RECIPE_VERSION

    return cache / (hashlib.sha1(f"{key}|{READ_RECIPE_VERSION}|{__version__}".encode()).hexdigest() + ".pkl")


def _cached(tasks: list[tuple], cache: Path, jobs: int) -> dict[str, object]:
    cache.mkdir(parents=True, exist_ok=True)
    out, todo = {}, []
    for t in tasks:
        f = _cache_file(cache, t[0])
        if f.exists():
            out[t[0]] = pickle.loads(f.read_bytes())
        else:
            todo.append(t)
    with ProcessPoolExecutor(jobs) as pool:
        for done, (key, value) in enumerate(pool.map(compute, todo, chunksize=1), 1):
            out[key] = value
            f = _cache_file(cache, key)
            f.write_bytes(pickle.dumps(value))
            if done % 10 == 0:
                print(f"#   {done}/{len(todo)} spectra", file=sys.stderr, flush=True)
    return out


def _outcome(result, truth: set[str]) -> str:
    """The confusion-table column of one identification against the names that are the suspect's surface."""
    if result.verdict != "copy":
        return result.verdict
    return "copy (right)" if result.match.name in truth else "copy (WRONG)"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("folder")
    ap.add_argument("--store", type=int, required=True, help="meshes in the store per split")
    ap.add_argument("--splits", type=int, default=3, help="seeded splits (default 3)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-k", type=int, default=30, help="eigenvalues per spectrum (default 30)")
    ap.add_argument("--degrees", default="1,2", help="element degrees (default 1,2)")
    ap.add_argument("--max-vertices", type=int, default=30000, help="vertex cap of every computed mesh")
    ap.add_argument("--min-vertices", type=int, default=200, help="leave out meshes with fewer vertices")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--cache", default=".identification-cache", help="folder of computed spectra")
    ap.add_argument("--pairs", default="", help="comma-separated A:B file pairs decided directly")
    ap.add_argument(
        "--refine-last",
        action="store_true",
        help="decide the last degree's undetermined again as identify --refine does (a degree up, then subdivided)",
    )
    ap.add_argument("--same", default="", help="files that are one surface: A=B;C=D=E (see the docstring)")
    ap.add_argument("--json", help="write every outcome to this file")
    ap.add_argument(
        "--no-map",
        action="store_true",
        help="do not look for cell-for-cell mesh maps (as identify --no-map): the spectral bounds alone",
    )
    args = ap.parse_args(argv)
    _quiet()
    from shapedna.fingerprint import REFINE_DOF_LIMIT, RatioBound, decide, refinement_steps
    from shapedna.geometry import TriangleMesh
    from shapedna.store import Store, identify

    t0 = time.perf_counter()
    files = sorted(str(p) for p in Path(args.folder).iterdir() if p.suffix.lower() in MESH_SUFFIXES)
    with ProcessPoolExecutor(args.jobs) as pool:
        loaded = list(pool.map(load, files))
    usable, left_out = [], []
    for f, (pts, _, why) in zip(files, loaded, strict=True):
        n = len(pts)
        if why or n < args.min_vertices or n > args.max_vertices:
            left_out.append((Path(f).name, why or f"{n} vertices"))
        else:
            usable.append((f, n))
    print(f"# {args.folder}: {len(files)} mesh files, {len(usable)} used, {len(left_out)} left out")
    for name, why in left_out:
        print(f"#   left out {name}: {why}")
    degrees = [int(x) for x in args.degrees.split(",")]
    tasks = []
    for f, n in usable:
        for degree in degrees:
            tasks.append((f"{f}|original|{degree}|{args.k}", f, "original", 0, degree, args.k))
            for kind in DISGUISES:
                if kind == "subdivided" and 4 * n > args.max_vertices:
                    continue
                if kind == "decimated" and importlib.util.find_spec("fast_simplification") is None:
                    continue
                seed = int(hashlib.sha1(f"{Path(f).name}{kind}".encode()).hexdigest()[:8], 16)
                tasks.append((f"{f}|{kind}|{degree}|{args.k}", f, kind, seed, degree, args.k))
    spectra = _cached(tasks, Path(args.cache), args.jobs)
    t_compute = time.perf_counter() - t0
    failed = sorted({k: v for k, v in spectra.items() if isinstance(v, str)}.items())
    for key, why in failed:
        print(f"#   failed {key}: {why}")
    groups = {}
    for group in filter(None, args.same.split(";")):
        names = [x.strip() for x in group.split("=")]
        for x in names:
            groups[x] = set(names)
    records, lines = [], []  # lines: the suspects that were not proven right, printed at the end
    tables, refined_tables, ranked, by_map = {}, {}, {}, {}
    meshes: dict[tuple[str, str], object] = {}
    maps: dict[tuple[str, str, str], object] = {}

    def seed_of(f: str, kind: str) -> int:
        return int(hashlib.sha1(f"{Path(f).name}{kind}".encode()).hexdigest()[:8], 16)

    def mesh_of(f: str, kind: str):
        """The suspect's (or stored shape's) mesh, as ``identify`` reads it for a mesh map."""
        if (f, kind) not in meshes:
            points, faces, why = load(f)
            if not why and kind != "original":
                points, faces = disguise(points, faces, kind, seed_of(f, kind))
            meshes[f, kind] = None if why else TriangleMesh(points, faces, source=f"{Path(f).name} {kind}")
        return meshes[f, kind]

    def ratios_of(f: str, kind: str, result) -> dict:
        """``identify``'s mesh maps: the suspect's mesh against each undecided stored shape's (at most 10)."""
        if args.no_map or result.verdict != "undetermined":
            return {}
        out = {}
        for c in result.undecided[:10]:
            key = (f, kind, c.name)
            if key not in maps:
                a, b = mesh_of(f, kind), mesh_of(str(Path(args.folder) / c.name), "original")
                maps[key] = None if a is None or b is None else RatioBound.between(a, b)
            if maps[key] is not None:
                out[c.id] = maps[key]
        return out

    def key(f: str, kind: str, degree: int, levels: int = 0) -> str:
        return f"{f}|{kind}|{degree}|{args.k}" + (f"|L{levels}" if levels else "")

    def spectrum_of(f: str, kind: str, degree: int, levels: int = 0):
        s = spectra.get(key(f, kind, degree, levels))
        return None if s is None or isinstance(s, str) else s

    def score(degree: int, steps: list[tuple[int, int]]) -> list[tuple[str, str, list[str], int]]:
        """The tables of one degree, undetermined ones decided again by ``steps`` (``identify --refine``'s).

        Returns the still undetermined: (file, kind, undecided stored names, steps taken).
        """
        pending = []
        table = {c: dict.fromkeys(OUTCOMES, 0) for c in CLASSES}
        refined = {c: dict.fromkeys(OUTCOMES, 0) for c in CLASSES}
        first_right, mapped = [0, 0], [0]
        for split in range(args.splits):
            rng = np.random.default_rng(args.seed + split)
            ok = [f for f, _ in usable if spectrum_of(f, "original", degree) is not None]
            order = [ok[i] for i in rng.permutation(len(ok))]
            members, others = order[: args.store], order[args.store :]
            stored_names = {Path(f).name for f in members}
            with Store(":memory:") as db:
                by_name = {}
                for f in members:
                    by_name[Path(f).name] = db.add(spectrum_of(f, "original", degree), name=Path(f).name)
                suspects = [(f, kind) for f in members for kind in DISGUISES]
                suspects += [(f, "original") for f in others]
                for f, kind in suspects:
                    s = spectrum_of(f, kind, degree)
                    if s is None:
                        continue
                    name = Path(f).name
                    truth = groups.get(name, {name})
                    cls = kind
                    if kind == "original":
                        cls = "stored alias" if truth & stored_names else "non-member"
                    result = identify(s, db)
                    ratios = ratios_of(f, kind, result)
                    if ratios:
                        result = identify(s, db, ratios=ratios)
                        mapped[0] += result.match is not None and result.match.mesh_map is not None
                    outcome = _outcome(result, truth)
                    table[cls][outcome] += 1
                    if cls in SAME_SURFACE:
                        hits = db.query(s, top=1)
                        first_right[0] += bool(hits) and hits[0][1].name in truth
                        first_right[1] += 1
                        if not (hits and hits[0][1].name in truth):
                            first = hits[0][1].name if hits else "nothing"
                            lines.append(f"#   P{degree} split {split}: db query of {name} ({cls}) → {first} first")
                    after, result_after, taken = outcome, result, 0
                    for d, lev in steps:  # as identify --refine: each step while still undetermined
                        if after != "undetermined":
                            break
                        finer = spectrum_of(f, kind, d, lev)
                        if finer is None:
                            break
                        swap = {
                            c.id: spectrum_of(str(Path(args.folder) / c.name), "original", d, lev)
                            for c in result_after.undecided
                        }
                        swap = {i: x for i, x in swap.items() if x is not None}
                        result_after = identify(finer, db, replacements=swap, ratios=ratios)
                        after, taken = _outcome(result_after, truth), taken + 1
                    if after == "undetermined":
                        pending.append((f, kind, [c.name for c in result_after.undecided], taken))
                    refined[cls][after] += 1
                    c = result.match or (result.candidates[0] if result.candidates else None)
                    records.append(
                        {
                            "degree": degree,
                            "split": split,
                            "suspect": name,
                            "class": cls,
                            "outcome": outcome,
                            "after_refine": after,
                            "nearest": c.name if c else None,
                            "distance": c.distance if c else None,
                            "bounds": [c.distance_low, c.distance_high] if c else None,
                            "resolution": result.resolution,
                        }
                    )
                    if "WRONG" in outcome + after or (cls in SAME_SURFACE and outcome != "copy (right)"):
                        bounds = f" [{c.distance_low:.3g}, {c.distance_high}]" if c else ""
                        lines.append(
                            f"#   P{degree} split {split}: {name} ({cls}) → {outcome}"
                            + (f" {c.name} at {c.distance:.3g}{bounds}" if c else "")
                            + (f"; after --refine: {after}" if after != outcome else "")
                        )
        tables[degree], refined_tables[degree], ranked[degree], by_map[degree] = table, refined, first_right, mapped[0]
        return pending

    for i, degree in enumerate(degrees):
        pending = score(degree, [(degrees[i + 1], 0)] if i + 1 < len(degrees) else [])
    if args.refine_last and pending:  # the last degree's undetermined, decided again as identify --refine does
        last = degrees[-1]
        steps = refinement_steps(last, 0, subdividable=True)  # the DOF limit is checked per mesh below
        vertices = dict(usable)  # P_d on V vertices: about d² V DOFs
        for i, (d, lev) in enumerate(steps):
            need = {(f, kind) for f, kind, _, taken in pending if taken == i} | {
                (str(Path(args.folder) / n), "original") for _, _, names, taken in pending if taken == i for n in names
            }
            if not need:
                break
            more = []
            for f, kind in sorted(need):
                if vertices[f] * (4 if kind == "subdivided" else 1) * 4**lev * d**2 > REFINE_DOF_LIMIT:
                    continue
                seed = int(hashlib.sha1(f"{Path(f).name}{kind}".encode()).hexdigest()[:8], 16)
                more.append((key(f, kind, d, lev), f, kind, seed, d, args.k, lev))
            print(f"#   --refine-last step {i + 1}: {len(more)} spectra at P{d}, subdivided ×{lev}", file=sys.stderr)
            spectra.update(_cached(more, Path(args.cache), args.jobs))
            records[:] = [r for r in records if r.get("degree") != last]
            lines[:] = [x for x in lines if not x.startswith(f"#   P{last} ")]
            pending = score(last, steps[: i + 1])
    elapsed = time.perf_counter() - t0
    print("\n".join(lines))
    print(
        f"\n# {len(usable)} meshes, store of {args.store}, {args.splits} splits (seeds {args.seed}–"
        f"{args.seed + args.splits - 1}), k = {args.k}, vertex cap {args.max_vertices}; "
        f"{elapsed:.0f} s ({t_compute:.0f} s computing, {args.jobs} processes)"
    )
    for degree, table in tables.items():
        versions = [("", table)]
        if degree + 1 in tables:
            versions.append((f" after --refine (undetermined decided again at P{degree + 1})", refined_tables[degree]))
        elif args.refine_last and degree == degrees[-1]:
            steps = refinement_steps(degree, 0, subdividable=True)
            how = ", then ".join(f"P{d}" + (f" on meshes subdivided ×{lev}" if lev else "") for d, lev in steps)
            versions.append((f" after --refine (undetermined decided again {how})", refined_tables[degree]))
        for title, t in versions:
            print(f"\n## P{degree}{title}\n")
            print("| class | " + " | ".join(OUTCOMES) + " |")
            print("|---|" + "---|" * len(OUTCOMES))
            for c in CLASSES:
                if sum(t[c].values()):
                    print(f"| {c} | " + " | ".join(str(t[c][o]) for o in OUTCOMES) + " |")
        right, total = ranked[degree]
        print(f"\n`db query` at P{degree}: the original first for {right} of {total} same-surface copies")
        print(f"copies proven by a mesh map at P{degree} (before --refine): {by_map[degree]}")
    if args.pairs:
        print("\n## Pairs of files (decided directly)\n")
        print("| pair | degree | verdict | distance | bounds | n |")
        print("|---|---|---|---|---|---|")
        for pair in args.pairs.split(","):
            a, b = (str(Path(args.folder) / x) for x in pair.split(":"))
            for degree in degrees:
                got = _cached(
                    [(f"{x}|original|{degree}|{args.k}", x, "original", 0, degree, args.k) for x in (a, b)],
                    Path(args.cache),
                    args.jobs,
                )
                sa, sb = (got[f"{x}|original|{degree}|{args.k}"] for x in (a, b))
                if isinstance(sa, str) or isinstance(sb, str):
                    print(f"| {pair} | P{degree} | not computed: {sa if isinstance(sa, str) else sb} | | | |")
                    continue
                if sa.problem != sb.problem:
                    print(f"| {pair} | P{degree} | different problems {sa.problem} {sb.problem} | | | |")
                    continue
                d = decide(sa, sb)
                if d.verdict == "undetermined" and not args.no_map:
                    ma, mb = mesh_of(a, "original"), mesh_of(b, "original")
                    ratio = None if ma is None or mb is None else RatioBound.between(ma, mb)
                    d = decide(sa, sb, ratio=ratio) if ratio is not None else d
                how = " (mesh map)" if d.mesh_map else ""
                print(
                    f"| {pair} | P{degree} | {d.verdict}{how} | {d.distance:.3g} | {d.low:.3g}–{d.high:.3g} | {d.n} |"
                )
                records.append({"pair": pair, "degree": degree, **d.to_dict()})
    if args.json:
        Path(args.json).write_text(json.dumps({"tables": tables, "records": records}, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
