"""The PettingZoo Parallel env: API conformance, layout, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from cacda_bench import parallel_env
from cacda_bench.errors import UserInputError
from cacda_bench.task.reward import RewardConfig, collision_term, reward_terms


@pytest.mark.parametrize("scene", ["hover", "hover6"])
def test_pettingzoo_parallel_api(scene: str) -> None:
    parallel_api_test(parallel_env(scene, max_steps=20), num_cycles=30)


def test_observation_layout_and_infos() -> None:
    env = parallel_env("hover6")
    obs, infos = env.reset(seed=1)
    o = obs["uav0"]
    assert o["lidar"].shape == (3, 512) and o["lidar"].dtype == np.float32
    assert np.all((o["lidar"] > 0.0) & (o["lidar"] <= 5.0))
    assert o["goal"].shape == o["neighbor"].shape == o["velocity"].shape == (2,)
    assert o["goal"] == pytest.approx([12.0, 0.0], abs=5e-3)  # 12 m ahead; mocap noise is 1 mm
    assert np.linalg.norm(o["neighbor"]) == pytest.approx(6.0, abs=0.01)  # 1 mm mocap noise each
    i = infos["uav0"]
    assert i["position"].shape == (3,) and i["velocity"].shape == (3,)
    assert i["position"][2] == pytest.approx(2.0)
    assert {"yaw", "collided", "uav_uav", "uav_obstacle"} <= set(i)


def test_flies_forward_under_actions() -> None:
    from cacda_bench.sim.bench import BenchConfig

    env = parallel_env("hover", config=BenchConfig(height_noise_std=0.0))
    env.reset(seed=0)
    for _ in range(30):
        obs, rew, term, trunc, info = env.step({"uav0": np.array([1.0, 0.0])})
    assert info["uav0"]["position"][0] > 1.5
    assert obs["uav0"]["velocity"][0] > 0.8


@pytest.mark.parametrize("bad", [np.array([np.nan, 0.0]), np.array([1.0]), np.array([0.5, np.inf]), "fast",
                                 {"vx": 1}, [1.0, "x"]])
def test_bad_actions_are_refused_with_the_agent_named(bad: object) -> None:
    env = parallel_env("hover")
    env.reset(seed=0)
    with pytest.raises(UserInputError, match="uav0"):
        env.step({"uav0": bad})


def test_step_before_reset_after_the_end_and_for_others_is_refused_clearly() -> None:
    env = parallel_env("hover", max_steps=1)
    with pytest.raises(UserInputError, match=r"step\(\) before reset\(\)"):
        env.step({"uav0": np.array([0.5, 0.0])})
    env.reset(seed=0)
    with pytest.raises(UserInputError, match="'uav7', which is not an active agent"):
        env.step({"uav7": np.array([0.5, 0.0])})
    env.step({"uav0": np.array([0.5, 0.0])})  # the one step: out of time
    assert env.agents == []
    with pytest.raises(UserInputError, match="after every agent is done"):
        env.step({})


@pytest.mark.parametrize("seed", [-1, 1.5, "0", True])
def test_a_reset_seed_that_is_not_a_non_negative_integer_is_refused_by_value(seed: object) -> None:
    env = parallel_env("hover")
    with pytest.raises(UserInputError, match=r"seed .*: expected a non-negative integer"):
        env.reset(seed=seed)  # type: ignore[arg-type]
    env.reset(seed=np.int64(3))  # numpy's integers are integers


def test_the_spaces_of_an_agent_not_in_the_scene_are_refused_naming_the_agents() -> None:
    env = parallel_env("hover6")
    assert env.action_space("uav5").shape == (2,) and "lidar" in env.observation_space("uav5").spaces
    for space in (env.observation_space, env.action_space):
        with pytest.raises(UserInputError, match=r"agent 'uav6' is not one of this scene's: uav0, .*uav5"):
            space("uav6")


def test_pettingzoos_aec_conversion_takes_the_env_as_it_is(recwarn: pytest.WarningsRecorder) -> None:
    from pettingzoo.utils.conversions import parallel_to_aec

    aec = parallel_to_aec(parallel_env("hover", render_mode=None))
    aec.reset(seed=0)
    for _ in aec.agent_iter(2):
        _, _, term, trunc, _ = aec.last()
        aec.step(None if term or trunc else np.array([0.5, 0.0]))
    assert aec.render_mode is None
    assert not [w for w in recwarn if "render_mode" in str(w.message)]
    with pytest.raises(UserInputError, match="render_mode 'human': the bench has no render modes"):
        parallel_env("hover", render_mode="human")


def test_unknown_scene_lists_known_ones() -> None:
    with pytest.raises(UserInputError, match=r"unknown scene 'nowhere'.*scene2"):
        parallel_env("nowhere")


def test_reward_is_the_sum_of_its_named_terms() -> None:
    cfg = RewardConfig()
    terms = reward_terms(10.0, 9.9, 3.0, 2.9, np.inf, 0.8, cfg)
    assert set(terms) == {"goal", "collision", "angular"}
    assert terms["goal"] == pytest.approx(2.5 * 0.1)
    assert terms["angular"] == pytest.approx(-0.1 * 0.2)
    assert sum(terms.values()) == terms["goal"] + terms["collision"] + terms["angular"]


def test_closing_in_on_a_neighbour_is_penalised() -> None:
    cfg = RewardConfig()
    assert collision_term(3.0, 2.8, np.inf, cfg) < 0.0  # approaching
    assert collision_term(2.8, 3.0, np.inf, cfg) > 0.0  # separating
    assert collision_term(1.2, 0.9, np.inf, cfg) == cfg.R_c
