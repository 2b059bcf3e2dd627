"""Perturbation protocols of the lang_tabletop env; every switch is off by default."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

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
