"""The buffer Z: construction, nearest-goal queries, files, and the goal-searching process."""

import json
import os
import time
import zipfile

import numpy as np
import pytest
import torch

from goalmap import Trajectories
from goalmap.method.buffer import FORMAT_VERSION, TREE_BLOCK, Buffer, tree_blocks
from goalmap.method.gsp import enumerate_policies, nearest_policies


def make_buffer(n, goal_dim=2, seed=0, T=5, dup=True, P=3):
    """A buffer of ``n`` random entries (some goals duplicated, to exercise ties)."""
    rng = np.random.default_rng(seed)
    goals = rng.uniform(-1, 1, (n, goal_dim))
    if dup and n > 10:
        goals[n // 2: n // 2 + 5] = goals[:5]
    lengths = rng.integers(1, T + 1, n)
    obs = rng.uniform(-1, 1, (n, T + 1, 2)).astype(np.float32)
    params = rng.normal(size=(n, P))
    config = {"method": "test", "seed": seed, "levels": (0.01, 0.1)}
    return Buffer("masspoint-goal", goals, params, obs, lengths, int(lengths.sum()), config)


def brute(goals, q, k):
    d = np.sqrt(((q[:, None, :] - goals[None]) ** 2).sum(-1))
    return d, np.sort(d, axis=1)[:, :k]


# -- construction ------------------------------------------------------------------------
def test_construction_and_attributes():
    b = make_buffer(40)
    assert len(b) == 40 and b.goals.shape == (40, 2) and b.params.shape == (40, 3)
    assert b.obs.dtype == np.float32 and b.lengths.dtype == np.int64 and b.goals.dtype == np.float64
    assert b.steps == int(b.lengths.sum())
    np.testing.assert_array_equal(b.step_counts, np.cumsum(b.lengths))
    assert b.config == {"method": "test", "seed": 0, "levels": [0.01, 0.1]}  # as JSON reads it back
    traj = b.trajectories()
    assert isinstance(traj, Trajectories) and traj.steps == b.steps
    with pytest.raises(ValueError):
        b.goals[0, 0] = 5.0  # read-only views


def test_construction_errors():
    b = make_buffer(10)
    args = dict(task_name="x", goals=b.goals, params=b.params, obs=b.obs, lengths=b.lengths, steps=b.steps)
    with pytest.raises(ValueError, match="steps must equal"):
        Buffer(**{**args, "steps": b.steps + 1})
    with pytest.raises(TypeError, match="steps"):
        Buffer(**{**args, "steps": float(b.steps)})
    with pytest.raises(ValueError, match="params"):
        Buffer(**{**args, "params": b.params[:5]})
    with pytest.raises(ValueError, match="goals"):
        Buffer(**{**args, "goals": b.goals[0]})
    with pytest.raises(ValueError, match="lengths"):
        Buffer(**{**args, "lengths": np.zeros(10, np.int64), "steps": 0})
    with pytest.raises(TypeError, match="task_name"):
        Buffer(**{**args, "task_name": 3})
    with pytest.raises(TypeError, match="config"):
        Buffer(**args, config={"f": object()})
    with pytest.raises(ValueError, match="step_counts"):
        Buffer(**args, step_counts=np.arange(10))


def test_add_and_head():
    b = make_buffer(30)
    more = make_buffer(20, seed=1)
    before = b.steps
    b.add(more.goals, more.params, more.trajectories())
    assert len(b) == 50 and b.steps == before + more.steps == int(b.lengths.sum())
    np.testing.assert_array_equal(b.step_counts, np.cumsum(b.lengths))
    np.testing.assert_array_equal(b.goals[30:], more.goals)
    h = b.head(before)
    assert len(h) == 30 and h.steps == before
    np.testing.assert_array_equal(h.params, b.params[:30])
    with pytest.raises(ValueError, match="goals and params"):
        b.add(more.goals[:, :1], more.params, more.trajectories())


# -- nearest-goal queries ----------------------------------------------------------------
@pytest.mark.parametrize("n", [1, 7, TREE_BLOCK - 1, TREE_BLOCK, 3 * TREE_BLOCK + 17, 5000])
@pytest.mark.parametrize("goal_dim", [2, 4])
def test_nearest_matches_brute_force(n, goal_dim):
    b = make_buffer(n, goal_dim, seed=n)
    q = np.random.default_rng(1).uniform(-1.2, 1.2, (300, goal_dim))
    q[:3] = b.goals[:3]  # exact hits (and, beyond 10 entries, exact ties)
    for k in sorted({1, min(3, n)}):
        dist, idx = b.nearest(q, k=k)
        assert dist.shape == idx.shape == (300, k)
        full, ref = brute(b.goals, q, k)
        np.testing.assert_allclose(dist, ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.take_along_axis(full, idx, 1), dist, rtol=0, atol=1e-12)
        assert (np.diff(dist, axis=1) >= 0).all()
        if k == 1:
            unique = np.sort(full, axis=1)
            clear = unique[:, 1] - unique[:, 0] > 1e-9 if n > 1 else np.ones(300, bool)
            np.testing.assert_array_equal(idx[clear, 0], np.argmin(full, axis=1)[clear])


def test_nearest_depends_on_contents_only():
    """A buffer grown entry by entry answers as one built at once (and as its saved copy)."""
    full = make_buffer(3 * TREE_BLOCK + 40, seed=3)
    grown = Buffer(full.task_name, full.goals[:10], full.params[:10], full.obs[:10], full.lengths[:10],
                   int(full.lengths[:10].sum()))
    q = np.random.default_rng(4).uniform(-1, 1, (64, 2))
    for start in range(10, len(full), 37):
        stop = min(start + 37, len(full))
        grown.nearest(q)  # builds trees at intermediate sizes
        grown.add(full.goals[start:stop], full.params[start:stop], full.trajectories().subset(slice(start, stop)))
    for k in (1, 4):
        np.testing.assert_array_equal(grown.nearest(q, k)[1], full.nearest(q, k)[1])
    assert tree_blocks(1000) == [(0, 512), (512, 256)]


def test_nearest_errors():
    b = make_buffer(20)
    with pytest.raises(ValueError, match="query_goals"):
        b.nearest(np.zeros((3, 4)))
    with pytest.raises(ValueError, match="query_goals"):
        b.nearest(np.zeros(2))
    with pytest.raises(ValueError, match="query_goals"):
        b.nearest(np.full((1, 2), np.nan))
    with pytest.raises(ValueError, match="k must"):
        b.nearest(np.zeros((1, 2)), k=21)
    with pytest.raises(TypeError, match="k must"):
        b.nearest(np.zeros((1, 2)), k=1.0)


def test_nearest_is_fast_on_a_100k_buffer():
    b = make_buffer(100_000, seed=5, T=1, P=1)
    q = np.random.default_rng(6).uniform(-1, 1, (32, 2))
    b.nearest(q)  # builds the trees
    t0 = time.perf_counter()
    for _ in range(10):
        b.nearest(q)
    assert (time.perf_counter() - t0) / 10 < 0.05  # brute force takes over 0.1 s here


# -- files -------------------------------------------------------------------------------
def assert_same(a: Buffer, b: Buffer):
    assert a.task_name == b.task_name and a.config == b.config and a.steps == b.steps
    for name in ("goals", "params", "obs", "lengths", "step_counts"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape
        np.testing.assert_array_equal(x, y)


def test_save_load_round_trip(tmp_path):
    b = make_buffer(700, goal_dim=4)
    path = b.save(tmp_path / "sub" / "z.npz")
    c = Buffer.load(path)
    assert_same(b, c)
    q = np.random.default_rng(0).uniform(-1, 1, (50, 4))
    np.testing.assert_array_equal(b.nearest(q, 3)[1], c.nearest(q, 3)[1])
    assert sorted(os.listdir(tmp_path / "sub")) == ["z.npz"]  # no temporary file left
    empty = Buffer("reacher-goal", np.zeros((0, 2)), np.zeros((0, 5)), np.zeros((0, 16, 2), np.float32),
                   np.zeros(0, np.int64), 0)
    assert_same(empty, Buffer.load(empty.save(tmp_path / "empty.npz")))


def test_save_is_atomic(tmp_path, monkeypatch):
    path = tmp_path / "z.npz"
    make_buffer(50).save(path)
    good = path.read_bytes()

    def broken(f, **arrays):
        f.write(b"PK partial")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", broken)
    with pytest.raises(OSError, match="disk full"):
        make_buffer(60, seed=1).save(path)
    assert path.read_bytes() == good and os.listdir(tmp_path) == ["z.npz"]


def test_load_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no buffer file"):
        Buffer.load(tmp_path / "missing.npz")
    path = make_buffer(300).save(tmp_path / "z.npz")
    data = path.read_bytes()

    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="truncated or corrupted"):
        Buffer.load(truncated)

    corrupted = tmp_path / "corrupted.npz"
    flipped = bytearray(data)
    flipped[len(data) // 3] ^= 0xFF
    corrupted.write_bytes(bytes(flipped))
    with pytest.raises(ValueError, match="truncated or corrupted"):
        Buffer.load(corrupted)

    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a buffer at all")
    with pytest.raises(ValueError, match="garbage.npz"):
        Buffer.load(garbage)

    other = tmp_path / "other.npz"
    np.savez(other, goals=np.zeros((2, 2)))
    with pytest.raises(ValueError, match="not a goalmap buffer"):
        Buffer.load(other)

    def rewrite(name, **changes):
        with np.load(path) as z:
            arrays = {k: z[k] for k in z.files}
        header = json.loads(str(arrays["header"][()]))
        header.update(changes.pop("header", {}))
        arrays.update(changes)
        arrays["header"] = np.array(json.dumps(header))
        out = tmp_path / name
        np.savez(out, **arrays)
        return out

    with pytest.raises(ValueError, match="version"):
        Buffer.load(rewrite("v99.npz", header={"version": FORMAT_VERSION + 98}))
    with pytest.raises(ValueError, match="array goals has shape"):
        Buffer.load(rewrite("short.npz", goals=np.zeros((299, 2))))
    with pytest.raises(ValueError, match="inconsistent"):
        Buffer.load(rewrite("steps.npz", header={"steps": 1}))
    with pytest.raises(ValueError, match="missing the arrays"):
        with zipfile.ZipFile(path) as zin, zipfile.ZipFile(tmp_path / "nolen.npz", "w") as zout:
            for item in zin.infolist():
                if item.filename != "lengths.npy":
                    zout.writestr(item, zin.read(item.filename))
        Buffer.load(tmp_path / "nolen.npz")


# -- goal-searching process --------------------------------------------------------------
def test_nearest_policies_matches_brute_force():
    b = make_buffer(1000, dup=False)
    q = np.random.default_rng(2).uniform(-1, 1, (40, 2))
    params, idx = nearest_policies(b, q)
    full, _ = brute(b.goals, q, 1)
    np.testing.assert_array_equal(idx, np.argmin(full, axis=1))
    np.testing.assert_array_equal(params, b.params[idx])
    with pytest.raises(ValueError, match="goals must have shape"):
        nearest_policies(b, q[0])
    with pytest.raises(TypeError, match="buffer"):
        nearest_policies(b.goals, q)


def test_enumerate_policies():
    b = make_buffer(1000, dup=False)
    q = np.random.default_rng(3).uniform(-1, 1, (6, 2))

    def one(goals):  # one query: the distance to q[0]
        return np.linalg.norm(goals - q[0], axis=1)

    def many(goals):  # (m, n): every query at once
        return np.linalg.norm(goals[None] - q[:, None], axis=-1)

    params, idx = enumerate_policies(b, one)
    assert params.shape == (1, 3) and idx.shape == (1,)
    assert idx[0] == nearest_policies(b, q[:1])[1][0]
    params, idx, scores = enumerate_policies(b, many, return_scores=True)
    np.testing.assert_array_equal(idx, nearest_policies(b, q)[1])
    np.testing.assert_array_equal(params, b.params[idx])
    np.testing.assert_allclose(scores, b.nearest(q)[0][:, 0])
    for chunk in (1, 7, 999, 5000):
        np.testing.assert_array_equal(enumerate_policies(b, many, chunk_size=chunk)[1], idx)
    torch_fn = lambda g: torch.cdist(torch.as_tensor(q), torch.as_tensor(g))  # noqa: E731
    np.testing.assert_array_equal(enumerate_policies(b, torch_fn)[1], idx)
    ties = enumerate_policies(b, lambda g: np.zeros(len(g)), chunk_size=100)[1]
    assert ties[0] == 0  # the first entry wins ties
    with pytest.raises(ValueError, match="score_fn must map"):
        enumerate_policies(b, lambda g: np.zeros(len(g) + 1))
    with pytest.raises(ValueError, match="non-finite"):
        enumerate_policies(b, lambda g: np.full(len(g), np.nan))
    with pytest.raises(ValueError, match="chunk_size"):
        enumerate_policies(b, one, chunk_size=0)
    with pytest.raises(TypeError, match="score_fn"):
        enumerate_policies(b, "distance")
    empty = Buffer("x", np.zeros((0, 2)), np.zeros((0, 3)), np.zeros((0, 4, 2), np.float32), np.zeros(0, int), 0)
    with pytest.raises(ValueError, match="empty"):
        enumerate_policies(empty, one)
