"""The attention scheduler (paper eqs. 3-8), its losses, decodings and helpers."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from learned.attsched import (  # noqa: E402
    AttentionScheduler,
    Config,
    Dims,
    Learner,
    assignment_cost_matrix,
    decode,
    min_cost_assignment,
    p_sch,
    paper_scheduler_loss,
    split_obs,
)
from planopt.assign.costs import cost_matrix  # noqa: E402
from planopt.assign.env import JobShopEnv  # noqa: E402
from planopt.assign.exact import hungarian_assignment  # noqa: E402
from planopt.assign.problem import problem_from_env  # noqa: E402
from planopt.scenario import AssignWorldSpec  # noqa: E402

torch.set_num_threads(1)  # tiny tensors; a second thread only contends on 2 cores


def random_batch(batch=64, n=3, m=3, seed=0):
    g = torch.Generator().manual_seed(seed)
    robots = torch.rand((batch, n, 2), generator=g) * 2 - 1
    tasks = torch.rand((batch, m, 3), generator=g) * 2 - 1
    priority = torch.rand((batch, m), generator=g) + 0.05
    tasks[..., 2] = priority / priority.sum(1, keepdim=True)
    return robots, tasks


def test_delta_and_p_sch_rows_sum_to_one():
    torch.manual_seed(0)
    robots, tasks = random_batch(n=4, m=5)
    delta = AttentionScheduler()(robots, tasks)
    assert delta.shape == (64, 4, 5)
    assert torch.all(delta > 0)
    torch.testing.assert_close(delta.sum(-1), torch.ones(64, 4))
    torch.testing.assert_close(p_sch(delta).sum(-1), torch.ones(64))


@pytest.mark.parametrize("loss", ["paper", "cost", "optimal"])
def test_scheduler_loss_falls_on_a_fixed_batch(loss):
    robots, tasks = random_batch(batch=128)
    learner = Learner(Config(scheduler_loss=loss, buffer_size=1), Dims(3, 6, 3, 32))
    first = learner.scheduler_loss(robots, tasks).item()
    for _ in range(40):
        learner.scheduler_step(robots, tasks)
    assert learner.scheduler_loss(robots, tasks).item() < 0.8 * first


def test_paper_loss_is_eq_8():
    delta = torch.tensor([[[0.5, 0.5], [1.0, 0.0]]])  # p_sch = (0.75, 0.25)
    priority = torch.tensor([[0.25, 0.75]])
    assert paper_scheduler_loss(delta, priority).item() == pytest.approx(0.5 ** 2 * 2)


def test_hungarian_decoding_is_conflict_free_and_argmax_is_per_robot():
    delta = torch.tensor([[[0.6, 0.3, 0.1], [0.7, 0.2, 0.1], [0.5, 0.1, 0.4]]])
    logits = torch.log(delta) + torch.tensor([[[3.0], [-1.0], [0.5]]])  # softmax is delta
    assert decode(logits, "argmax").tolist() == [[0, 0, 0]]
    chosen = decode(logits, "hungarian")[0].tolist()
    assert sorted(chosen) == [0, 1, 2]
    # the assignment maximising the product of the chosen weights
    assert chosen == [1, 0, 2]


def test_cost_matrix_and_optimum_agree_with_planopt():
    env = JobShopEnv(AssignWorldSpec(), batch=16, seed=3)
    obs = torch.as_tensor(env.reset(), dtype=torch.float64)
    robots, tasks, order = split_obs(obs, env.n_machines, env.n_needing)
    np.testing.assert_allclose(robots.numpy(), env.robot_pos)
    ours = assignment_cost_matrix(robots.numpy(), tasks.numpy())
    best = min_cost_assignment(ours)
    for b in range(16):
        theirs, task_machines = cost_matrix(env.robot_pos[b], env.machine_pos[b], env.needs[b],
                                            env.priority[b])
        np.testing.assert_array_equal(order[b].numpy(), task_machines)
        np.testing.assert_allclose(ours[b], theirs, atol=1e-12)
        problem = problem_from_env(env, b)
        assert problem.cost(task_machines[best[b]]) == pytest.approx(
            problem.cost(hungarian_assignment(problem)), abs=1e-12)


def test_min_cost_assignment_leaves_surplus_robots_idle():
    cost = np.array([[[1.0, 5.0], [0.5, 0.1], [0.2, 9.0]]])  # 3 robots, 2 tasks
    chosen = min_cost_assignment(cost)[0]
    assert sorted(chosen.tolist()) == [-1, 0, 1]
    assert chosen[1] == 1 and chosen[2] == 0


def test_logits_are_eq_5_and_6():
    torch.manual_seed(0)
    scheduler = AttentionScheduler(encoder_units=8, query_units=4)
    robots, tasks = torch.rand(5, 3, 2), torch.rand(5, 4, 3)
    q = scheduler.query(scheduler.robot_encoder(robots))
    k = scheduler.key(scheduler.task_encoder(tasks))
    explicit = scheduler.weight(q[:, :, None, :] * k[:, None, :, :]).squeeze(-1) / 2.0
    assert torch.allclose(scheduler.logits(robots, tasks), explicit, atol=1e-6)
    assert torch.allclose(scheduler(robots, tasks), torch.softmax(explicit, -1), atol=1e-6)


def test_softmax_small_is_torch_softmax_with_its_gradient():
    from learned.attsched import softmax_small

    logits = torch.randn(64, 3, 5, generator=torch.Generator().manual_seed(0),
                         requires_grad=True)
    weights = torch.randn(64, 3, 5, generator=torch.Generator().manual_seed(1))
    ours = softmax_small(logits)
    (grad_ours,) = torch.autograd.grad((ours * weights).sum(), logits)
    theirs = torch.softmax(logits, -1)
    (grad_theirs,) = torch.autograd.grad((theirs * weights).sum(), logits)
    assert torch.allclose(ours, theirs, atol=1e-7) and torch.allclose(grad_ours, grad_theirs,
                                                                      atol=1e-6)
    assert torch.allclose(ours.sum(-1), torch.ones(64, 3))
