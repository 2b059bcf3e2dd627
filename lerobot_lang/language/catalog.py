"""LanguagePolicies' object set (seed-systems-facts §1.1, §1.7) and our extra clutter shapes.

LP has 20 bowls (5 colours x 2 sizes x 2 shapes) with detector class ids 1..20 and 3 cups
(red, green, blue) with class ids 21..23 (cup id + 20). The bowl ids are LP's own
(``utils/voice.py`` ``map_bowls``, facts §1.1): ``id = 1 + 10*[square] + 5*[large] + colour``, colours
in the order yellow, red, green, blue, pink; cups 1 red, 2 green, 3 blue. Class id 0 means "no /
unknown detection", as in LP's detection rows.

:data:`CATALOG_VERSION` names this id map; a dataset records the version it was built with (its
sidecar's ``build.json``) so that data written with an older map is refused, not misread.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

BOWL_COLORS = ("yellow", "red", "green", "blue", "pink")
CUP_COLORS = ("red", "green", "blue")
SIZES = ("small", "large")
SHAPES = ("round", "square")
CLUTTER_KINDS = ("plate", "box", "ring", "dumbbell")

RGBA = {
    "yellow": (0.95, 0.85, 0.10, 1.0),
    "red": (0.85, 0.10, 0.10, 1.0),
    "green": (0.10, 0.70, 0.15, 1.0),
    "blue": (0.10, 0.25, 0.90, 1.0),
    "pink": (0.95, 0.50, 0.75, 1.0),
    "gray": (0.55, 0.55, 0.55, 1.0),
    "white": (0.92, 0.92, 0.90, 1.0),
    "brown": (0.50, 0.33, 0.18, 1.0),
    "black": (0.12, 0.12, 0.12, 1.0),
}
CLUTTER_COLORS = ("gray", "white", "brown", "black")

CATALOG_VERSION = 2
"""The class-id map of this module. 1: ``1 + 10*shape + 2*colour + size`` (lerobot-lang before
2026-12-18, not LP's: 6 of LP's 10 recorded validation targets decode to the wrong colour or size).
2: LP's ``map_bowls`` / ``map_cups``."""


@dataclass(frozen=True)
class ObjectSpec:
    """One object in a scene: what the language and the detector know about it."""

    kind: str  # "bowl" | "cup" | one of CLUTTER_KINDS
    color: str
    size: str | None = None  # bowls only
    shape: str | None = None  # bowls only

    @property
    def class_id(self) -> int:
        """LP detector class id (1..20 bowls, 21..23 cups, 0 for anything else)."""
        if self.kind == "bowl":
            return 1 + 10 * SHAPES.index(self.shape) + 5 * SIZES.index(self.size) + BOWL_COLORS.index(self.color)
        if self.kind == "cup":
            return 21 + CUP_COLORS.index(self.color)
        return 0

    @property
    def name(self) -> str:
        parts = [self.size, self.color, self.shape, self.kind]
        return "_".join(p for p in parts if p)

    def to_dict(self) -> dict:
        return asdict(self)


def all_bowls() -> list[ObjectSpec]:
    """The 20 bowls in class-id order (1..20)."""
    return [ObjectSpec("bowl", c, s, sh) for sh in SHAPES for s in SIZES for c in BOWL_COLORS]


def all_cups() -> list[ObjectSpec]:
    return [ObjectSpec("cup", c) for c in CUP_COLORS]


def object_from_class_id(class_id: int) -> ObjectSpec:
    for obj in all_bowls() + all_cups():
        if obj.class_id == class_id:
            return obj
    raise ValueError(f"no LP object has class id {class_id} (valid: 1..23)")


def sample_lp_objects(rng) -> list[ObjectSpec]:
    """LP's object draw (collect_data.py): 1-2 cups, n_bowls uniform in [n_cups, 4], ids without replacement.

    ``rng`` is a ``numpy.random.Generator``. Cups come first, then bowls.
    """
    n_cups = int(rng.integers(1, 3))
    n_bowls = int(rng.integers(n_cups, 5))
    cups, bowls = all_cups(), all_bowls()
    picked_cups = [cups[i] for i in rng.choice(len(cups), size=n_cups, replace=False)]
    picked_bowls = [bowls[i] for i in rng.choice(len(bowls), size=n_bowls, replace=False)]
    return picked_cups + picked_bowls


CATALOG_BUILDERS = ("sim", "languagepolicies")
"""The builders whose datasets carry catalog class ids (``build.json``'s ``builder``)."""


def catalog_problem(build: dict) -> str | None:
    """Why a dataset's recorded ``catalog_version`` (its ``build.json``, as a dict) cannot be read with
    this catalog, or None. Datasets of other builders (or without a build.json) carry no catalog ids."""
    if build.get("builder") not in CATALOG_BUILDERS:
        return None
    version = build.get("catalog_version", 1)
    if version == CATALOG_VERSION:
        return None
    return (f"built with lerobot-lang's object-id map version {version}, not LanguagePolicies' map_bowls / map_cups "
            f"(version {CATALOG_VERSION}): its detection class ids disagree with its task specs; rebuild it with "
            f"lerobot-lang build")
