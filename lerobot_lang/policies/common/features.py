"""What a policy reads from any LeRobot dataset: its camera, whether state and action share joints, the detections.

Every LeRobot dataset has >= 1 camera, ``observation.state``, ``action`` and ``task``; only datasets
built by lerobot-lang (or run through a detector) have ``observation.objects``. The helpers here let
the image policies work from the first four alone and give the detection policies one clear error:

* :func:`pick_camera`: the camera a single-camera policy reads, chosen as lerobot's policies choose
  theirs: from the config's image features (``config.image_features``, the dataset's order), the
  first one that is not a training-only ASOR stream (``<cam>_asor_*``, :func:`is_asor_stream`),
  unless a config field names one;
* :func:`resolve_shared_range`: whether ``observation.state`` and ``action`` share one min-max range
  (LanguagePolicies' rule), decided from the dataset's feature names (same names in the same order)
  and kept in the config (``shared_state_action_range``, saved in config.json);
* :class:`ResidualActionFields`: with a residual action head, which action dims are still predicted as the
  command itself (a gripper's open / close), from the action's names as lerobot's relative actions do;
* :func:`missing_detections_message`: the one-line error of a policy that needs ``observation.objects``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from lerobot.utils.constants import ACTION, OBS_STATE

from .constants import N_DETECTIONS, OBJECT_ROW_FIELDS, OBJECTS_SHAPE, OBS_OBJECTS

ASOR_STREAM_MARK = "_asor_"
"""``lerobot-lang augment asor-clutter`` names its streams ``<camera>_asor_{da,e,ea,eac}``."""
ASOR_TARGET = "observation.asor_target"
"""int64 (2,) ``[object label, colour label]`` of the pasted target, written by ``augment asor-clutter``."""
POLICIES_WITHOUT_DETECTIONS = "fcvn --policy.conditioning=language, vaegan_mdn, tfa, asor_ia, asor_ea, rvlnbert"


def is_asor_stream(key: str) -> bool:
    """True for ASOR's training-only clutter streams, which are never "the camera"."""
    return ASOR_STREAM_MARK in key


def pick_camera(image_features: Iterable[str], requested: str | None = None) -> str | None:
    """``requested`` if given (the caller checks it is an input), else the first camera that is not an
    ASOR stream, else None (no camera)."""
    if requested:
        return requested
    return next((key for key in image_features if not is_asor_stream(key)), None)


def feature_names(feature: Mapping[str, Any] | None) -> list[str] | None:
    """A dataset feature's ``names`` as a flat list (lerobot allows a list or a dict of lists), or None."""
    names = None if feature is None else feature.get("names")
    if isinstance(names, Mapping):
        names = [name for group in names.values() for name in (group if isinstance(group, list | tuple) else [group])]
    return None if names is None else [str(name) for name in names]


def same_joint_names(dataset_features: Mapping[str, Mapping[str, Any]]) -> bool | None:
    """Whether ``observation.state`` and ``action`` name the same joints in the same order; None if a
    name list is missing."""
    state, action = feature_names(dataset_features.get(OBS_STATE)), feature_names(dataset_features.get(ACTION))
    if state is None or action is None:
        return None
    return state == action


def resolve_shared_range(config: Any, dataset_features: Mapping[str, Mapping[str, Any]] | None = None) -> bool:
    """``config.shared_state_action_range``, deciding it first when it is None.

    With the dataset's features (``dataset_meta.features``, lerobot's ``set_dataset_feature_metadata``
    hook) the names decide: one shared range only when state and action name the same joints in the
    same order. Without names (a config built by hand, a dataset without ``names``) the sizes decide:
    shared when state and action have the same shape.
    """
    if config.shared_state_action_range is None:
        shared = same_joint_names(dataset_features) if dataset_features is not None else None
        if shared is None:
            state = config.input_features.get(OBS_STATE)
            action = config.output_features.get(ACTION)
            shared = state is not None and action is not None and tuple(state.shape) == tuple(action.shape)
        config.shared_state_action_range = bool(shared)
    return config.shared_state_action_range


@dataclass
class ResidualActionFields:
    """The fields every policy with a residual action head shares (FCVN, rvlnbert, the VAE-GAN family),
    mixed into their configs; each config keeps its own ``residual_action`` switch."""

    residual_exclude_joints: list[str] = field(default_factory=list)
    """With ``residual_action``: action dims whose name contains one of these stay absolute (predicted as the
    command itself), lerobot's ``relative_exclude_joints`` rule, e.g. ``["gripper"]`` for a gripper's
    open / close jump. Empty by default: in the one memorise run with ``["gripper"]`` FCVN fitted the
    arm worse (RESULTS.md, issue 15 memorise)."""
    action_feature_names: list[str] | None = None
    """The dataset's action names, filled by lerobot's ``make_policy`` (saved in config.json); None: every
    dim is residual."""

    def residual_mask(self, action_dim: int) -> list[float]:
        """Per action dim, 1.0 where a residual head adds the current joint value, 0.0 where it predicts
        the command itself: lerobot's rule for relative actions (``RelativeActionsProcessorStep``): a dim
        whose name contains one of ``residual_exclude_joints`` (case-insensitive) stays absolute; without
        names every dim is residual."""
        tokens = [str(token).lower() for token in self.residual_exclude_joints if token]
        names = [str(name).lower() for name in (self.action_feature_names or [])][:action_dim]
        mask = [0.0 if any(token in name for token in tokens) else 1.0 for name in names]
        return mask + [1.0] * (action_dim - len(mask))


@dataclass
class ActionChunkFields:
    """ACT's action chunks (Zhao et al. 2023), our addition to FCVN, rvlnbert and the VAE-GAN family
    (not their papers'), mixed into their configs; :class:`~lerobot_lang.policies.common.chunks.ChunkExecutor`
    runs them."""

    chunk_size: int = 1
    """The head predicts the next ``chunk_size`` commands from each step's input, trained on lerobot's
    action window (``action_delta_indices``; steps past an episode's end are masked out of the loss).
    With ``residual_action`` each is a change from the current joints q_t. 1: the paper's single next
    command."""
    n_action_steps: int = 1
    """Commands of each predicted chunk executed before the next prediction (1 ≤ n ≤ ``chunk_size``);
    the observations are still read every step (FCVN's frame features, rvlnbert's state token)."""
    temporal_ensemble_coeff: float | None = None
    """ACT's temporal ensembling (Algorithm 2; lerobot's ``ACTTemporalEnsembler``): a new chunk every
    step, and each command the weighted mean of every chunk's prediction for that step, weights
    exp(-coeff·i) with i = 0 the oldest (ACT: 0.01). Needs ``n_action_steps`` = 1. None: off."""

    def check_action_chunks(self) -> None:
        if not 1 <= self.n_action_steps <= self.chunk_size:
            raise ValueError(f"need 1 <= n_action_steps <= chunk_size, got {self.n_action_steps} and {self.chunk_size}")
        if self.temporal_ensemble_coeff is not None and self.n_action_steps != 1:
            raise ValueError("temporal_ensemble_coeff predicts a chunk every step: it needs n_action_steps=1, "
                             f"got {self.n_action_steps}")


INFERENCE_MEMORIES = ("window", "carry")
"""How a recurrent policy's state reaches step t at inference (rvlnbert, the VAE-GAN family's LSTM):
``window`` reruns the recurrence over the last training-window of observations from the initial
state each step (what truncated-BPTT training shows the model); ``carry`` carries it over the
episode (the papers')."""


def check_inference_memory(value: str) -> None:
    if value not in INFERENCE_MEMORIES:
        raise ValueError(f"inference_memory must be one of {INFERENCE_MEMORIES}, got {value!r}")


def missing_detections_message(what: str) -> str:
    """One line: ``what`` (e.g. "languagepolicies") needs ``observation.objects``, its layout, how to make it."""
    fields = ", ".join(OBJECT_ROW_FIELDS)
    return (f"{what} needs the detections feature {OBS_OBJECTS!r}, which this dataset does not have: "
            f"LanguagePolicies' {N_DETECTIONS} detection rows [{fields}] (boxes in [0, 1] image units), "
            f"stored as float32[{OBJECTS_SHAPE[0]}] named row{{i}}.{{field}} (row0.class_id ... "
            f"row{N_DETECTIONS - 1}.xmax). lerobot-lang's builders write it (lerobot-lang build sim, "
            "lerobot-lang build languagepolicies); for other data a detector must produce it. "
            f"These types train without detections: {POLICIES_WITHOUT_DETECTIONS}.")
