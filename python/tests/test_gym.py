"""naxle.gym: the Gymnasium environments (check_env, seeding, the task, failures, rendering,
registration, the vectorised environment against SyncVectorEnv, a short training loop)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from gymnasium.vector import AutoresetMode, SyncVectorEnv  # noqa: E402
from gymnasium.wrappers import TimeLimit  # noqa: E402

import naxle  # noqa: E402
import naxle.gym as ngym  # noqa: E402
from naxle.gym import SkidSteerNavEnv, SkidSteerNavVecEnv  # noqa: E402

# Short episodes: goals close to the start (the tests stay fast with RK45).
NEAR = {"goal_radius": 0.5, "goal_min_distance": 0.2}


def go_to_goal(obs: np.ndarray) -> np.ndarray:
    """A proportional twist policy: turn towards the goal, drive when facing it."""
    bearing = np.arctan2(obs[3], obs[4])
    v = min(0.8 * obs[2], 0.5) * max(1.0 - 3.0 * abs(bearing), 0.0)
    return np.array([v, np.clip(bearing, -1.0, 1.0)], dtype=np.float32)


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("action", ["twist", "torque"])
def test_check_env_passes(action: str) -> None:
    env = gymnasium.make(ngym.ENV_ID, action=action, **NEAR)
    check_env(env.unwrapped)
    assert env.observation_space.shape == (12 + 4,)
    assert env.action_space.shape == ((2,) if action == "twist" else (4,))
    env.close()


def test_import_naxle_does_not_import_gymnasium() -> None:
    code = ("import sys, naxle; "
            "assert 'gymnasium' not in sys.modules and 'naxle.gym' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_spaces_and_observation_layout() -> None:
    env = SkidSteerNavEnv(goal=(1.0, 0.5))
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs in env.observation_space
    names = ngym.observation_names(env.robot)
    assert len(names) == obs.shape[0] and names[:3] == ["goal_x_body", "goal_y_body",
                                                         "goal_distance"]
    # At the start (origin, heading +x, at rest) the goal is in the body frame as in the world.
    np.testing.assert_allclose(obs[:3], [1.0, 0.5, np.hypot(1.0, 0.5)], rtol=1e-6)
    np.testing.assert_allclose(obs[3:5], np.array([0.5, 1.0]) / np.hypot(1.0, 0.5), rtol=1e-6)
    assert list(obs[5:7]) == [0.0, 1.0] and np.all(obs[7:] == 0.0)
    assert info["distance"] == pytest.approx(np.hypot(1.0, 0.5)) and not info["is_success"]
    assert info["pose"].tolist() == [0.0, 0.0, 0.0]
    assert env.metadata["render_fps"] == 50


def test_seeding_is_deterministic() -> None:
    def rollout(seed: int) -> tuple[list[np.ndarray], list[float]]:
        env = SkidSteerNavEnv(**NEAR)
        env.action_space.seed(seed)
        obs, _ = env.reset(seed=seed)
        out, rewards = [obs], []
        for _ in range(10):
            obs, r, *_ = env.step(env.action_space.sample())
            out.append(obs)
            rewards.append(r)
        return out, rewards

    a, b, c = rollout(3), rollout(3), rollout(4)
    assert all(np.array_equal(x, y) for x, y in zip(a[0], b[0])) and a[1] == b[1]
    assert not np.array_equal(a[0][0], c[0][0])  # another seed, another goal
    env = SkidSteerNavEnv(**NEAR)
    first = env.reset(seed=7)[0]
    env.reset()
    assert not np.array_equal(env.reset()[0], first)  # unseeded resets draw new goals
    assert np.array_equal(env.reset(seed=7)[0], first)


def test_reaching_the_goal_terminates_with_success() -> None:
    env = gymnasium.make(ngym.ENV_ID, **NEAR)
    obs, _ = env.reset(seed=1)
    total = 0.0
    for k in range(500):
        obs, r, terminated, truncated, info = env.step(go_to_goal(obs))
        total += r
        if terminated or truncated:
            break
    assert terminated and not truncated and info["is_success"]
    assert info["distance"] < 0.1
    # Progress (10 per metre of the start distance, up to the tolerance) plus the bonus of 10.
    assert total > 10.0


def test_fixed_goal_heading_and_options() -> None:
    env = SkidSteerNavEnv(goal=(0.3, 0.0, 0.5))
    obs, info = env.reset(seed=0)
    assert np.allclose(obs[5:7], [np.sin(0.5), np.cos(0.5)], atol=1e-7)
    assert info["goal"].tolist() == [0.3, 0.0, 0.5]
    obs, info = env.reset(options={"goal": (2.0, -1.0, 0.0)})
    assert info["goal"].tolist() == [2.0, -1.0, 0.0]


def test_path_following_moves_the_goal() -> None:
    path = [(0.15, 0.0), (0.3, 0.05)]
    env = SkidSteerNavEnv(path=path, goal_tolerance=0.08)
    obs, info = env.reset(seed=0)
    assert info["waypoint"] == 0 and info["goal"][:2].tolist() == [0.15, 0.0]
    rewards = []
    for _ in range(300):
        obs, r, terminated, truncated, info = env.step(go_to_goal(obs))
        rewards.append(r)
        if info["waypoint"] == 1 and info["goal"][:2].tolist() != [0.3, 0.05]:
            raise AssertionError(info)
        if terminated:
            break
    assert terminated and info["is_success"] and info["waypoint"] == 1
    assert max(rewards) > 2.0  # the waypoint bonus, then the goal bonus


def test_solver_failure_terminates_with_the_error() -> None:
    # Two integrator steps per environment step, a budget of one: every step fails.
    env = SkidSteerNavEnv(action="torque", max_steps=1, rk4_dt=0.01, **NEAR)
    obs0, _ = env.reset(seed=0)
    q0 = env.q
    obs, reward, terminated, truncated, info = env.step(np.ones(4, dtype=np.float32))
    assert terminated and not truncated and not info["is_success"]
    assert reward == -10.0 and "too many steps" in info["error"]
    assert np.array_equal(env.q, q0) and np.array_equal(obs, obs0)  # the state is kept
    _, info = env.reset()
    assert "error" not in info


def test_actions_are_clipped_and_torque_scaled() -> None:
    env = SkidSteerNavEnv(action="torque", **NEAR)
    env.reset(seed=0)
    env.step(np.array([5.0, -5.0, 0.5, 0.0], dtype=np.float32))
    assert env.sim.tau.tolist() == [2.0, -2.0, 1.0, 0.0]  # max_torque 2 N·m (paper's largest)
    limited = naxle.Robot().to_dict()
    limited["motor"]["limits"] = {"stall_torque": 1.2, "no_load_speed": 100.0}
    env = SkidSteerNavEnv(action="torque", robot=naxle.Robot(limited), **NEAR)
    env.reset(seed=0)
    env.step(np.ones(4, dtype=np.float32))
    assert env.sim.tau.tolist() == [1.2] * 4


def test_twist_tracks_the_wheel_speed() -> None:
    env = SkidSteerNavEnv(goal=(5.0, 0.0))
    env.reset(seed=0)
    for _ in range(75):  # 1.5 s at 0.5 m/s
        obs, *_ = env.step(np.array([0.5, 0.0], dtype=np.float32))
    assert obs[7] == pytest.approx(0.5, rel=0.02)  # forward speed
    np.testing.assert_allclose(obs[12:], 0.5, rtol=0.02)  # wheel rim speeds / max_speed
    assert abs(obs[9]) < 1e-6  # no yaw rate
    env.reset(seed=0)
    for _ in range(50):  # turn on the spot, counter-clockwise
        obs, *_ = env.step(np.array([0.0, 0.25], dtype=np.float32))
    assert obs[9] > 0.3 and abs(obs[7]) < 0.05


def test_render_rgb_array() -> None:
    env = gymnasium.make(ngym.ENV_ID, render_mode="rgb_array", render_size=96, **NEAR)
    env.reset(seed=0)
    for _ in range(5):
        env.step(env.action_space.sample())
    img = env.render()
    assert isinstance(img, np.ndarray) and img.shape == (96, 96, 3) and img.dtype == np.uint8
    assert len(np.unique(img.reshape(-1, 3), axis=0)) >= 4  # background, grid, goal, robot
    assert SkidSteerNavEnv().render() is None


def test_registered_id_and_time_limit() -> None:
    assert ngym.ENV_ID in gymnasium.registry
    code = "import importlib, naxle.gym as g; importlib.reload(g)"  # registering again is fine
    subprocess.run([sys.executable, "-W", "error", "-c", code], check=True)
    env = gymnasium.make(ngym.ENV_ID, max_episode_steps=3, **NEAR)
    assert isinstance(env.unwrapped, SkidSteerNavEnv)
    env.reset(seed=0)
    results = [env.step(np.zeros(2, dtype=np.float32)) for _ in range(3)]
    assert [r[3] for r in results] == [False, False, True]
    assert gymnasium.spec(ngym.ENV_ID).max_episode_steps == 500


def test_sensors_observation() -> None:
    env = SkidSteerNavEnv(observation="sensors", goal=(1.0, 0.5), **NEAR)
    check_env(env.unwrapped)
    names = env.unwrapped.observation_names
    assert len(names) == env.observation_space.shape[0]
    assert {"imu.accel_z", "gnss.position_x", "odom.pose_yaw"} <= set(names), names

    def rollout(seed: int) -> np.ndarray:
        e = SkidSteerNavEnv(observation="sensors", goal=(1.0, 0.5), **NEAR)
        obs = [e.reset(seed=seed)[0]]
        for k in range(30):
            obs.append(e.step(np.array([0.5, 0.2 * np.sin(k)], dtype=np.float32))[0])
        return np.array(obs)

    a, b, c = rollout(3), rollout(3), rollout(4)
    assert np.array_equal(a, b)  # the same seed: the same sensor noise
    gnss = names.index("gnss.position_x")
    # Another seed: the same goal and actions, other GNSS noise (0.02 m).
    assert not np.array_equal(a[:, gnss], c[:, gnss])
    assert np.abs(a[:, gnss] - c[:, gnss]).max() < 0.2
    # At rest, the accelerometer reads +g upwards.
    accel_z = names.index("imu.accel_z")
    assert abs(a[0, accel_z] - 9.81) < 0.05, a[0, accel_z]
    with pytest.raises(ValueError, match="action"):
        SkidSteerNavEnv(action="wheels")


def compare_vec_with_sync(n: int, steps: int, seed: int, max_episode_steps: int,
                          **kwargs: object) -> dict[str, int]:
    """Steps SyncVectorEnv(TimeLimit(SkidSteerNavEnv)) and SkidSteerNavVecEnv side by side with
    the same seeds and actions; every output must be equal."""
    sync = SyncVectorEnv([lambda: TimeLimit(SkidSteerNavEnv(**kwargs), max_episode_steps)
                          for _ in range(n)])
    vec = SkidSteerNavVecEnv(n, max_episode_steps=max_episode_steps, threads=2, **kwargs)
    assert vec.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert vec.single_observation_space == sync.single_observation_space
    assert vec.single_action_space == sync.single_action_space
    assert vec.observation_space == sync.observation_space
    o1, i1 = sync.reset(seed=seed)
    o2, i2 = vec.reset(seed=seed)
    assert np.array_equal(o1, o2)
    rng = np.random.default_rng(seed)
    counts = {"terminated": 0, "truncated": 0, "failed": 0}
    for k in range(steps):
        actions = rng.uniform(-1.0, 1.0, size=vec.action_space.shape).astype(np.float32)
        if vec._task.action == "twist":
            actions[:, 0] = np.abs(actions[:, 0])  # forwards: goals get reached
        s1, s2 = sync.step(actions), vec.step(actions)
        assert np.array_equal(s1[0], s2[0]), k  # observations, bit for bit
        np.testing.assert_array_equal(s1[1], s2[1])  # rewards
        np.testing.assert_array_equal(s1[2], s2[2])  # terminated
        np.testing.assert_array_equal(s1[3], s2[3])  # truncated
        assert sorted(s1[4]) == sorted(s2[4]), k
        for key, value in s1[4].items():
            assert np.array_equal(value, s2[4][key]), (k, key)
        counts["terminated"] += int(s1[2].sum())
        counts["truncated"] += int(s1[3].sum())
        counts["failed"] += int(s1[4].get("_error", np.zeros(n, bool)).sum())
    return counts


def test_vec_env_equals_sync_vector_env() -> None:
    # Goals close enough to be reached by chance, a short time limit: episodes end at different
    # steps in different environments (terminations and truncations, partial autoresets).
    counts = compare_vec_with_sync(4, 60, seed=5, max_episode_steps=25, goal_radius=0.25,
                                   goal_min_distance=0.12, goal_tolerance=0.1)
    assert counts["terminated"] >= 1 and counts["truncated"] >= 1


def test_vec_env_equals_sync_with_failures_and_torques() -> None:
    counts = compare_vec_with_sync(3, 4, seed=0, max_episode_steps=10, action="torque",
                                   max_steps=1, rk4_dt=0.01, **NEAR)
    assert counts["failed"] == 6  # every robot fails at once; the next step resets it


def test_make_vec_uses_the_batch() -> None:
    envs = gymnasium.make_vec(ngym.ENV_ID, num_envs=3, max_episode_steps=7, **NEAR)
    assert isinstance(envs.unwrapped, SkidSteerNavVecEnv) and envs.num_envs == 3
    assert envs.unwrapped.max_episode_steps == 7 and len(envs.unwrapped.batch) == 3
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (3, 16)
    obs, rewards, terminated, truncated, _ = envs.step(envs.action_space.sample())
    assert rewards.shape == (3,) and obs in envs.observation_space
    frames = SkidSteerNavVecEnv(2, render_mode="rgb_array", render_size=32, **NEAR)
    frames.reset(seed=0)
    assert [f.shape for f in frames.render() or ()] == [(32, 32, 3)] * 2


def test_short_training_loop_improves_the_return() -> None:
    """The training loop of docs/gym.md: the cross-entropy method over a two-gain linear policy,
    each generation evaluated in one SkidSteerNavVecEnv."""
    best, history = train(generations=4, population=12, seed=0)
    assert history[-1] > history[0] + 1.0, history
    assert best[0] > 0.0  # drive towards the goal, not away


def train(generations: int, population: int, seed: int) -> tuple[np.ndarray, list[float]]:
    envs = SkidSteerNavVecEnv(population, max_episode_steps=150, goal_radius=0.4,
                              goal_min_distance=0.3)
    rng = np.random.default_rng(seed)
    mean, std = np.zeros(2), np.full(2, 1.5)
    history = []
    for g in range(generations):
        gains = mean + std * rng.standard_normal((population, 2))
        gains[0] = mean  # evaluate the current mean too
        obs, _ = envs.reset(seed=[seed] * population)  # the same goal for every candidate
        returns, done = np.zeros(population), np.zeros(population, dtype=bool)
        while not done.all():
            bearing = np.arctan2(obs[:, 3], obs[:, 4])
            drive = obs[:, 2] * np.maximum(1.0 - 3.0 * np.abs(bearing), 0.0)
            actions = np.stack([gains[:, 0] * drive, gains[:, 1] * bearing], axis=1)
            obs, rewards, terminated, truncated, _ = envs.step(actions.astype(np.float32))
            returns += np.where(done, 0.0, rewards)
            done |= terminated | truncated
        history.append(float(returns[0]))
        elite = gains[np.argsort(returns)[-4:]]
        mean, std = elite.mean(axis=0), elite.std(axis=0) + 0.1
    return mean, history


@pytest.mark.parametrize("preset", ["paper_rigid", "six_wheel"])
def test_other_robots_terrain_and_patches(preset: str) -> None:
    robot = naxle.Robot(preset)
    env = SkidSteerNavEnv(robot=robot, action="torque", **NEAR)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (12 + robot.n_wheels,) and env.action_space.shape == (robot.n_wheels,)
    obs, *_ = env.step(np.full(robot.n_wheels, 0.3, dtype=np.float32))
    assert obs[7] > 0.0  # every wheel pushes forwards
    bumpy = SkidSteerNavEnv(robot=naxle.Robot("paper_stiff"), surface="dry_asphalt",
                            terrain=naxle.scenario("washboard").terrain,
                            patches=naxle.scenario("split-mu").patches, **NEAR)
    obs, _ = bumpy.reset(seed=0)
    for _ in range(5):
        obs, *_ = bumpy.step(np.array([0.5, 0.0], dtype=np.float32))
    assert obs in bumpy.observation_space


def test_default_method_is_one_constant(monkeypatch: pytest.MonkeyPatch) -> None:
    assert ngym.DEFAULT_METHOD is None or isinstance(ngym.DEFAULT_METHOD, str)
    monkeypatch.setattr(ngym, "DEFAULT_METHOD", "rk4")
    env = SkidSteerNavEnv(rk4_dt=1e-4, **NEAR)
    assert env._task.solver == {"method": "rk4", "rk4_dt": 1e-4}
    env.reset(seed=0)
    env.step(np.zeros(2, dtype=np.float32))
    assert env.sim.stats["accepted_steps"] == 200  # 20 ms of 0.1 ms RK4 steps
    assert SkidSteerNavEnv(method="rk45", **NEAR)._task.solver == {"method": "rk45"}


def test_vec_env_with_sensors_equals_sync_vector_env() -> None:
    # observation="sensors": the same transitions (sensor noise included) as SyncVectorEnv of
    # TimeLimit(SkidSteerNavEnv), through terminations, truncations and autoresets.
    counts = compare_vec_with_sync(3, 40, seed=7, max_episode_steps=15, observation="sensors",
                                   goal_radius=0.25, goal_min_distance=0.12, goal_tolerance=0.1)
    assert counts["truncated"] >= 1
    vec = SkidSteerNavVecEnv(2, observation="sensors", render_mode="rgb_array", render_size=32)
    assert vec.batch is None and len(vec.np_random) == 2
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (2, *vec.single_observation_space.shape)
    frames = vec.render()
    assert frames is not None and len(frames) == 2 and frames[0].shape == (32, 32, 3)
    # reset_mask resets only the masked environment.
    obs1 = vec.step(np.zeros(vec.action_space.shape, dtype=np.float32))[0]
    obs2, infos = vec.reset(options={"reset_mask": np.array([True, False])})
    assert np.array_equal(obs2[1], obs1[1])  # kept
    assert infos["_t"].tolist() == [True, False] and infos["t"][0] == 0.0
