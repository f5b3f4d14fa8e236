"""Memory before work: the estimate's counts, the limit the process may use, the refusal."""

import math

import pytest

from shapedna import ShapeDNAError, compute_spectrum, load_shape
from shapedna.cli.main import main
from shapedna.errors import InsufficientMemoryError
from shapedna.fem.discretize import discretize
from shapedna.solve import memory
from shapedna.solve.memory import check_memory, estimate_memory, memory_available, parse_memory_limit

GIB = 1024**3


@pytest.mark.parametrize(
    ("text", "expected"),
    [("8G", 8 * GIB), ("512M", 512 * 1024**2), ("1.5g", 1.5 * GIB), ("2GiB", 2 * GIB), ("100kB", 102400.0)],
)
def test_sizes_parse_in_powers_of_1024(text, expected):
    assert parse_memory_limit(text) == expected


def test_numbers_none_and_inf():
    assert parse_memory_limit(2e9) == 2e9
    assert parse_memory_limit("2e9") == 2e9
    assert parse_memory_limit(None) is None
    assert parse_memory_limit("inf") == math.inf
    with pytest.raises(ValueError, match="positive"):
        parse_memory_limit(0)
    with pytest.raises(TypeError):
        parse_memory_limit(True)


@pytest.mark.parametrize(
    ("spec", "resolution", "degree", "rtol"),
    [
        ("icosphere", 3, 1, 0.005),
        ("icosphere", 3, 4, 0.005),
        ("square", 20, 2, 0.05),
        ("cube", 3, 1, 0.01),
        ("ball", 2, 2, 0.01),
    ],
)
def test_dof_and_nonzero_counts_match_the_assembled_matrices(spec, resolution, degree, rtol):
    shape = load_shape(spec, resolution=resolution)
    geometry = shape.cell_geometry()
    n, nnz = memory.dof_counts(geometry.n_vertices, len(geometry.cells), shape.dim, degree)
    a, _, _ = discretize(shape, degree)
    assert n == pytest.approx(a.shape[0], rel=rtol)
    assert nnz == pytest.approx(a.nnz, rel=rtol)  # the square's boundary edges are not counted


def test_the_largest_phase_is_reported():
    small = estimate_memory(load_shape("icosphere", resolution=3).cell_geometry(), 1, 10)
    assert "dense matrices" not in small.parts  # 642 DOFs: the sparse path
    big = estimate_memory(load_shape("icosphere", resolution=5).cell_geometry(), 8, 50)
    assert big.assembly > 2.5e9  # 20k cells × 45² entries × ~64 bytes
    assert big.peak == max(big.assembly, big.solve)
    assert big.n_dofs == pytest.approx(64 * 10242, rel=1e-3)


def test_a_computation_that_cannot_fit_is_refused_before_assembly(monkeypatch):
    def no_assembly(*args, **kwargs):
        raise AssertionError("assembled anyway")

    monkeypatch.setattr("shapedna.compute.discretize", no_assembly)
    with pytest.raises(InsufficientMemoryError) as info:
        compute_spectrum("icosphere", resolution=4, degree=4, k=20, memory_limit="100M")
    err = info.value
    assert isinstance(err, MemoryError) and isinstance(err, ShapeDNAError)
    assert err.limit == 100 * 1024**2 and err.estimate > err.limit
    message = str(err)
    for words in ("100.0 MB", "degrees of freedom", "lower degree than 4", "fewer eigenvalues", "raise the limit"):
        assert words in message


def test_the_cgroup_limit_bounds_what_may_be_used(tmp_path, monkeypatch):
    (tmp_path / "memory.max").write_text("4000000000\n")
    (tmp_path / "memory.current").write_text("1500000000\n")
    (tmp_path / "memory.stat").write_text("anon 1000000000\ninactive_file 500000000\n")
    monkeypatch.setattr(memory, "_cgroup_dirs", lambda: [tmp_path])
    monkeypatch.setattr(memory, "_read_meminfo_available", lambda: 64e9)
    room, source = memory_available()
    assert room == 3e9  # limit − usage + reclaimable page cache
    assert "cgroup" in source
    (tmp_path / "memory.max").write_text("max\n")  # no limit: the machine's available memory
    assert memory_available() == (64e9, "available memory (MemAvailable)")


def test_cgroup_v1_files(tmp_path, monkeypatch):
    (tmp_path / "memory.limit_in_bytes").write_text("2000000000\n")
    (tmp_path / "memory.usage_in_bytes").write_text("500000000\n")
    monkeypatch.setattr(memory, "_cgroup_dirs", lambda: [tmp_path])
    monkeypatch.setattr(memory, "_read_meminfo_available", lambda: None)
    assert memory_available()[0] == 1.5e9
    geometry = load_shape("icosphere", resolution=3).cell_geometry()
    assert check_memory(geometry, 1, 10).peak < 1.5e9  # within the detected limit: no refusal
    (tmp_path / "memory.limit_in_bytes").write_text("520000000\n")  # 20 MB left in the group
    with pytest.raises(InsufficientMemoryError, match="cgroup memory limit"):
        check_memory(geometry, 2, 10)


def test_cli_memory_limit(capsys):
    assert main(["spectrum", "icosphere", "--resolution", "4", "-p", "3", "-k", "5", "--memory-limit", "50M"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("shapedna: error: ") and "more than the 50.0 MB it may use" in err
    with pytest.raises(SystemExit) as info:
        main(["spectrum", "sphere", "--memory-limit", "lots"])
    assert info.value.code == 2
    assert main(["spectrum", "icosphere", "--resolution", "2", "-k", "3", "--memory-limit", "1G"]) == 0


def test_the_estimate_covers_the_measured_peak():
    """A fresh process's peak RSS for a 41k-DOF sphere (k = 50) against the estimate made before it.

    Too low is the failure that matters (a job let through that then runs out of memory): with the
    supernodal CHOLMOD backend the previous model gave 0.70 of the peak here.
    """
    import json
    import subprocess
    import sys

    code = (
        "import json\n"
        "from shapedna import compute_spectrum, load_shape\n"
        "from shapedna.solve.memory import estimate_memory\n"
        "shape = load_shape('icosphere', resolution=6)\n"
        "estimate = estimate_memory(shape.cell_geometry(), 1, 50).peak\n"
        "compute_spectrum(shape, k=50)\n"
        "hwm = [line for line in open('/proc/self/status') if line.startswith('VmHWM:')][0]\n"
        "print(json.dumps([estimate, float(hwm.split()[1]) * 1024]))\n"
    )
    # VmHWM: the peak of this process's own memory (ru_maxrss would keep the forking parent's, pytest's)
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    estimate, peak = json.loads(out.stdout.strip().splitlines()[-1])
    assert 0.9 <= estimate / peak <= 1.3, (estimate, peak)
