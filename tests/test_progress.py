"""The library's progress hook: the phases of a computation, in order, to whoever asked."""

from __future__ import annotations

import threading

from shapedna import compute_spectrum
from shapedna.progress import PHASES, report, reporting


def test_a_computation_reports_its_phases_in_order_and_the_error_estimates_as_nested():
    seen: list[str] = []
    with reporting(seen.append):
        compute_spectrum("sphere", k=6, resolution=12, estimate_errors=True, method="block")  # shift-invert
    assert tuple(seen[:5]) == PHASES
    assert seen[5:] == [f"error estimate: {p}" for p in PHASES[:4]]


def test_the_dense_path_reports_no_factorization_and_nobody_listening_costs_nothing():
    seen: list[str] = []
    with reporting(seen.append):
        compute_spectrum("sphere", k=4, resolution=3)
    assert seen == ["reading", "assembling", "eigensolve"]
    report("reading")  # no callback: nothing happens


def test_each_thread_sees_its_own_callback():
    seen: dict[str, list[str]] = {"a": [], "b": []}

    def run(name: str) -> None:
        with reporting(seen[name].append):
            report(name)

    threads = [threading.Thread(target=run, args=(n,)) for n in seen]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert seen == {"a": ["a"], "b": ["b"]}
