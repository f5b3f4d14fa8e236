"""Every mesh file of CGAL's sample data through ``compute_spectrum(path, k=10)``: a spectrum or one clear error.

CGAL's demo data (Debian package ``libcgal-demo``, its ``data.tar.gz``; about 140 mesh files
under ``data/meshes``: OFF, PLY, STL, with duplicate vertices, quads, polygons, holes,
non-manifold edges, degenerate triangles, tetrahedra, a PLY with an ``edge`` element, …)
is a good sample of what real users feed a mesh reader.  Run, from the project root::

    python benchmarks/cgal_sweep.py                  # fetches the package into a temporary folder
    python benchmarks/cgal_sweep.py --data DIR       # an unpacked data/meshes folder (or one of its parents)
    python benchmarks/cgal_sweep.py --no-weld        # the files as written, coincident vertices kept apart

Fetching needs ``apt-get download`` and ``dpkg-deb`` (Debian/Ubuntu).  Each file runs in a
child process with a time limit, so a crash, an exit or a hang is reported, not suffered.
The table counts the outcomes, lists every distinct error message (file names and numbers
elided) and, with ``--verbose``, every file.
"""

from __future__ import annotations

import argparse
import collections
import re
import subprocess
import sys
import tarfile
import tempfile
from concurrent.futures import ProcessPoolExecutor, TimeoutError
from pathlib import Path

MESH_SUFFIXES = (".off", ".ply", ".stl", ".obj", ".vtk", ".vtu", ".msh", ".mesh")


def fetch(into: Path) -> Path:
    """Download ``libcgal-demo`` with apt, unpack its ``data.tar.gz`` into ``into``, return ``data/meshes``."""
    subprocess.run(["apt-get", "download", "libcgal-demo"], cwd=into, check=True, capture_output=True)
    deb = next(into.glob("libcgal-demo_*.deb"))
    subprocess.run(["dpkg-deb", "-x", str(deb), str(into / "deb")], check=True)
    archive = next((into / "deb").rglob("data.tar.gz"))
    with tarfile.open(archive) as tar:
        members = [m for m in tar.getmembers() if "/meshes/" in m.name and m.isfile()]
        try:
            tar.extractall(into, members=members, filter="data")
        except TypeError:  # Python without extraction filters (before 3.10.12/3.11.4)
            tar.extractall(into, members=members)
    return next(p for p in into.rglob("meshes") if p.is_dir())


def run_one(path: str, weld: bool) -> tuple[str, str, str]:
    """``(outcome, detail, message)`` of one file: ``ok`` with λ1 and notes, or the error's type and text."""
    import logging
    import warnings

    logging.disable(logging.CRITICAL)
    warnings.simplefilter("ignore")
    from shapedna import compute_spectrum

    try:
        s = compute_spectrum(path, k=10, degree=1, weld=weld)
    except Exception as err:  # the point of the sweep: every error is recorded and classified
        return type(err).__name__, "", str(err)
    except BaseException as err:  # SystemExit from a third party is a bug to report, not to obey
        return "CRASH " + type(err).__name__, "", str(err)
    nz = s.n_zero_modes
    lam = s.eigenvalues[nz] if nz < len(s.eigenvalues) else float("nan")
    return "ok", f"components={s.n_components} λ_first_nonzero={lam:.6g}", "; ".join(s.notes)


def kind(message: str) -> str:
    """An error message with paths, numbers and quoted values elided (one line per kind of error)."""
    text = re.sub(r"\S*/\S+", "FILE", message)
    text = re.sub(r"'[^']*'", "'…'", text)
    text = re.sub(r"\[[^\]]*\]", "[…]", text)
    text = re.sub(r"(?<![A-Za-z])-?\d+(\.\d+)?(e[-+]?\d+)?", "N", text)
    return text[:300]


def main(argv: list[str] | None = None) -> int:
    """Run the sweep and print the table; exit 1 if a file crashed or hung."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, help="folder holding CGAL's data/meshes (default: fetch the package)")
    ap.add_argument("--no-weld", action="store_true", help="keep coincident vertices apart")
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds per file (default 120)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--verbose", action="store_true", help="one line per file")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        root = args.data if args.data else fetch(Path(tmp))
        files = sorted(p for p in root.rglob("*") if p.is_file() and p.suffix.lower() in MESH_SUFFIXES)
        results = sweep(files, weld=not args.no_weld, timeout=args.timeout, jobs=args.jobs)
    report(results, verbose=args.verbose)
    return 1 if any(o.startswith(("CRASH", "TIMEOUT")) for _, o, _, _ in results) else 0


def sweep(files: list[Path], *, weld: bool, timeout: float, jobs: int) -> list[tuple[str, str, str, str]]:
    """``(name, outcome, detail, message)`` of every file, each in a worker process."""
    results = []
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = [(f, pool.submit(run_one, str(f), weld)) for f in files]
        for f, fut in futures:
            try:
                outcome, detail, message = fut.result(timeout=timeout)
            except TimeoutError:
                outcome, detail, message = "TIMEOUT", "", f"no answer within {timeout:g} s"
            except Exception as err:  # the worker died (a segfault, memory)
                outcome, detail, message = "CRASH worker", "", f"{type(err).__name__}: {err}"
            results.append((f.name, outcome, detail, message))
    return results


def report(results: list[tuple[str, str, str, str]], *, verbose: bool) -> None:
    """Counts by outcome, then every kind of error message with how many files gave it and one example."""
    counts = collections.Counter(o for _, o, _, _ in results)
    print(f"{len(results)} files")
    for outcome, n in counts.most_common():
        print(f"  {outcome:28s} {n:4d}")
    kinds: dict[tuple[str, str], list[str]] = collections.defaultdict(list)
    for name, outcome, _, message in results:
        if outcome != "ok":
            kinds[(outcome, kind(message))].append(name)
    print("\nerror kinds:")
    for (outcome, text), names in sorted(kinds.items(), key=lambda kv: -len(kv[1])):
        print(f"  [{len(names)}] {outcome}: {text}\n      e.g. {', '.join(names[:4])}")
    if verbose:
        print("\nfiles:")
        for name, outcome, detail, message in results:
            print(f"  {name:36s} {outcome:22s} {detail} {message[:200]}")


if __name__ == "__main__":
    sys.exit(main())
