"""The evaluation protocol and its episodes (Sec. 4, Supp. E.2; constants in ``conf/eval``, metric definitions
in :mod:`dexvip.evaluation.metrics`): ``episodes_per_object`` episodes per object at yaws evenly spaced over [0°, 180°]
(both ends included). Each episode is the training episode (``env.episode_steps`` steps, on which Success,
Functionality, Posture, lift and reward are measured) followed by the stability test: ``perturbation_force`` N
on the object along ±x, ±y, ±z in turn, ``perturbation_steps`` steps each, while the policy keeps acting. Bad
input to the evaluation is an :class:`EvaluationError`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np
from omegaconf import DictConfig

from dexvip.errors import UserError
from dexvip.evaluation.metrics import Protocol


class EvaluationError(UserError):
    """Bad input to the evaluation (missing object, bad setting); the message is one line."""


def evaluation_protocol(cfg: DictConfig, eval_cfg: Any, stability: bool) -> Protocol:
    """The protocol of ``eval_cfg``'s constants on the episodes of the run ``cfg``, with or without the stability
    test; bad constants raise a one-line :class:`EvaluationError`."""
    try:
        return Protocol.from_config(eval_cfg, cfg.env.episode_steps, stability)
    except ValueError as error:
        raise EvaluationError(str(error)) from None


def run_object_names(cfg: DictConfig) -> tuple[str, ...]:
    """The names of the run's object set, in the order an episode's object index counts them."""
    from dexvip.sim.world import load_assets

    return tuple(asset.name for asset in load_assets(cfg.objects))


@dataclasses.dataclass(frozen=True)
class EpisodeSpec:
    """One evaluation episode: object (index into the run's object set, and name), its number, yaw (rad)."""

    object_index: int
    object_name: str
    episode: int
    yaw: float
    record: bool = False


def episode_schedule(
    object_names: Sequence[str], episodes_per_object: int, selected: Sequence[str] = (), record_per_object: int = 0,
    held_out: bool = False,
) -> list[EpisodeSpec]:
    """``episodes_per_object`` episodes per object (all of ``object_names``, or the ``selected`` ones) at yaws
    evenly spaced over [0, π] (0 alone for one episode); ``held_out``: at the midpoints of ``episodes_per_object``
    equal intervals of [0, π] instead, the validation yaws of checkpoint selection."""
    if episodes_per_object < 1:
        raise EvaluationError(f"episodes_per_object={episodes_per_object}: at least one episode per object")
    unknown = [name for name in selected if name not in object_names]
    if unknown:
        raise EvaluationError(
            f"object '{unknown[0]}' is not in the run's object set ({', '.join(object_names)})"
        )
    if held_out:
        yaws = (np.arange(episodes_per_object) + 0.5) * np.pi / episodes_per_object
    else:
        yaws = np.linspace(0.0, np.pi, episodes_per_object) if episodes_per_object > 1 else np.zeros(1)
    return [
        EpisodeSpec(index, name, k, float(yaw), record=k < record_per_object)
        for index, name in enumerate(object_names)
        if not selected or name in selected
        for k, yaw in enumerate(yaws)
    ]
