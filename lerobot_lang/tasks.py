"""Tasks, episode limits and perturbation protocols of ``lang_tabletop``: the one list of each.

Dependency-free (no lerobot, gymnasium or mujoco), so the CLI flags, the builders, the bench and
the env all derive their choices from here without importing the env.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

GYM_ID = "lerobot_lang/LangTabletop-v0"
"""The gymnasium id of the env (registered by ``import lerobot_lang.envs``)."""
TASKS = ("pick", "pour", "pick_pour", "push")
"""The tabletop tasks (``--env.task``, ``build sim --task``); also the sentence actions."""
CONTROL_HZ = 20
"""Control rate of the sim and fps of its datasets (LanguagePolicies' scene runs at 20 Hz)."""
MAX_EPISODE_STEPS = {"pick": 200, "pour": 200, "pick_pour": 360, "push": 200}
"""Default TimeLimit per task in control steps (and the scripted expert's step budget)."""
BENCH_TASKS = ("pick", "pour", "pick_pour")
"""Tasks LanguagePolicies' metrics score (``bench lp --task``)."""

DISTURBANCE_KINDS = ("move", "knock", "push")
VOCABULARIES = ("train", "heldout")


@dataclass(frozen=True)
class Protocol:
    """Which perturbations an episode uses.

    clutter: number of real 3D distractors (plate, box, ring, dumbbell) added to the scene.
    disturbance: None, "move" (the target object is moved mid-episode), "push" (the target cup is
        pushed 7-10 cm just as the gripper starts to close on it: TFA's disturbance (a), seed 001
        ch. 4) or "knock" (the held cup is taken out of the gripper once lifted and put back on the
        table: TFA's disturbance (b)). A success after the disturbance counts as a recovery.
    illumination: random light colour and direction.
    vocabulary: "train" words or LP's "heldout" test words in the sentence.
    interjection: the command changes to another target mid-episode.
    visual_distractor: a checker-textured box (TFA's "gorilla") crosses the camera view once,
        above the table; it has no collision geometry, so it never touches the task.
    """

    clutter: int = 0
    disturbance: str | None = None
    illumination: bool = False
    vocabulary: str = "train"
    interjection: bool = False
    visual_distractor: bool = False

    def __post_init__(self):
        if not isinstance(self.clutter, int) or not 0 <= self.clutter <= 8:
            raise ValueError(f"protocol clutter must be an integer in 0..8, got {self.clutter!r}")
        if self.disturbance not in (None, *DISTURBANCE_KINDS):
            raise ValueError(f"protocol disturbance must be one of {DISTURBANCE_KINDS}, got {self.disturbance!r}")
        if self.vocabulary not in VOCABULARIES:
            raise ValueError(f"protocol vocabulary must be one of {VOCABULARIES}, got {self.vocabulary!r}")

    def to_dict(self) -> dict:
        return asdict(self)

    @property
    def names(self) -> list[str]:
        """The switched-on protocols, for dataset cards and file names."""
        out = []
        if self.clutter:
            out.append(f"clutter={self.clutter}")
        if self.disturbance:
            out.append(f"disturbance={self.disturbance}")
        if self.illumination:
            out.append("illumination")
        if self.vocabulary != "train":
            out.append(f"vocabulary={self.vocabulary}")
        if self.interjection:
            out.append("interjection")
        if self.visual_distractor:
            out.append("visual_distractor")
        return out


def parse_protocols(items: list[str] | None) -> Protocol:
    """Parse CLI items such as ``["clutter=3", "disturbance=move", "illumination", "vocabulary=heldout"]``.

    A bare name switches a boolean on (``illumination``, ``interjection``, ``visual_distractor``); ``clutter`` alone means 2
    distractors and ``disturbance`` alone means ``move``.
    """
    known = {f.name for f in fields(Protocol)}
    values: dict = {}
    for item in items or []:
        name, _, value = item.partition("=")
        name = name.strip()
        if name not in known:
            raise ValueError(f"unknown protocol {name!r}; known protocols: {sorted(known)}")
        if name == "clutter":
            try:
                values[name] = int(value) if value else 2
            except ValueError:
                raise ValueError(f"protocol clutter needs an integer, got {value!r}") from None
        elif name == "disturbance":
            values[name] = value or "move"
        elif name == "vocabulary":
            values[name] = value
        else:
            if value not in ("", "1", "true", "on"):
                raise ValueError(f"protocol {name} is a switch; write just {name!r}")
            values[name] = True
    return Protocol(**values)


# ---------------------------------------------------------------- bench presets

BENCH_PROTOCOLS: dict[str, dict] = {
    "benign": {},
    "heldout": {"vocabulary": "heldout"},
    "illumination": {"illumination": True},
    "disturbance": {"disturbance": "move"},
    "interjection": {"interjection": True},
    "clutter": {"clutter": 2},
    "push": {"disturbance": "push"},
    "visual_distractor": {"visual_distractor": True},
}
"""``bench`` protocol presets: name -> the :class:`Protocol` fields it switches on."""
DEFAULT_BENCH_PROTOCOLS = ("benign", "heldout", "illumination", "disturbance", "interjection")


def bench_protocol(name: str) -> Protocol:
    """The :class:`Protocol` of a bench preset."""
    return Protocol(**BENCH_PROTOCOLS[name])


def env_args(name: str) -> list[str]:
    """The ``lerobot-eval`` flags of a bench preset, e.g. ``["--env.clutter=2"]``."""
    return [f"--env.{key}={str(value).lower() if isinstance(value, bool) else value}"
            for key, value in BENCH_PROTOCOLS[name].items()]
