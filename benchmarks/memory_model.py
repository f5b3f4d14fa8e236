"""The memory estimate against the measured peak: is ``--memory-limit``'s refusal honest with this backend?

Run ``python benchmarks/memory_model.py`` (``--quick`` leaves out the cases above 300k DOFs).  Each
case runs ``compute_spectrum`` (k = 50) in a fresh process, which prints the estimate of
:func:`shapedna.solve.memory.estimate_memory` for its shape and its own peak RSS (``VmHWM``: its
memory alone; ``ru_maxrss`` would keep the forking parent's).  The ratio estimate/peak should stay
near 1 (at most ~1.2 above, never far below: an estimate below the peak lets a job through that then
runs out of memory).
Written to ``results/memory-model.json`` and ``.md``, with the backend that ``auto`` chose.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from million import bumpy_torus, write_off  # noqa: E402

#: (label, shape spec or torus:N, resolution, degree)
CASES = [
    ("icosphere r6 P1", "icosphere", 6, 1),
    ("icosphere r7 P1", "icosphere", 7, 1),
    ("icosphere r6 P2", "icosphere", 6, 2),
    ("icosphere r5 P3", "icosphere", 5, 3),
    ("icosphere r5 P4", "icosphere", 5, 4),
    ("bumpy torus 400² P1", "torus:400", None, 1),
    ("bumpy torus 800² P1", "torus:800", None, 1),
    ("bumpy torus 1000² P1", "torus:1000", None, 1),
    ("bumpy torus 500² P2", "torus:500", None, 2),
    ("cube r30 P1", "cube", 30, 1),
    ("cube r45 P1", "cube", 45, 1),
    ("cube r15 P2", "cube", 15, 2),
    ("cube r10 P3", "cube", 10, 3),
    ("cube r8 P4", "cube", 8, 4),
]

CHILD = r"""
import json, sys
from shapedna import compute_spectrum, load_shape
from shapedna.solve.memory import estimate_memory
spec, resolution, degree = sys.argv[1], json.loads(sys.argv[2]), int(sys.argv[3])
shape = load_shape(spec) if resolution is None else load_shape(spec, resolution=resolution)
est = estimate_memory(shape.cell_geometry(), degree, 50)
s = compute_spectrum(shape, k=50, degree=degree, memory_limit="inf")
hwm = [line for line in open("/proc/self/status") if line.startswith("VmHWM:")][0]
print(json.dumps({"estimate": est.peak, "dofs": s.n_dofs, "backend": s.solver.backend,
                  "peak": float(hwm.split()[1]) * 1024}))
"""


def measure(spec: str, resolution: int | None, degree: int) -> dict:
    """Estimate, DOFs, backend and peak RSS (bytes) of one case in a fresh process."""
    t0 = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-c", CHILD, spec, json.dumps(resolution), str(degree)],
        check=True,
        capture_output=True,
        text=True,
    )
    row = json.loads(out.stdout.strip().splitlines()[-1])
    row.update(seconds=time.perf_counter() - t0)
    return row


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="leave out the cases above 300k DOFs")
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, spec, resolution, degree in CASES:
            if spec.startswith("torus:"):
                n = int(spec.split(":")[1])
                if args.quick and n * n * degree**2 > 300_000:
                    continue
                path = Path(tmp) / f"torus{n}.off"
                if not path.exists():
                    write_off(path, *bumpy_torus(n))
                spec = str(path)
            # one helper process per case: ru_maxrss of the children is a running maximum
            cmd = [sys.executable, __file__, "--one", spec, json.dumps(resolution), str(degree)]
            done = subprocess.run(cmd, check=True, capture_output=True, text=True)
            row = {"case": label, **json.loads(done.stdout.strip().splitlines()[-1])}
            row["ratio"] = row["estimate"] / row["peak"]
            rows.append(row)
            print(
                f"{label:24s} {row['dofs']:>9,d} DOFs  estimate {row['estimate'] / 1e9:6.2f} GB  "
                f"peak {row['peak'] / 1e9:6.2f} GB  ratio {row['ratio']:.2f}  "
                f"({row['backend']}, {row['seconds']:.0f} s)"
            )
    results = HERE / "results"
    (results / "memory-model.json").write_text(
        json.dumps({"date": time.strftime("%Y-%m-%d %H:%M"), "rows": rows}, indent=1)
    )
    lines = [
        "| case | DOFs | backend | estimate GB | peak RSS GB | estimate/peak |",
        "| --- | ---: | --- | ---: | ---: | ---: |",
    ]
    lines += [
        f"| {r['case']} | {r['dofs']:,} | {r['backend']} | {r['estimate'] / 1e9:.2f} | {r['peak'] / 1e9:.2f} "
        f"| {r['ratio']:.2f} |"
        for r in rows
    ]
    (results / "memory-model.md").write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--one":
        print(json.dumps(measure(sys.argv[2], json.loads(sys.argv[3]), int(sys.argv[4]))))
        sys.exit(0)
    sys.exit(main())
