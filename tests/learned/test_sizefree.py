"""The size-agnostic scheduler: one checkpoint for any shop size, its training and loading."""

from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from learned.sizefree import SizeFreeConfig, pair_features, train  # noqa: E402
from learned.solvers import CHECKPOINT_DIR, SizeFreeSolver  # noqa: E402
from planopt.assign.exact import hungarian_assignment  # noqa: E402
from planopt.assign.problem import AssignmentProblem  # noqa: E402
from planopt.errors import InputError  # noqa: E402

torch.set_num_threads(1)


def _shop(rng, n, tasks):
    m = tasks + 2
    needs = np.zeros(m, dtype=bool)
    needs[rng.choice(m, tasks, replace=False)] = True
    priority = np.where(needs, rng.dirichlet(np.ones(m)), 0.0)
    return AssignmentProblem(rng.uniform(-1, 1, (n, 2)), rng.uniform(-1, 1, (m, 2)), needs,
                             priority)


def test_features_are_per_pair_whatever_the_size():
    rng = np.random.default_rng(0)
    for n, m in ((1, 1), (3, 3), (10, 15), (12, 4)):
        f = pair_features(rng.uniform(-1, 1, (n, 2)), rng.uniform(-1, 1, (m, 2)),
                          rng.dirichlet(np.ones(m)))
        assert f.shape == (n, m, 8) and f.dtype == np.float32


def test_a_trained_checkpoint_loads_and_assigns_any_shop(tmp_path):
    train(SizeFreeConfig(steps=3, batch=2), tmp_path / "run", quiet=True)
    solver = SizeFreeSolver(str(tmp_path / "run" / "policy.pt"))
    rng = np.random.default_rng(1)
    for n, tasks in ((3, 3), (10, 15), (6, 2)):
        problem = _shop(rng, n, tasks)
        plan = solver.plan(problem).plan
        served = [j for j in plan if j >= 0]
        assert len(served) == len(set(served)) == min(n, tasks)
        assert all(problem.needs[j] for j in served)


def test_the_committed_checkpoint_is_mostly_optimal_on_small_and_large_shops():
    solver = SizeFreeSolver()
    rng = np.random.default_rng(123)
    for n, tasks in ((3, 3), (10, 15)):
        hits = 0
        for _ in range(40):
            problem = _shop(rng, n, tasks)
            best = problem.cost(hungarian_assignment(problem))
            hits += solver.plan(problem).objective <= best * (1 + 1e-9)
        assert hits >= 32, (n, tasks, hits)        # at least 80 % of 40 random shops


def test_a_checkpoint_of_another_algorithm_is_refused():
    with pytest.raises(InputError, match="holds a policy of .att-sched."):
        SizeFreeSolver(str(CHECKPOINT_DIR / "att-sched.pt"))


def test_training_refuses_an_existing_folder(tmp_path):
    from learned.sizefree import main

    with pytest.raises(InputError, match="exists"):
        main(["--out", str(tmp_path), "--steps", "1", "--quiet"])
    assert Path(tmp_path).is_dir()


def test_it_follows_the_problems_travel_distances_where_given():
    # the straight lines favour robot 0 -> machine 0, the paths (a wall) the other way
    robots = np.array([[-0.5, 0.0], [0.5, 0.0]])
    machines = np.array([[-0.5, 0.5], [0.5, 0.5]])
    travel = np.array([[3.0, 1.2], [1.2, 3.0]])
    problem = AssignmentProblem(robots, machines, [True, True], [0.5, 0.5], travel=travel)
    assert SizeFreeSolver().plan(problem).plan == hungarian_assignment(problem) == [1, 0]


def test_training_runs_on_the_threads_asked_and_refuses_more_than_the_cores(tmp_path,
                                                                           monkeypatch):
    import os

    import torch

    from learned.sizefree import main

    with pytest.raises(InputError, match="--threads"):
        main(["--out", str(tmp_path / "a"), "--steps", "1", "--threads",
              str((os.cpu_count() or 1) + 1), "--quiet"])
    seen = []
    real = torch.Tensor.backward

    def backward(self, *args, **kwargs):  # the threads while training
        seen.append(torch.get_num_threads())
        return real(self, *args, **kwargs)

    monkeypatch.setattr(torch.Tensor, "backward", backward)
    before = torch.get_num_threads()
    assert main(["--out", str(tmp_path / "b"), "--steps", "1", "--threads", "1",
                 "--quiet"]) == 0
    assert seen == [1] and torch.get_num_threads() == before  # the caller's are restored
    saved = torch.load(tmp_path / "b" / "policy.pt", weights_only=False)
    assert saved["config"]["threads"] == 1
