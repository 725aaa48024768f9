"""Cellular ants as BenchMARL tasks: MAPPO, IPPO, QMIX, ... on any preset or procedural family.

BenchMARL 1.5 runs on torchrl 0.11, which cannot share a virtualenv with the torchrl 0.15 of the
``integrations`` extra: install it in its own (the README's "BenchMARL" recipe), then

    from benchmarl.experiment import ExperimentConfig
    from cellular_ants_env.integrations.benchmarl import CellularAntsTask, mappo

    task = CellularAntsTask.TRAPS.get_task()          # or .get_task({"scenario": "traps", ...})
    mappo(task, ExperimentConfig.get_from_yaml(), seed=0).run()   # MAPPO, BenchMARL's default configs

A task is one scenario (a preset, or a family: a new training map at every reset of an
environment) as the batched TorchRL env
:class:`~cellular_ants_env.integrations.torchrl_env.CellularAntsTorchEnv` (BenchMARL's
``n_envs_per_worker`` environments stepped as one, as its VMAS tasks are): one group, ``robot``,
whose observations are the env's vectors and whose action masks are the env's, so BenchMARL's
algorithms choose among the allowed moves. The task's config is the scenario and any
``parallel_env`` option (``{"scenario": "mazes", "slot_swaps": True}``); ``max_steps`` is the
longest episode of the scenario (``Scenario.max_steps``; a family's limit is its largest). With
``{"state_format": "global"}`` the task has a state, the env's global state vector (every
observation follows from it), and MAPPO's critic is centralised on it.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

from benchmarl.algorithms import MappoConfig
from benchmarl.environments.common import Task, TaskClass
from benchmarl.experiment import Experiment, ExperimentConfig
from benchmarl.models.mlp import MlpConfig
from torchrl.data import Composite
from torchrl.envs import EnvBase

from cellular_ants_env.config import STATE_FORMATS
from cellular_ants_env.errors import check_choice
from cellular_ants_env.integrations.torchrl_env import CellularAntsTorchEnv
from cellular_ants_env.scenarios import FAMILIES, PRESETS, get_scenario

#: The tasks: every preset and every family with training maps, by upper-case name.
TASK_SCENARIOS: dict[str, str] = {
    **{name.upper(): name for name in PRESETS},
    **{name.upper(): name for name, family in FAMILIES.items() if family.trainable},
}


def _max_steps(scenario: str) -> int:
    """The longest episode of ``scenario``: its own limit, or over a family's first training maps."""
    if scenario in FAMILIES:
        family = FAMILIES[scenario]
        return max(get_scenario(f"{scenario}/{seed}").max_steps for seed in family.train_seeds[:50])
    return int(get_scenario(scenario).max_steps)


class CellularAntsTaskClass(TaskClass):
    """A BenchMARL task class over :class:`~cellular_ants_env.integrations.torchrl_env.CellularAntsTorchEnv`
    (see the module docstring): its specs are the batched env's, without the batch dimension (as
    BenchMARL's vectorised VMAS tasks give theirs)."""

    def _scenario(self) -> tuple[str, dict[str, Any]]:
        """The scenario and the env options of the config (``state_format`` checked, default ``"codes"``)."""
        config = copy.deepcopy(self.config)
        scenario = config.pop("scenario", TASK_SCENARIOS[self.name])
        config["state_format"] = check_choice("state_format", config.get("state_format", "codes"), STATE_FORMATS)
        return scenario, config

    def get_env_fun(
        self, num_envs: int, continuous_actions: bool, seed: int | None, device: Any
    ) -> Callable[[], EnvBase]:
        scenario, options = self._scenario()
        state = self.has_state()
        del options["state_format"]  # the batched env's state is the global one, or none

        def make() -> EnvBase:
            return CellularAntsTorchEnv(scenario, n_envs=num_envs, seed=seed, device=device, state=state, **options)

        return make

    def supports_continuous_actions(self) -> bool:
        return False

    def supports_discrete_actions(self) -> bool:
        return True

    def has_state(self) -> bool:
        """With ``state_format="global"`` in the config the env's global state is the task's
        ``state`` (MAPPO's critic reads it); else the critic reads every robot's observation."""
        return self._scenario()[1]["state_format"] == "global"

    def has_render(self, env: EnvBase) -> bool:
        return False

    def group_map(self, env: EnvBase) -> dict[str, list[str]]:
        return dict(env.group_map)

    def _unbatched(self, env: EnvBase, key: str) -> Composite:
        spec = env.full_observation_spec_unbatched
        return Composite({"robot": Composite({key: spec["robot", key].clone()}, shape=spec["robot"].shape)})

    def observation_spec(self, env: EnvBase) -> Composite:
        return self._unbatched(env, "observation")

    def action_mask_spec(self, env: EnvBase) -> Composite:
        return self._unbatched(env, "action_mask")

    def info_spec(self, env: EnvBase) -> None:
        return None

    def state_spec(self, env: EnvBase) -> Composite | None:
        spec = env.full_observation_spec_unbatched
        return Composite({"state": spec["state"].clone()}) if "state" in spec.keys() else None

    def action_spec(self, env: EnvBase) -> Composite:
        return env.full_action_spec_unbatched

    def max_steps(self, env: EnvBase) -> int:
        return _max_steps(self._scenario()[0])

    @staticmethod
    def env_name() -> str:
        return "cellular_ants"


class _Tasks(Task):
    """What every member of :data:`CellularAntsTask` does (members come from ``TASK_SCENARIOS``)."""

    @staticmethod
    def associated_class() -> type[CellularAntsTaskClass]:
        return CellularAntsTaskClass

    def get_task(self, config: dict[str, Any] | None = None) -> CellularAntsTaskClass:
        """The task with ``config`` (default: its scenario with the env's default options); no
        YAML file is read (BenchMARL's own tasks read theirs from its package)."""
        task = CellularAntsTaskClass(name=self.name, config=dict(config or {}))
        task._scenario()  # a wrong state_format is named now, before BenchMARL builds anything
        return task

    def get_from_yaml(self, path: str | None = None) -> CellularAntsTaskClass:
        if path is not None:
            raise ValueError(f"cellular-ants tasks read no YAML file (got path={path!r}); pass get_task(config)")
        return self.get_task()


def short_run(save_folder: str, iterations: int, frames_per_batch: int, envs_per_worker: int) -> ExperimentConfig:
    """BenchMARL's default experiment config cut to ``iterations`` on-policy iterations of
    ``frames_per_batch`` frames from ``envs_per_worker`` envs, with no evaluation, rendering,
    logger, JSON or checkpoint (for tests and timings; ``save_folder`` must exist)."""
    config = ExperimentConfig.get_from_yaml()
    config.max_n_iters = iterations
    config.max_n_frames = None
    config.on_policy_collected_frames_per_batch = frames_per_batch
    config.on_policy_n_envs_per_worker = envs_per_worker
    config.evaluation = False
    config.render = False
    config.loggers = []
    config.create_json = False
    config.checkpoint_interval = 0
    config.save_folder = save_folder
    return config


def mappo(task: CellularAntsTaskClass, config: ExperimentConfig, seed: int = 0) -> Experiment:
    """BenchMARL's MAPPO with its default algorithm config and MLP actor and critic on ``task``
    (the experiment, not yet run)."""
    return Experiment(
        task=task,
        algorithm_config=MappoConfig.get_from_yaml(),
        model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(),
        seed=seed,
        config=config,
    )


#: One member per preset and trainable family (``CellularAntsTask.PAPER_RECT``, ``.TRAPS``, ...).
CellularAntsTask = _Tasks("CellularAntsTask", {name: None for name in TASK_SCENARIOS})
