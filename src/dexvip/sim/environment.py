"""Assemble the composer environment of the grasping task."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import dm_env
from dm_control import composer
from dm_control.composer import environment as composer_environment

from dexvip.sim.arena import ContactSolver
from dexvip.sim.hand import EgocentricCameraSpec, HandPhysics
from dexvip.sim.props import ObjectPhysics
from dexvip.sim.task import GraspTask, StepQuantities, TaskConfig


class GraspEnvironment(composer.Environment):
    """``composer.Environment`` that advances all physics substeps of a control step in one MuJoCo call.

    Composer calls ``physics.step()`` once per substep so that substep hooks can run in between; with 5
    substeps per control step that Python round trip costs about a third of the step. When no entity and
    not the task define a substep hook (``GraspTask`` defines none: its per-step work runs once per control
    step), nothing runs in between, so the substeps are taken in one ``physics.step(n)``. Everything else
    (hooks, observation schedule, time limit, divergence handling) is composer's.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # Composer compiles in __init__ and again at the first reset; the task changes nothing in the MJCF
        # per episode (``initialize_episode_mjcf`` is a no-op), so the first compilation serves.
        self._mjcf_never_compiled = False
        self._substep_hooks = self._has_substep_hooks()

    def add_extra_hook(self, hook_name, hook_callable):
        super().add_extra_hook(hook_name, hook_callable)
        self._substep_hooks = self._has_substep_hooks()

    def set_time_limit_steps(self, control_steps: int) -> None:
        """End episodes after ``control_steps`` control steps instead of the task's ``episode_steps``.

        The evaluation keeps acting after the episode (the stability test's perturbations) while the task, and
        any policy that reads ``task.config.episode_steps``, keeps its episode length. Half a step of margin
        as in ``make_composer_env``.
        """
        self._time_limit = (control_steps - 0.5) * self.control_timestep()

    def _has_substep_hooks(self) -> bool:
        hooks = (self._hooks._before_substep, self._hooks._after_substep)  # noqa: SLF001 - composer internals
        task_hooks = (self._task.before_substep, self._task.after_substep)
        return any(h.entity_hooks or h.extra_hooks for h in hooks) or not all(
            composer_environment._callable_is_trivial(h) for h in task_hooks  # noqa: SLF001
        )

    def _advance_observation_schedule(self) -> None:
        """Move the observation schedule (counted in physics steps) past the substeps taken at once.

        With default update intervals and single-entry buffers composer only schedules an update at the last
        substep, so the counter can jump; any other schedule is walked step by step as composer does.
        """
        updater = self._observation_updater
        pending = self._n_sub_steps - 1
        next_due = min(
            (e.update_schedule[0][0] for e in updater._enabled_list if e.update_schedule),  # noqa: SLF001
            default=None,
        )
        if next_due is None or next_due > updater._step_counter + pending:  # noqa: SLF001
            updater._step_counter += pending  # noqa: SLF001
        else:
            for _ in range(pending):
                updater.update()

    def step(self, action):
        if self._reset_next_step or self._substep_hooks:
            return super().step(action)
        self._hooks.before_step(self._physics_proxy, action, self._random_state)
        self._observation_updater.prepare_for_next_control_step()
        try:
            self._physics.step(self._n_sub_steps)
            divergent = False
        except composer_environment.control.PhysicsError as error:
            if self._raise_exception_on_physics_error:
                raise
            composer_environment.logging.warning(error)
            divergent = True
        self._advance_observation_schedule()
        self._hooks.after_step(self._physics_proxy, self._random_state)
        self._observation_updater.update()
        if divergent:
            reward, discount, terminating = 0.0, 0.0, True
        else:
            reward = self._task.get_reward(self._physics_proxy)
            discount = self._task.get_discount(self._physics_proxy)
            terminating = (
                self._task.should_terminate_episode(self._physics_proxy) or self._physics.time() >= self._time_limit
            )
        observation = self._observation_updater.get_observation()
        if terminating:
            self._reset_next_step = True
            return dm_env.TimeStep(dm_env.StepType.LAST, reward, discount, observation)
        return dm_env.TimeStep(dm_env.StepType.MID, reward, discount, observation)


def make_composer_env(
    assets: Sequence,
    task_config: TaskConfig,
    hand_physics: HandPhysics,
    object_physics: ObjectPhysics,
    camera: EgocentricCameraSpec,
    table_friction: tuple[float, float, float],
    solver: ContactSolver,
    seed: int | None,
    reward_fn: Callable[[StepQuantities], float] | None = None,
) -> composer.Environment:
    """A ``composer.Environment`` of ``GraspTask`` that never recompiles its MJCF at reset.

    The time limit sits half a control step before ``episode_steps`` control steps, so that float round-off
    in the physics clock cannot add or drop a step.
    """
    task = GraspTask(
        assets=assets,
        config=task_config,
        hand_physics=hand_physics,
        object_physics=object_physics,
        camera=camera,
        table_friction=table_friction,
        solver=solver,
        reward_fn=reward_fn,
    )
    return GraspEnvironment(
        task,
        time_limit=(task_config.episode_steps - 0.5) * task_config.control_timestep,
        random_state=seed,
        strip_singleton_obs_buffer_dim=True,
        recompile_mjcf_every_episode=False,
        raise_exception_on_physics_error=False,
    )
