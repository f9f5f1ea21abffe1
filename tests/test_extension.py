"""goalmap extended from the outside: a new environment, a new encoder, a new demonstrator, a new variant of
the method and a new experiment.

All five are defined in this file and registered through the public API
(``goalmap.register_environment``, ``goalmap.register_encoder``,
``goalmap.envs.demonstrators.register_demonstrator``, ``goalmap.method.variants.register_variant``,
``goalmap.experiments.register_experiment``); nothing under ``goalmap/`` knows
them. The test then runs the whole pipeline with them: explore, fit, follow,
save and load, draw, and a quick experiment through the sweep runner.
"""

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from matplotlib.figure import Figure

import goalmap
from goalmap import plots
from goalmap.core.trajectories import pad_after_end
from goalmap.envs import Budgets, DemoConfig, Environment, unregister_environment
from goalmap.envs.demonstrators import Demonstrator, register_demonstrator, unregister_demonstrator
from goalmap.experiments import (
    Experiment,
    load_results,
    register_experiment,
    run_experiment,
    thresholds,
    unregister_experiment,
)
from goalmap.method.distance import DistanceConfig
from goalmap.method.encoders import unregister_encoder
from goalmap.method.variants import Variant, get_variant, register_variant, unregister_variant

# -- a toy environment: a point that moves by its action, in a square, for 20 steps ------------

TARGETS = np.array([(-0.6, 0.6), (0.0, 0.7), (0.6, 0.6)])


@dataclass(frozen=True)
class SliderConfig:
    max_steps: int = 20
    step_size: float = 0.1
    r_touch: float = 0.05
    start: tuple = (0.0, -0.6)
    action_space: str = "default"
    act_dim: int = 2


def slide(cfg, targets, pos, action):
    new = np.clip(pos + cfg.step_size * np.clip(action, -1, 1), -1.0, 1.0)
    dist = np.linalg.norm(new[:, None] - targets[None], axis=-1)
    return new, dist.min(axis=1) <= cfg.r_touch


class SliderEnv(gym.Env):
    """A point in [-1, 1]^2 moved by its 2-D action; touching a target ends the episode."""

    metadata = {"render_modes": []}
    environment_name = "slider"
    has_waypoints = False

    def __init__(self, targets=None, action_space="default", render_mode=None):
        self.cfg = SliderConfig(action_space=action_space)
        self.targets = np.asarray(TARGETS if targets is None else targets, dtype=np.float64)
        self.waypoints = np.zeros((0, 2))
        self.observation_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.pos = None

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.pos, self.t = np.array([self.cfg.start], dtype=np.float64), 0
        return self.pos[0].astype(np.float32), {"touched_target": -1}

    def step(self, action):
        self.pos, touched = slide(self.cfg, self.targets, self.pos, np.asarray(action, np.float64)[None])
        self.t += 1
        dist = np.linalg.norm(self.targets - self.pos[0], axis=1)
        info = {"touched_target": int(np.argmin(dist)) if touched[0] else -1}
        terminated = bool(touched[0])
        return self.pos[0].astype(np.float32), 0.0, terminated, (not terminated) and self.t >= self.cfg.max_steps, info


def slider_rollout(cfg, targets, policy, params, rng=None):
    w = policy.unpack(params)
    n, T = len(params), cfg.max_steps
    obs = np.empty((n, T + 1, 2), np.float32)
    pos = np.tile(np.asarray(cfg.start, np.float64), (n, 1))
    obs[:, 0] = pos
    lengths = np.full(n, T, np.int64)
    alive = np.ones(n, bool)
    for t in range(T):
        pos_new, touched = slide(cfg, targets, pos, policy.forward(w, pos.astype(np.float32), t))
        pos = np.where(alive[:, None], pos_new, pos)
        obs[:, t + 1] = pos
        ended = alive & touched
        lengths[ended] = t + 1
        alive &= ~touched
    pad_after_end(obs, lengths)
    return obs, lengths


def slider_demonstrator(env, kind, waypoint, target):
    return lambda env, aim, t: np.clip((aim - env.pos[0]) / env.cfg.step_size, -1.0, 1.0)


def draw_slider(ax, cfg):
    from matplotlib import patches

    ax.add_patch(patches.Rectangle((-1, -1), 2, 2, fill=False, gid="wall"))
    return np.asarray(cfg.start)


SLIDER = Environment(
    name="slider", env_ids={"goal": "goalmap-test/Slider-v0"},
    entry_points={"goal": SliderEnv}, half_width=1.0, start=SliderConfig.start,
    touch_radius=SliderConfig.r_touch, default_targets=TARGETS, default_waypoints=np.zeros((0, 2)),
    success_threshold=0.1, obs_scale=1.0, rollout=slider_rollout, demonstrator=slider_demonstrator,
    demo_config=DemoConfig(action_noise=0.05, waypoint_jitter=0.0), draw=draw_slider, ticks=(-1, 0, 1),
    margin=0.08,
    budgets={p: Budgets(explore_steps={"goal": 3_000}, curve_steps=3_000, ppo_steps=1_000)
             for p in ("quick", "full")},
)


# -- a toy encoder: the mean of a trajectory's observations ------------------------------------

class MeanPositionEncoder:
    """``f(tau)``: the mean of the valid observations and the last one, side by side (4-D)."""

    name = "mean-and-final"
    Config = None

    @property
    def latent_dim(self):
        return 4

    @classmethod
    def fit(cls, trajectories, bounds, *, config=None, seed=0, progress=False):
        return cls()

    def encode(self, trajectories):
        obs, lengths = np.asarray(trajectories.obs, np.float64), np.asarray(trajectories.lengths)
        valid = np.arange(obs.shape[1])[None, :] <= lengths[:, None]
        mean = (obs * valid[..., None]).sum(axis=1) / valid.sum(axis=1)[:, None]
        return np.concatenate([mean, obs[np.arange(len(obs)), lengths]], axis=1)

    def state(self):
        return {"name": self.name}

    def weights(self):
        return None

    @classmethod
    def from_state(cls, state, weights):
        return cls()


# -- a toy demonstrator: one that overshoots, and a toy variant: ours searching by enumeration ---

def overshooting_demonstrator(env, kind, waypoint, target):
    """Steers at the aim as the slider's own does, but aims 20% beyond it (a clumsy person)."""
    return lambda env, aim, t: np.clip(1.2 * (aim - env.pos[0]) / env.cfg.step_size, -1.0, 1.0)


CLUMSY = Demonstrator(name="slider-clumsy", arena="slider", steer=overshooting_demonstrator,
                      config=DemoConfig(action_noise=0.1, waypoint_jitter=0.0), settings={"gain": 1.2})
ENUMERATE = Variant(name="ours-enumerate", label="ours, by enumeration", follower={"search": "enumerate"})


# -- a toy experiment: ours against the exploration budget -------------------------------------

#: The toy encoder, and a shorter training of Dist_phi (the toy is easy).
CONFIG = goalmap.FollowerConfig(encoder="mean-and-final", distance=DistanceConfig(epochs=30, batches_per_epoch=30))


@dataclass(frozen=True)
class BudgetConfig:
    grid: tuple = (500, 1_500, 3_000)
    demos_per_instruction: int = 3
    demonstrator: str | None = None


def run_budget(task_name, method, seed, profile, cfg):
    task = goalmap.make_task(task_name, demonstrator=cfg.demonstrator)
    buffer = goalmap.explore(task, max(cfg.grid), seed=seed)
    demos = task.demonstrate(cfg.demos_per_instruction, seed)
    config = CONFIG if method == "ours" else get_variant(method).follower_config(CONFIG)  # the record, not the name
    out = []
    for b in cfg.grid:
        follower = goalmap.InstructionFollower(config)
        scores = follower.fit(task, buffer.head(b), demos, seed=seed).evaluate(task, seed=seed)
        out.append({"steps": b, "score": float(scores.mean()), "success": float(task.success(scores).mean()),
                    "scores": scores.tolist()})
    return out


def budget_settings(task_name, method, profile):
    task = goalmap.make_task(task_name, demonstrator=BUDGET.config(profile).demonstrator)
    return {"demonstrator": task.demonstrator_identity, "follower": dict(get_variant(method).follower)
            if method != "ours" else {}}


BUDGET = Experiment(
    name="slider-budget", label="X1", title="Slider: score against exploration", paper="not in the paper",
    x_label="GEP environment steps", configs={"quick": BudgetConfig(demonstrator="slider-clumsy"),
                                              "full": BudgetConfig()},
    methods=("ours", "ours-enumerate"), runner=run_budget, chapter="notebooks/none", tasks=("slider-goal",),
    settings=budget_settings,
)


@pytest.fixture
def registered():
    goalmap.register_environment(SLIDER)
    goalmap.register_encoder(MeanPositionEncoder)
    register_demonstrator(CLUMSY)
    register_variant(ENUMERATE)
    register_experiment(BUDGET)
    yield
    unregister_experiment("slider-budget")
    unregister_variant("ours-enumerate")
    unregister_demonstrator("slider-clumsy")
    unregister_encoder("mean-and-final")
    unregister_environment("slider")


def test_a_new_environment_is_a_task(registered):
    assert "slider-goal" in goalmap.TASK_NAMES
    task = goalmap.make_task("slider-goal")
    assert (task.arena, task.kind, task.goal_dim, task.n_instructions) == ("slider", "goal", 2, 3)
    assert task.success_threshold == 0.1 and thresholds()["slider-goal"] == 0.1
    demos = task.demonstrate(2, seed=0)
    assert task.success(task.score(demos, demos.instruction_indices)).all()  # the demonstrator works
    params = task.policy.sample(16, np.random.default_rng(0))
    assert np.allclose(task.rollout(params).obs, task.rollout_env(params).obs, atol=1e-5)  # batched ~ one by one


def test_explore_fit_follow_save_load_with_a_new_encoder(registered, tmp_path):
    task = goalmap.make_task("slider-goal")
    buffer = goalmap.explore(task, 3_000, seed=0)
    assert 3_000 - task.max_steps < buffer.steps <= 3_000
    demos = task.demonstrate(3, seed=0)
    follower = goalmap.InstructionFollower(CONFIG).fit(task, buffer, demos, seed=0)
    assert isinstance(follower.encoder, MeanPositionEncoder) and follower.info["encoder"] == "mean-and-final"
    scores = follower.evaluate(task)
    assert task.success(scores).mean() >= 2 / 3, scores  # it learns to follow the instructions
    follower.save(tmp_path / "f")
    back = goalmap.InstructionFollower.load(tmp_path / "f")
    assert isinstance(back.encoder, MeanPositionEncoder)
    assert np.array_equal(back.policy_for(task.instructions), follower.policy_for(task.instructions))


def test_a_new_environment_is_drawn(registered):
    task = goalmap.make_task("slider-goal")
    ax = Figure().subplots()
    plots.draw_arena(ax, task, instruction=1)
    assert ax.get_xlim() == SLIDER.limits
    assert any(p.get_gid() == "wall" for p in ax.patches)


def test_a_new_demonstrator_demonstrates(registered):
    own, clumsy = goalmap.make_task("slider-goal"), goalmap.make_task("slider-goal", demonstrator="slider-clumsy")
    assert clumsy.demonstrator is CLUMSY and own.demonstrator.name == "slider"
    assert clumsy.demonstrator_identity["name"] == "slider-clumsy" and "name" not in own.demonstrator_identity
    a, b = own.demonstrate(2, seed=0), clumsy.demonstrate(2, seed=0)
    assert not np.array_equal(a.actions, b.actions)  # another steering law, the same seed
    assert clumsy.success(clumsy.score(b, b.instruction_indices)).all()  # and it still reaches the targets
    with pytest.raises(ValueError, match="demonstrator"):
        goalmap.make_task("masspoint-goal", demonstrator="slider-clumsy")  # it demonstrates in another arena


def test_a_new_experiment_runs_with_the_new_variant_and_demonstrator_and_is_drawn(registered, tmp_path):
    paths = run_experiment("slider-budget", "quick", seeds=[0, 1], jobs=1, results_dir=tmp_path, progress=False)
    assert len(paths) == 4 and all(p.exists() for p in paths)
    records = load_results(tmp_path, "slider-budget")
    assert {r["method"] for r in records} == {"ours", "ours-enumerate"}
    assert all(r["settings"]["demonstrator"]["name"] == "slider-clumsy" for r in records)
    assert [p["steps"] for p in records[0]["curve"]] == [500, 1_500, 3_000]
    assert all(r["curve"][-1]["success"] >= 2 / 3 for r in records)  # with the whole budget, it follows
    fig = plots.figure_experiment(records, "slider-budget", thresholds())
    assert "Slider: score against exploration (X1, not in the paper)" in fig.get_suptitle()
    assert len([ax for ax in fig.axes if ax.get_visible() and ax.axison]) == 1
    assert "ours, by enumeration (n=2)" in [t.get_text() for t in fig.legends[0].get_texts()]  # the record's label


def test_unregistered_names_are_clear_errors():
    with pytest.raises(ValueError, match="environment"):
        goalmap.envs.get_environment("slider")
    with pytest.raises(ValueError, match="name"):
        goalmap.make_task("slider-goal")
