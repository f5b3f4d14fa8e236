"""The library's option groups built from parsed arguments: the one place the CLI assembles them."""

from __future__ import annotations

import argparse

from ..geometry.read_options import ReadOptions
from ..solve.options import SolverOptions

__all__ = ["compute_options", "read_options", "solver_options"]


def read_options(args: argparse.Namespace) -> ReadOptions:
    """How ``args`` read an input (every subcommand's reading options; missing ones take the defaults)."""
    get = args.__dict__.get
    return ReadOptions(
        h=get("h"),
        resolution=get("resolution"),
        repair=get("repair"),
        height_scale=get("height_scale", 0.1),
        weld=get("weld", "manifold"),
        unit=get("unit"),
        heal=get("heal"),
        solid=bool(get("solid", False)),
        allow_nonmanifold=bool(get("allow_nonmanifold", False)),
        cad_time_limit=get("cad_time_limit"),
    )


def solver_options(args: argparse.Namespace) -> SolverOptions:
    """How ``args`` solve (``--method``, ``--backend``, ``--check``, ``--memory-limit``)."""
    get = args.__dict__.get
    return SolverOptions(
        method=get("method", "auto"),
        backend=get("backend", "auto"),
        check=get("check", "auto"),
        memory_limit=get("memory_limit"),
    )


def compute_options(args: argparse.Namespace) -> dict:
    """The keyword arguments of :func:`shapedna.batch.compute_one` (and of ``compute_spectrum``) for ``args``."""
    get = args.__dict__.get
    return {
        "k": args.k,
        "degree": args.degree,
        "bc": args.bc,
        "estimate_errors": bool(get("estimate_errors", False)),
        "read": read_options(args),
        "solver": solver_options(args),
    }
