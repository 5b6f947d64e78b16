"""Assemble the composer environment of the grasping task."""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

import dm_env
import mujoco
import numpy as np
from dm_control import composer
from dm_control.composer import environment as composer_environment
from dm_control.composer.observation import updater as composer_updater

from dexvip.sim.arena import ContactSolver
from dexvip.sim.hand import EgocentricCameraSpec, HandPhysics
from dexvip.sim.props import ObjectPhysics
from dexvip.sim.task import GraspTask, SimulationError, TaskConfig


class LatestValueUpdater(composer_updater.Updater):
    """Composer's observation ``Updater`` with a direct path for observables on composer's default schedule.

    When every enabled observable is updated at every physics step with no delay, a buffer of one and no
    aggregator (and buffers strip their singleton dimension, observables are not nested), composer's
    observation at a control step is each observable's value at the last substep. Composer gets there through
    per-observable schedules and deques (``prepare_for_next_control_step`` plans an update, ``update`` pops it
    and inserts a copy, ``get_observation`` reads a copy); this evaluates each observable once, at that
    substep, and hands out that copy (the same observations, tested bit for bit against composer's).
    Any other schedule runs composer's own code (``direct`` is then False).
    """

    def reset(self, physics, random_state):
        super().reset(physics, random_state)
        self.direct = (
            not self._is_nested
            and self._strip_singleton_buffer_dim
            and all(
                e.update_interval == composer_updater.DEFAULT_UPDATE_INTERVAL
                and e.delay == composer_updater.DEFAULT_DELAY
                and e.buffer_size == 1
                and e.observable.aggregator is None
                for e in self._enabled_list
            )
        )
        if self.direct:
            self._callables = [(name, e.observation_callable) for name, e in self._enabled_structure.items()]
            self._latest = super().get_observation()  # what composer inserted at reset
            self._due = None

    def prepare_for_next_control_step(self):
        if not self.direct:
            return super().prepare_for_next_control_step()
        self._due = self._step_counter + self._physics_steps_per_control_step
        return None

    def update(self):
        if not self.direct:
            return super().update()
        self._step_counter += 1
        if self._step_counter == self._due:
            self._latest = {name: np.array(value()) for name, value in self._callables}
        return None

    def get_observation(self):
        if not self.direct:
            return super().get_observation()
        return dict(self._latest)


class GraspEnvironment(composer.Environment):
    """``composer.Environment`` that advances all physics substeps of a control step in one series of MuJoCo calls.

    Composer calls ``physics.step()`` once per substep so that substep hooks can run in between; with 5
    substeps per control step that Python round trip costs about a third of the step. When no entity and
    not the task define a substep hook (``GraspTask`` defines none: its per-step work runs once per control
    step), nothing runs in between, so the substeps are taken in one go. Everything else (hooks, observation
    schedule, time limit, divergence handling) is composer's.

    The substeps are dm_control's "legacy" step (``mj_step2``, ``mj_step`` of the rest, ``mj_step1``, so that
    positions, contacts and sensors match the new state when ``after_step`` reads them) called on MuJoCo
    directly, with MuJoCo's warning counters compared before and after: ``Physics.step`` does the same inside
    a context manager whose Python cost is about 5% of a step.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # Composer compiles in __init__ and again at the first reset; the task changes nothing in the MJCF
        # per episode (``initialize_episode_mjcf`` is a no-op), so the first compilation serves.
        self._mjcf_never_compiled = False
        self._composer_step = self._needs_composer_step()

    def _recompile_physics(self):
        super()._recompile_physics()
        self._mj_model, self._mj_data = self._physics.model.ptr, self._physics.data.ptr
        self._warning_counts = self._mj_data.warning.number  # a view: MuJoCo's counters, one per warning kind

    def add_extra_hook(self, hook_name, hook_callable):
        super().add_extra_hook(hook_name, hook_callable)
        self._composer_step = self._needs_composer_step()

    def set_time_limit_steps(self, control_steps: int) -> None:
        """End episodes after ``control_steps`` control steps instead of the task's ``episode_steps``.

        The evaluation keeps acting after the episode (the stability test's perturbations) while the task, and
        any policy that reads ``task.config.episode_steps``, keeps its episode length. Half a step of margin
        as in ``make_composer_env``.
        """
        self._time_limit = (control_steps - 0.5) * self.control_timestep()

    def _needs_composer_step(self) -> bool:
        """Composer's own step when hooks must run between substeps, or under RK4 (which dm_control steps
        without the legacy split ``_step_physics`` reproduces)."""
        hooks = (self._hooks._before_substep, self._hooks._after_substep)  # noqa: SLF001 - composer internals
        task_hooks = (self._task.before_substep, self._task.after_substep)
        rk4 = self._mj_model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
        return (
            rk4
            or any(h.entity_hooks or h.extra_hooks for h in hooks)
            or not all(composer_environment._callable_is_trivial(h) for h in task_hooks)  # noqa: SLF001
        )

    def _step_physics(self) -> None:
        """Advance all substeps of a control step; ``PhysicsError`` naming MuJoCo's new warnings, as
        ``Physics.step`` raises it."""
        model, data, counts = self._mj_model, self._mj_data, self._warning_counts
        before = counts.tobytes()  # bytes compare in C; numpy's any() costs more than the check needs
        legacy_substeps(model, data, self._n_sub_steps)
        if counts.tobytes() != before:
            names = np.compress(counts > np.frombuffer(before, counts.dtype), list(mujoco.mjtWarning.__members__))
            raise composer_environment.control.PhysicsError(
                f"Physics state is invalid. Warning(s) raised: {', '.join(names)}"
            )

    def _make_observation_updater(self):
        return LatestValueUpdater(
            self._task.observables,
            self._task.physics_steps_per_control_step,
            self._strip_singleton_obs_buffer_dim,
            self._delayed_observation_padding == composer_environment.ObservationPadding.INITIAL_VALUE,
        )

    def step(self, action):
        if not self.begin_direct_step(action):
            return super().step(action)
        return self.finish_direct_step(self.advance_physics())

    # The direct step in three phases, so that a batch of worlds can run its physics phase on several threads
    # (``WorldStepper``); ``step`` runs them in a row.
    def begin_direct_step(self, action) -> bool:
        """Composer's step up to the physics: its ``before_step`` hooks and the observation schedule. False
        (and nothing done) when this step must be composer's own: at an episode's first step after its end,
        with substep hooks, or with observables on another schedule than composer's default."""
        if self._reset_next_step or self._composer_step or not self._observation_updater.direct:
            return False
        self._hooks.before_step(self._physics_proxy, action, self._random_state)
        self._observation_updater.prepare_for_next_control_step()
        return True

    def advance_physics(self) -> bool:
        """The control step's physics substeps; whether they diverged. Only MuJoCo runs here, which releases
        the GIL: safe on a thread of its own while other worlds step theirs."""
        try:
            self._step_physics()
            return False
        except composer_environment.control.PhysicsError as error:
            if self._raise_exception_on_physics_error:
                raise
            composer_environment.logging.warning(error)
            return True

    def finish_direct_step(self, divergent: bool) -> dm_env.TimeStep:
        """Composer's step after the physics: ``after_step`` hooks, reward, discount, termination, observation."""
        for _ in range(self._n_sub_steps - 1):
            self._observation_updater.update()  # composer's count of physics steps; nothing is due yet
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


def legacy_substeps(model: mujoco.MjModel, data: mujoco.MjData, n_sub_steps: int) -> None:
    """One control step of ``n_sub_steps`` physics steps, split as dm_control's legacy step (``mj_step2``, the
    rest, ``mj_step1``): positions, contacts and sensors in ``data`` match the new state."""
    mujoco.mj_step2(model, data)
    if n_sub_steps > 1:
        mujoco.mj_step(model, data, n_sub_steps - 1)
    mujoco.mj_step1(model, data)


def _advance_physics_of(envs: Sequence[GraspEnvironment]) -> list[bool]:
    return [env.advance_physics() for env in envs]


class WorldStepper:
    """Steps a batch of ``GraspEnvironment`` worlds, their physics on ``threads`` threads.

    MuJoCo releases the GIL, so with ``threads`` > 1 the substeps of the worlds on the direct path run in one
    contiguous chunk of worlds per thread, on several cores, while the hooks, observations and rewards stay
    on the calling thread. The worlds share nothing, so the results are those of stepping the worlds one
    after another (tested bit for bit). A thread pool of the standard library: the work is a handful of
    long C calls per step, which is what it is for.
    """

    def __init__(self, threads: int = 1):
        if threads < 1:
            raise ValueError(f"physics threads must be >= 1, got {threads}")
        self.threads = threads
        self._pool = ThreadPoolExecutor(threads, thread_name_prefix="physics") if threads > 1 else None

    def step(self, envs: Sequence[GraspEnvironment], actions: Sequence[np.ndarray]) -> list:
        """Step world ``i`` by ``actions[i]``; each result is the world's ``TimeStep`` or the
        ``SimulationError`` its step raised (an object forced through the table), so that one world's failure
        leaves the others stepped."""
        results: list = [None] * len(envs)
        direct = []
        for i, (env, action) in enumerate(zip(envs, actions)):
            try:
                if env.begin_direct_step(action):
                    direct.append(i)
                else:
                    results[i] = env.step(action)
            except SimulationError as error:
                results[i] = error
        if self._pool is None:
            divergent = _advance_physics_of([envs[i] for i in direct])
        else:
            chunks = [[envs[i] for i in chunk] for chunk in np.array_split(direct, self.threads) if len(chunk)]
            divergent = [flag for flags in self._pool.map(_advance_physics_of, chunks) for flag in flags]
        for i, diverged in zip(direct, divergent):
            try:
                results[i] = envs[i].finish_direct_step(diverged)
            except SimulationError as error:
                results[i] = error
        return results

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()


def make_composer_env(
    assets: Sequence,
    task_config: TaskConfig,
    hand_physics: HandPhysics,
    object_physics: ObjectPhysics,
    camera: EgocentricCameraSpec,
    table_friction: tuple[float, float, float],
    solver: ContactSolver,
    seed: int | None,
    affordance_predictor=None,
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
        affordance_predictor=affordance_predictor,
    )
    return GraspEnvironment(
        task,
        time_limit=(task_config.episode_steps - 0.5) * task_config.control_timestep,
        random_state=seed,
        strip_singleton_obs_buffer_dim=True,
        recompile_mjcf_every_episode=False,
        raise_exception_on_physics_error=False,
    )
