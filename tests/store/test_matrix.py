"""The query fast path (float32 scan, float64 recomputation) ranks exactly as a float64 brute-force scan."""

import numpy as np
import pytest

from shapedna.fingerprint import normalized_rows
from shapedna.solve import Spectrum
from shapedna.store import Store
from shapedna.store.matrix import SpectraMatrix


def _groups(lam_by_k, dirichlet_every=5):
    """Groups as :func:`pack_rows` makes them, ids interleaved across the k groups."""
    groups, next_id = [], 1
    for lam in lam_by_k:
        m = len(lam)
        ids = np.arange(next_id, next_id + 2 * m, 2, dtype=np.int64)  # gaps, as after removals
        next_id += 2 * m
        dirichlet = np.arange(m) % dirichlet_every == 0
        zeros = np.where(dirichlet, 0, 1)
        lam = lam.copy()
        lam[~dirichlet, 0] = 0.0
        groups.append((ids, zeros, dirichlet, np.full(m, 2), 1.0 + np.arange(m) / m, lam))
    return groups


def _brute(groups, q, n, normalization, reweight, problem, top):
    ids, rows = [], []
    for i, zeros, dirichlet, dims, measures, lam in groups:
        ok = (dims == problem[0]) & (dirichlet == problem[1]) & (zeros + n <= lam.shape[1])
        v, _ = normalized_rows(
            lam[ok], zeros[ok], n, normalization=normalization, reweight=reweight, measure=measures[ok], dim=dims[ok]
        )
        ids.append(i[ok])
        rows.append(v)
    ids, rows = np.concatenate(ids), np.vstack(rows)
    with np.errstate(over="ignore"):
        d = np.sqrt(((rows - q) ** 2).sum(axis=1))
    best = np.lexsort((ids, d))[:top]
    return ids[best], d[best]


@pytest.mark.parametrize("normalization", ["first", "slope", "area", "none"])
def test_nearest_is_the_float64_brute_force_ranking_even_among_near_ties(normalization):
    rng = np.random.default_rng(7)
    base = np.sort(rng.uniform(1, 60, (3000, 40)), axis=1)
    near = base[:1] * (1 + rng.normal(0, 1e-9, (400, 40)))  # 400 copies a float32 scan cannot tell apart
    lam40 = np.vstack([base, np.sort(near, axis=1)])
    lam30 = np.sort(rng.uniform(1, 60, (500, 30)), axis=1)
    lam30[3, 5:] = 1e200  # beyond float32: must still be ranked exactly (as far away)
    groups = _groups([lam30, lam40])
    matrix = SpectraMatrix(groups)
    for reweight in (False, True):
        for problem in ((2, False), (2, True)):
            q_row = lam40[3005].copy() * 1.0000001
            q_zeros = np.array([0 if problem[1] else 1])
            if not problem[1]:
                q_row[0] = 0.0
            for n in (20, 29):
                q, _ = normalized_rows(
                    q_row[None], q_zeros, n, normalization=normalization, reweight=reweight,
                    measure=np.array([1.2]), dim=np.array([2]),
                )  # fmt: skip
                for top in (1, 10, 5000):
                    ids, d = matrix.nearest(q[0], top, normalization=normalization, reweight=reweight, problem=problem)
                    want_ids, want_d = _brute(groups, q[0], n, normalization, reweight, problem, top)
                    assert np.array_equal(ids, want_ids)
                    np.testing.assert_allclose(d, want_d, rtol=1e-12, atol=1e-12 * want_d[np.isfinite(want_d)].max())
    assert matrix.nbytes > 0


def test_a_store_answers_from_the_fast_path_like_the_slow_one(tmp_path):
    rng = np.random.default_rng(3)
    spectra = []
    for i in range(300):
        lam = np.r_[0.0, np.sort(rng.uniform(1, 30, 15))]
        spectra.append(Spectrum(lam, 1, 10, "neumann", 1.0 + i, source=f"s{i}", source_hash=f"h{i}"))
    with Store(tmp_path / "q.sqlite") as db:
        db.add_many(spectra)
        query = Spectrum(spectra[42].eigenvalues * 3.0, 1, 10, "neumann", 1.0, source="q", source_hash="hq")
        for normalization in ("first", "slope", "area"):
            fast = db.query(query, top=7, normalization=normalization)
            ids, mat = db.fingerprint_matrix(15, normalization=normalization, problem=query.problem)
            from shapedna.fingerprint import distance_matrix, fingerprint

            q = fingerprint(query, normalization=normalization, n=15).values
            d = distance_matrix(q[None], mat, method="log-rms")[0]
            best = np.lexsort((ids, d))[:7]
            assert [h.id for _, h in fast] == ids[best].tolist()
            np.testing.assert_allclose([x for x, _ in fast], d[best], rtol=1e-9, atol=1e-12)
        assert fast[0][1].name == "s42" or normalization == "area"
        slow = db.query(query, top=7, normalization="first", method="p-norm")  # the slow path
        fast = db.query(query, top=7, normalization="first", method="euclidean")
        assert [h.id for _, h in slow] == [h.id for _, h in fast]


@pytest.mark.parametrize("backend", ["sqlite", pytest.param("postgres", marks=pytest.mark.servers)])
def test_the_query_snapshot_always_agrees_with_the_rows(backend, tmp_path, request):
    from shapedna.store import open_store

    location = str(tmp_path / "p.sqlite") if backend == "sqlite" else request.getfixturevalue("pg_url")
    rng = np.random.default_rng(5)

    def made(i, k=12):
        lam = np.r_[0.0, np.sort(rng.uniform(1, 30, k - 1))]
        return Spectrum(lam, 1, 10, "neumann", 1.0 + i, source=f"s{i}", source_hash=f"h{i}-{k}")

    def answers(db, q):
        return [(h.id, d) for d, h in db.query(q, top=5, normalization="slope", n=10)]

    with open_store(location) as db:
        db.add_many([made(i) for i in range(40)] + [made(i, k=16) for i in range(40, 60)])
        q = made(99)
        before = answers(db, q)
        assert db.pack(minimum=1) == 60 and db.pack(minimum=1) == 0  # folded in once
        with open_store(location, readonly=True) as reader:  # a fresh connection reads the snapshot
            assert answers(reader, q) == before and len(reader.fingerprint_matrix(10)[0]) == 60
        db.add(made(7, k=20))  # after the snapshot: read as a row
        with open_store(location, readonly=True) as reader:
            assert len(reader.fingerprint_matrix(10)[0]) == 61
        first = before[0][0]
        assert db.remove(first)  # a removal empties the snapshot in the same transaction
        with open_store(location, readonly=True) as reader:
            ids, _ = reader.fingerprint_matrix(10)
            assert len(ids) == 60 and first not in ids.tolist() and answers(reader, q)[:4] == before[1:]
        assert db.pack(minimum=1) == 60
        with open_store(location, readonly=True) as reader:
            assert sorted(reader.fingerprint_matrix(10)[0].tolist()) == sorted(ids.tolist())


def test_a_damaged_snapshot_is_noticed_read_around_and_rebuilt(tmp_path, caplog):
    """Garbage of the right length in a packed chunk (or a bad mark) must not rank garbage."""
    import sqlite3

    from shapedna.store import open_store

    location = str(tmp_path / "d.sqlite")
    rng = np.random.default_rng(6)
    spectra = [
        Spectrum(
            np.r_[0.0, np.sort(rng.uniform(1, 30, 11))], 1, 10, "neumann", 1.0 + i, source=f"s{i}", source_hash=f"h{i}"
        )
        for i in range(30)
    ]
    with open_store(location) as db:
        db.add_many(spectra)
        truth = [(h.id, d) for d, h in db.query(spectra[3], top=5, n=10)]
        assert db.pack(minimum=1) == 30
    for damage in (
        "UPDATE packed SET eigenvalues = randomblob(length(eigenvalues))",
        "UPDATE packed SET ids = randomblob(length(ids))",
        "UPDATE meta SET value = 'abc' WHERE key = 'packed_upto'",
        "UPDATE packed SET k = 0, eigenvalues = x''",  # sizes that agree with a zero k
    ):
        with sqlite3.connect(location) as con:
            con.execute(damage)
        with open_store(location) as db:
            assert [(h.id, d) for d, h in db.query(spectra[3], top=5, n=10)] == truth, damage
            assert "snapshot is damaged" in caplog.text
            caplog.clear()
            assert db.pack(minimum=1) == 30  # rebuilt from the rows
        with open_store(location, readonly=True) as db:
            assert [(h.id, d) for d, h in db.query(spectra[3], top=5, n=10)] == truth
            assert "damaged" not in caplog.text
