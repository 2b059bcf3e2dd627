"""Word tables and sentence templates for LanguagePolicies-style commands (seed-systems-facts §1.7).

Synonym tables are keyed by a *base word*: an object attribute value from ``catalog`` (colour, size,
shape), an object kind ("cup", "bowl"), an action verb ("pick", "pour", "push") or an amount
("little", "all"; LP calls the latter "much"). A verb synonym written ``verb_particle`` (LP's
``pick_up``) puts the particle at the end of the clause: "pick the red cup up".

``TRAIN_SYNONYMS`` is LP's training table plus our push verbs. ``HELDOUT_WORDS`` is LP's test-word
table plus our held-out push verb "move"; cup and bowl nouns have no held-out word.

Templates use the slots ``{pick} {pick_support} {cup_description} {cup}`` (pick),
``{pour} {amount} {bowl_description} {bowl}`` (pour) and
``{push} {object_description} {object}`` (push); the first pick and pour templates are LP's own.
"""

from __future__ import annotations

from lerobot_lang.tasks import TASKS

ACTIONS = TASKS  # a sentence's action is one of the tabletop tasks
AMOUNTS = ("little", "all")
ATTRIBUTES = ("color", "size", "shape")

TRAIN_SYNONYMS: dict[str, tuple[str, ...]] = {
    "round": ("round", "curved"),
    "square": ("square", "rectangular"),
    "small": ("small", "tiny", "smallest", "petite", "meager"),
    "large": ("large", "largest", "big", "biggest", "giant", "grand"),
    "red": ("red", "ruby", "cardinal", "crimson", "maroon", "carmine"),
    "green": ("green", "olive", "jade"),
    "blue": ("blue", "azure", "cobalt", "indigo"),
    "yellow": ("yellow", "amber", "bisque", "blond", "gold", "golden"),
    "pink": ("pink", "salmon", "rose"),
    "cup": ("cup", "container", "grail", "stein"),
    "bowl": ("bowl", "basin", "dish", "pot"),
    "pick": ("pick_up", "gather", "take_up", "grasp", "elevate", "lift", "raise", "lift_up", "grab"),
    "pour": ("pour", "spill", "fill"),
    "push": ("push", "slide", "shove", "nudge"),  # ours, not LP's
    "little": ("a little", "some", "a small amount"),
    "all": ("everything", "all of it", "a lot"),
}

HELDOUT_WORDS: dict[str, str] = {
    "round": "circular",
    "square": "quadrilateral",
    "small": "little",
    "large": "huge",
    "red": "scarlet",
    "green": "emerald",
    "blue": "beryl",
    "yellow": "lemon",
    "pink": "rosy",
    "pick": "collect",
    "pour": "transfer",
    "push": "move",  # ours
    "little": "a bit",
    "all": "all",
}

_CUP = "the {cup_description} {cup} {pick_support}"
_BOWL = "the {bowl_description} {bowl}"
_OBJECT = "the {object_description} {object}"

TEMPLATES: dict[str, tuple[str, ...]] = {
    "pick": (
        "{pick} " + _CUP,
        "please {pick} " + _CUP,
        "could you {pick} " + _CUP,
        "now {pick} " + _CUP,
        "{pick} " + _CUP + " please",
    ),
    "pour": (
        "{pour} {amount} into " + _BOWL,
        "please {pour} {amount} into " + _BOWL,
        "{pour} {amount} in " + _BOWL,
        "could you {pour} {amount} into " + _BOWL,
        "now {pour} {amount} into " + _BOWL,
    ),
    "pick_pour": (
        "{pick} " + _CUP + " and {pour} {amount} into " + _BOWL,
        "{pick} " + _CUP + " and then {pour} {amount} into " + _BOWL,
        "first {pick} " + _CUP + " then {pour} {amount} into " + _BOWL,
        "please {pick} " + _CUP + " and {pour} {amount} in " + _BOWL,
        "{pick} " + _CUP + " then {pour} {amount} into " + _BOWL,
    ),
    "push": (
        "{push} " + _OBJECT + " to the right",
        "{push} " + _OBJECT + " from left to right",
        "please {push} " + _OBJECT + " to the right",
        "could you {push} " + _OBJECT + " from left to right",
        "{push} " + _OBJECT + " to the right side",
    ),
}

# Counter-orders wrap any action sentence; each contains at least one of INTERJECTION_MARKERS.
INTERJECTION_TEMPLATES = (
    "no, {command} instead",
    "wait, {command} instead",
    "no, {command}",
    "wait, {command}",
    "no wait, {command} instead",
)
INTERJECTION_MARKERS = ("no", "wait", "instead")
