"""Many spectra at once, at the edge: the worker function, the resume planner and the two runners.

- :func:`compute_one` (``worker``): one input's spectrum or its one-line failure — the one
  function that local worker processes (``db add --jobs``) and Dask workers (``--scheduler``) run;
- :func:`plan_additions` (``plan``): what a store still lacks for these options (resume);
- :func:`computed` (``local``): a process pool whose workers fail alone and die with their parent;
- :func:`add_shapes`, :func:`compute_spectra`, :func:`cluster_client`, :func:`compute_on_cluster`
  (``cluster``): the same on a Dask cluster (extra ``cluster``).

The store stores; this package computes and hands the results to whoever writes them.
"""

from .cluster import WORKER_DIED, add_shapes, cluster_client, compute_on_cluster, compute_spectra
from .local import computed
from .plan import plan_additions
from .worker import compute_one

__all__ = [
    "WORKER_DIED",
    "add_shapes",
    "cluster_client",
    "compute_on_cluster",
    "compute_one",
    "compute_spectra",
    "computed",
    "plan_additions",
]
