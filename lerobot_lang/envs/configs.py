"""``--env.type=lang_tabletop`` for lerobot-train / lerobot-eval."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_IMAGES, OBS_STATE

from lerobot_lang.policies.common.constants import OBJECTS_SHAPE, OBS_OBJECTS
from lerobot_lang.tasks import GYM_ID, MAX_EPISODE_STEPS, TASKS, Protocol


@EnvConfig.register_subclass("lang_tabletop")
@dataclass
class LangTabletopEnvConfig(EnvConfig):
    """MuJoCo tabletop with LanguagePolicies' cups and bowls and one sentence per episode.

    Example: ``lerobot-eval --env.type=lang_tabletop --env.task=pick --env.clutter=2 ...``
    """

    task: str | None = "pick"
    """pick | pour | pick_pour | push."""
    fps: int = 20
    """Control rate (Hz); the sim and the datasets run at 20 Hz."""
    episode_length: int | None = None
    """TimeLimit in control steps; None uses the task's default (200, or 360 for pick_pour)."""
    observation_height: int = 128
    """Camera image height (pixels)."""
    observation_width: int = 128
    """Camera image width (pixels)."""
    front_camera: bool = False
    """Also render the oblique ``front`` camera as ``observation.images.front``."""
    clutter: int = 0
    """Protocol: number of real 3D distractors (plate, box, ring, dumbbell)."""
    disturbance: str | None = None
    """Protocol: None, "move" (the target jumps mid-episode), "push" (the target cup is pushed away as the
    gripper starts to close: TFA's disturbance (a)) or "knock" (the held cup is taken from the gripper
    and put back on the table: TFA's disturbance (b))."""
    illumination: bool = False
    """Protocol: random light colour and direction."""
    vocabulary: str = "train"
    """Protocol: "train" words or LP's "heldout" test words."""
    interjection: bool = False
    """Protocol: the command changes to another target mid-episode."""
    visual_distractor: bool = False
    """Protocol: a textured box (TFA's "gorilla") crosses the view once without touching anything."""
    terminate_on_success: bool = True
    """End the episode at the first successful step."""
    subtask_commands: bool = False
    """pick_pour only: give LP's two commands in turn (the pick sentence, then the pour sentence once
    the cup is picked) instead of one combined sentence."""
    record_dir: str | None = None
    """If set, every env process appends one JSON line per seeded episode (infos, joints, TCP path) to
    ``<record_dir>/episodes-<pid>.jsonl``, for LP's metrics (``lerobot_lang.envs.recording``)."""
    record_rollouts: int = 0
    """With ``record_dir``: also save the first N seeded episodes of each env instance whole (camera
    frames, state, detections, the command and the chosen action each step) as
    ``<record_dir>/rollouts/rollout-<seed>.npz``; ``lerobot-lang bench --rrd`` makes .rrd files of them."""
    scene_seeds: list[int] | None = None
    """Replay exact scenes: an episode lerobot-eval seeds with k gets the scene of ``scene_seeds[k % n]``
    (n = its length), e.g. a sim dataset's expert seeds (``info.expert_seed`` of each episode's
    task-spec entry, ``lerobot_lang.sidecar.read_episode_entries``), so that ``--seed=0
    --eval.n_episodes=n`` runs a policy on exactly its training scenes (``benchmarks/memorise_replay.sh``).
    None: the scene of seed k."""
    detector: str = "oracle"
    """Where ``observation.objects`` comes from: "oracle" (the scene's exact rows) or a folder written by
    ``lerobot-lang detect train``, run on the top camera's frame each step (LP from pixels, issue 18)."""
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=dict)

    def __post_init__(self):
        if self.task not in TASKS:
            raise ValueError(f"--env.task must be one of {TASKS}, got {self.task!r}")
        if self.detector != "oracle" and not (Path(self.detector) / "model.safetensors").is_file():
            raise ValueError(f"--env.detector must be 'oracle' or a folder written by lerobot-lang detect train, "
                             f"got {self.detector!r}")
        _ = self.protocol  # validates the protocol fields
        shape = (self.observation_height, self.observation_width, 3)
        self.features = {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(7,)),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(7,)),
            "objects": PolicyFeature(type=FeatureType.STATE, shape=OBJECTS_SHAPE),
            "pixels/top": PolicyFeature(type=FeatureType.VISUAL, shape=shape),
        }
        self.features_map = {ACTION: ACTION, "agent_pos": OBS_STATE, "objects": OBS_OBJECTS,
                             "pixels/top": f"{OBS_IMAGES}.top"}
        if self.front_camera:
            self.features["pixels/front"] = PolicyFeature(type=FeatureType.VISUAL, shape=shape)
            self.features_map["pixels/front"] = f"{OBS_IMAGES}.front"

    @property
    def protocol(self) -> Protocol:
        return Protocol(clutter=self.clutter, disturbance=self.disturbance, illumination=self.illumination,
                        vocabulary=self.vocabulary, interjection=self.interjection,
                        visual_distractor=self.visual_distractor)

    @property
    def package_name(self) -> str:
        return "lerobot_lang.envs"

    @property
    def gym_id(self) -> str:
        return GYM_ID

    @property
    def gym_kwargs(self) -> dict:
        return {
            "task": self.task,
            "camera_size": (self.observation_height, self.observation_width),
            "cameras": ("top", "front") if self.front_camera else ("top",),
            "protocol": self.protocol.to_dict(),
            "terminate_on_success": self.terminate_on_success,
            "record_dir": self.record_dir,
            "subtask_commands": self.subtask_commands,
            "record_rollouts": self.record_rollouts,
            "max_episode_steps": self.episode_length or MAX_EPISODE_STEPS[self.task],
            "scene_seeds": self.scene_seeds,
            "detector": None if self.detector == "oracle" else self.detector,
        }
