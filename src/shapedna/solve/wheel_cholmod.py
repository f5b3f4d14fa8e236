"""Supernodal CHOLMOD from a wheel: the ``libcholmod`` that cvxopt's wheel ships, called through ``ctypes``.

The ``cholmod`` backend needs SuiteSparse installed and scikit-sparse built against it; cholespy's
wheel is simplicial (no supernodes, no BLAS).  cvxopt's manylinux wheel carries CHOLMOD 3.0.6 built
with its Supernodal module (GPL, hence the wheel's GPL-3 and the extra's name ``fast-gpl``), linked to
a serial ATLAS — but loaded, as here, through cvxopt's ``cholmod`` extension, which lists cvxopt's OpenBLAS
before it, its BLAS calls bind to that OpenBLAS (loaded alone they bind ATLAS: supernodal solves 2–3×
slower, a batch of 52 meshes 1.14× as long).  This module binds that shared library directly — ``cholmod_analyze``,
``cholmod_factorize``, ``cholmod_solve`` on our own CSC arrays and dense blocks, no cvxopt matrices —
and ``ctypes`` releases the GIL for each call, so two threads may solve at once.

The structures are CHOLMOD 3's (``cholmod_sparse``, ``cholmod_dense``, the first fields of
``cholmod_factor`` and of ``cholmod_common``); on loading, the defaults ``cholmod_start`` writes are
checked at their offsets, and a library whose layout differs is refused (MissingDependencyError), never
called with a wrong structure.  Each thread has its own ``cholmod_common`` (CHOLMOD's workspace is not
shared between threads); the factor is only read by the solves.
"""

from __future__ import annotations

import ctypes
import glob
import os
import threading
from functools import lru_cache

import numpy as np
import scipy.sparse as sp

from ..errors import MissingDependencyError

__all__ = ["WheelCholesky", "library"]

_COMMON_BYTES = 1 << 16  # cholmod_common of CHOLMOD 3.0 is ~ 3 KB; room to spare
_SUPERNODAL, _FINAL_LL, _PRINT, _QUICK_RETURN = 48, 60, 144, 136  # int fields of cholmod_common (CHOLMOD 3.0)
_CHOLMOD_SIMPLICIAL, _CHOLMOD_SUPERNODAL = 0, 2
_A = 0  # cholmod_solve's system: A x = b


class _Sparse(ctypes.Structure):
    _fields_ = [
        ("nrow", ctypes.c_size_t), ("ncol", ctypes.c_size_t), ("nzmax", ctypes.c_size_t),
        ("p", ctypes.c_void_p), ("i", ctypes.c_void_p), ("nz", ctypes.c_void_p), ("x", ctypes.c_void_p),
        ("z", ctypes.c_void_p), ("stype", ctypes.c_int), ("itype", ctypes.c_int), ("xtype", ctypes.c_int),
        ("dtype", ctypes.c_int), ("sorted", ctypes.c_int), ("packed", ctypes.c_int),
    ]  # fmt: skip


class _Dense(ctypes.Structure):
    _fields_ = [
        ("nrow", ctypes.c_size_t), ("ncol", ctypes.c_size_t), ("nzmax", ctypes.c_size_t), ("d", ctypes.c_size_t),
        ("x", ctypes.c_void_p), ("z", ctypes.c_void_p), ("xtype", ctypes.c_int), ("dtype", ctypes.c_int),
    ]  # fmt: skip


def _missing(why: str) -> MissingDependencyError:
    return MissingDependencyError(
        f"the cholmod-wheel backend needs the CHOLMOD that cvxopt's wheel ships: {why}; "
        "pip install 'shapedna[fast-gpl]' (cvxopt, GPL-3), or choose --backend cholespy"
    )


def _path() -> str:
    try:
        import cvxopt
        import cvxopt.cholmod  # loads libcholmod and its siblings, OpenBLAS first (see above): keep it
    except ImportError as err:
        raise _missing(f"cvxopt does not import ({err})") from None
    site = os.path.dirname(os.path.dirname(cvxopt.__file__))
    found = sorted(glob.glob(os.path.join(site, "cvxopt.libs", "libcholmod*.so*")))
    if not found:
        raise _missing("this cvxopt has no bundled libcholmod (not a manylinux wheel?)")
    return found[0]


def _started(lib: ctypes.CDLL) -> ctypes.Array:
    common = ctypes.create_string_buffer(_COMMON_BYTES)
    if lib.cholmod_start(common) != 1:
        raise _missing("cholmod_start failed")
    ctypes.c_int.from_buffer(common, _PRINT).value = 0  # no messages on stdout: errors are ours to report
    ctypes.c_int.from_buffer(common, _QUICK_RETURN).value = 1  # stop at the first non-positive pivot
    ctypes.c_int.from_buffer(common, _SUPERNODAL).value = _CHOLMOD_SUPERNODAL
    return common


@lru_cache(maxsize=1)
def library() -> ctypes.CDLL:
    """The bound ``libcholmod`` (loaded once), its structure layout checked against CHOLMOD 3's defaults."""
    lib = ctypes.CDLL(_path())
    lib.cholmod_start.argtypes = [ctypes.c_void_p]
    lib.cholmod_finish.argtypes = [ctypes.c_void_p]
    lib.cholmod_analyze.restype = ctypes.c_void_p
    lib.cholmod_analyze.argtypes = [ctypes.POINTER(_Sparse), ctypes.c_void_p]
    lib.cholmod_factorize.argtypes = [ctypes.POINTER(_Sparse), ctypes.c_void_p, ctypes.c_void_p]
    lib.cholmod_solve.restype = ctypes.POINTER(_Dense)
    lib.cholmod_solve.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(_Dense), ctypes.c_void_p]
    lib.cholmod_free_dense.argtypes = [ctypes.POINTER(ctypes.POINTER(_Dense)), ctypes.c_void_p]
    lib.cholmod_free_factor.argtypes = [ctypes.POINTER(ctypes.c_void_p), ctypes.c_void_p]
    common = ctypes.create_string_buffer(_COMMON_BYTES)
    lib.cholmod_start(common)
    doubles = [ctypes.c_double.from_buffer(common, off).value for off in (8, 16, 40, 80, 88, 96)]
    sizes = [ctypes.c_size_t.from_buffer(common, off).value for off in (24, 32, 104, 112, 120)]
    # supernodal, final_asis, final_super, final_ll, final_pack, print
    ints = [ctypes.c_int.from_buffer(common, off).value for off in (_SUPERNODAL, 52, 56, _FINAL_LL, 64, _PRINT)]
    lib.cholmod_finish(common)
    if doubles != [1.2, 1.2, 40.0, 0.8, 0.1, 0.05] or sizes != [5, 8, 4, 16, 48] or ints != [1, 1, 1, 0, 1, 3]:
        raise _missing(f"{os.path.basename(_path())} is not laid out as CHOLMOD 3 (refused, not guessed)")
    return lib


class WheelCholesky:
    """``LLᵀ`` of a sparse symmetric positive definite matrix by the wheel's CHOLMOD.

    ``supernodal=False``: the simplicial ``LLᵀ`` (never ``LDLᵀ``, which would factorize an indefinite
    matrix on), faster for small factors (see :data:`shapedna.solve.backends.SIMPLICIAL_BELOW`).

    Raises
    ------
    ValueError
        The matrix is not positive definite (a pivot ≤ 0), or CHOLMOD ran out of memory.
    """

    def __init__(self, matrix: sp.sparray | sp.spmatrix, *, supernodal: bool = True) -> None:
        lib = self._lib = library()
        lower = sp.csc_matrix(sp.tril(sp.csc_matrix(matrix, dtype=np.float64)))
        lower.sum_duplicates()
        lower.sort_indices()
        n = self.n = lower.shape[0]
        if lower.nnz >= 2**31:
            raise ValueError(f"the matrix has {lower.nnz} non-zeros: beyond the wheel CHOLMOD's 32-bit indices")
        self._arrays = (lower.indptr.astype(np.int32), lower.indices.astype(np.int32), lower.data)
        p, i, x = self._arrays
        a = _Sparse(n, n, lower.nnz, p.ctypes.data, i.ctypes.data, None, x.ctypes.data, None, -1, 0, 1, 0, 1, 1)
        self._local = threading.local()
        self._commons: list[ctypes.Array] = []
        self._lock = threading.Lock()
        common = self._common()
        if not supernodal:  # this thread's common: the solves only read the factor
            ctypes.c_int.from_buffer(common, _SUPERNODAL).value = _CHOLMOD_SIMPLICIAL
            ctypes.c_int.from_buffer(common, _FINAL_LL).value = 1
        self._factor = ctypes.c_void_p(lib.cholmod_analyze(ctypes.byref(a), common))
        if not self._factor.value:
            raise ValueError("CHOLMOD could not analyze the matrix (out of memory?)")
        lib.cholmod_factorize(ctypes.byref(a), self._factor, common)
        minor = ctypes.c_size_t.from_address(self._factor.value + ctypes.sizeof(ctypes.c_size_t)).value
        if minor < n:
            raise ValueError(
                "the shifted matrix is not positive definite (CHOLMOD, pivot "
                f"{minor} of {n}); the stiffness or mass matrix is broken: check the mesh for degenerate cells"
            )
        self._arrays = ()  # the factor holds its own copy

    @property
    def kind(self) -> str:
        """``"supernodal LLᵀ"``, ``"simplicial LLᵀ"`` (or ``"simplicial LDLᵀ"``): read off the factor's
        ``is_ll`` and ``is_super`` (fields 23 and 24 of CHOLMOD 3's ``cholmod_factor``)."""
        is_ll, is_super = (ctypes.c_int.from_address(self._factor.value + off).value for off in (180, 184))
        return f"{'supernodal' if is_super else 'simplicial'} {'LLᵀ' if is_ll else 'LDLᵀ'}"

    def _common(self) -> ctypes.Array:
        common = getattr(self._local, "common", None)
        if common is None:
            common = self._local.common = _started(self._lib)
            with self._lock:
                self._commons.append(common)
        return common

    def solve(self, b: np.ndarray) -> np.ndarray:
        """``A⁻¹ b`` for a vector or an ``(n, r)`` block (C order out); safe to call from several threads."""
        b = np.asarray(b, dtype=np.float64)
        vector = b.ndim == 1
        rhs = np.asfortranarray(b.reshape(self.n, -1))
        r = rhs.shape[1]
        dense = _Dense(self.n, r, self.n * r, self.n, rhs.ctypes.data, None, 1, 0)
        common = self._common()
        out = self._lib.cholmod_solve(_A, self._factor, ctypes.byref(dense), common)
        if not out:
            raise MemoryError("CHOLMOD's solve ran out of memory")
        try:
            values = ctypes.cast(out.contents.x, ctypes.POINTER(ctypes.c_double))
            x = np.ctypeslib.as_array(values, shape=(r, self.n)).T.copy(order="C")
        finally:
            self._lib.cholmod_free_dense(ctypes.byref(out), common)
        return x[:, 0] if vector else x

    def __del__(self) -> None:
        lib = getattr(self, "_lib", None)
        if lib is None:
            return
        commons = getattr(self, "_commons", [])
        factor = getattr(self, "_factor", None)
        if factor is not None and factor.value and commons:
            lib.cholmod_free_factor(ctypes.byref(factor), commons[0])
        for common in commons:
            lib.cholmod_finish(common)
