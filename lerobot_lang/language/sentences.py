"""Task specs and LanguagePolicies-style command sentences (seed-systems-facts §1.7).

A scene is a ``list[ObjectSpec]``; targets are indices into it. Clutter objects (kinds other than
"cup" and "bowl") are never targeted or described. Objects are described minimally, as in LP's
``voice.py``: no adjective if the target is the only object of its kind, otherwise a random unique
single attribute, else a unique pair, else all three (word order size, shape, colour, as in LP).
Push uses the same rule: its noun ("cup"/"bowl") already separates the two kinds.

All randomness comes from the ``numpy.random.Generator`` passed in, so a seed fixes a sentence.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from itertools import combinations

from .catalog import ObjectSpec
from .vocab import (
    ACTIONS,
    AMOUNTS,
    ATTRIBUTES,
    HELDOUT_WORDS,
    INTERJECTION_TEMPLATES,
    TEMPLATES,
    TRAIN_SYNONYMS,
)

VOCABULARIES = ("train", "heldout")
FEATURE_CODES = {"color": "C", "size": "S", "shape": "F"}  # LP's per-feature breakdown (F = form)
_WORD_ORDER = ("size", "shape", "color")
_TARGET_KINDS = {"pick": ("cup",), "pick_pour": ("cup",), "pour": ("bowl",), "push": ("cup", "bowl")}


@dataclass
class TaskSpec:
    """What to do and to which objects; ``features`` records the description attributes used.

    ``target_index`` is the cup (pick, pick_pour), the bowl (pour) or the pushed object (push);
    ``bowl_index`` is pick_pour's bowl. ``features`` maps "target" (and "bowl" for pick_pour) to an
    LP feature code ("None", "C", "S", "F", "C+S", "C+F", "S+F", "C+S+F").
    """

    action: str
    target_index: int
    bowl_index: int | None = None
    amount: str | None = None
    target: dict = field(default_factory=dict)
    bowl: dict | None = None
    features: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> TaskSpec:
        return cls(**{**data, "features": dict(data.get("features") or {})})


def features_code(attributes) -> str:
    """LP feature code of a set of description attributes, e.g. {"size", "color"} -> "C+S"."""
    return "+".join(FEATURE_CODES[a] for a in ATTRIBUTES if a in attributes) or "None"


def attributes_from_code(code: str) -> tuple[str, ...]:
    """Inverse of ``features_code``."""
    letters = set() if code == "None" else set(code.split("+"))
    return tuple(a for a in ATTRIBUTES if FEATURE_CODES[a] in letters)


def minimal_attributes(scene: list[ObjectSpec], index: int, rng) -> tuple[str, ...]:
    """A random smallest set of attributes that singles out ``scene[index]`` among objects of its kind."""
    target = scene[index]
    others = [o for i, o in enumerate(scene) if i != index and o.kind == target.kind]
    available = [a for a in ATTRIBUTES if getattr(target, a) is not None]
    for rank in range(len(available) + 1):
        unique = [
            combo
            for combo in combinations(available, rank)
            if not any(all(getattr(o, a) == getattr(target, a) for a in combo) for o in others)
        ]
        if unique:
            return unique[int(rng.integers(len(unique)))]
    raise ValueError(f"object {index} ({target.name}) cannot be told apart from another {target.kind}")


def make_spec(action: str, scene: list[ObjectSpec], rng, target_index=None, bowl_index=None, amount=None) -> TaskSpec:
    """Build a TaskSpec, sampling what is not given (pick/pick_pour: a cup; pour: a bowl; push: a cup or
    bowl; pick_pour also a bowl; pour/pick_pour an amount, uniform over little/all)."""
    if action not in ACTIONS:
        raise ValueError(f"unknown action {action!r}; expected one of {ACTIONS}")
    target_index = _choose(scene, _TARGET_KINDS[action], rng, target_index, f"{action} target")
    if action == "pick_pour":
        bowl_index = _choose(scene, ("bowl",), rng, bowl_index, "pick_pour bowl")
    elif bowl_index is not None:
        raise ValueError(f"bowl_index is only used by pick_pour, not {action}")
    if action in ("pour", "pick_pour"):
        amount = AMOUNTS[int(rng.integers(len(AMOUNTS)))] if amount is None else amount
        if amount not in AMOUNTS:
            raise ValueError(f"unknown amount {amount!r}; expected one of {AMOUNTS}")
    elif amount is not None:
        raise ValueError(f"amount is only used by pour and pick_pour, not {action}")
    return TaskSpec(
        action=action,
        target_index=target_index,
        bowl_index=bowl_index,
        amount=amount,
        target=scene[target_index].to_dict(),
        bowl=None if bowl_index is None else scene[bowl_index].to_dict(),
    )


def generate_sentence(spec: TaskSpec, scene: list[ObjectSpec], rng, vocabulary: str = "train") -> str:
    """The canonical command for ``spec``; sets ``spec.features`` if empty, else follows it."""
    sentence, used = _compose(spec, scene, rng, vocabulary, TEMPLATES[spec.action], spec.features)
    spec.features = spec.features or used
    return sentence


def subtask_sentences(spec: TaskSpec, scene: list[ObjectSpec], rng, vocabulary: str = "train") -> list[str]:
    """pick_pour -> [pick sentence, pour sentence] (following ``spec.features`` if set); others -> [sentence]."""
    if spec.action != "pick_pour":
        return [generate_sentence(spec, scene, rng, vocabulary)]
    parts = (
        TaskSpec("pick", spec.target_index, target=spec.target, features=_sub(spec.features, "target")),
        TaskSpec("pour", spec.bowl_index, amount=spec.amount, target=spec.bowl, features=_sub(spec.features, "bowl")),
    )
    return [_compose(p, scene, rng, vocabulary, TEMPLATES[p.action], p.features)[0] for p in parts]


def generate_paraphrases(
    spec: TaskSpec, scene: list[ObjectSpec], rng, n: int = 5, vocabulary: str = "train", exclude=()
) -> list[str]:
    """Up to ``n`` distinct sentences for ``spec``, none in ``exclude``; templates, synonyms and the
    (still minimal, still unique) description attributes vary."""
    seen, out = set(exclude), []
    for _ in range(100 * n):
        if len(out) == n:
            break
        sentence, _ = _compose(spec, scene, rng, vocabulary, TEMPLATES[spec.action], {})
        if sentence not in seen:
            seen.add(sentence)
            out.append(sentence)
    return out


def interjection_sentence(new_spec: TaskSpec, scene: list[ObjectSpec], rng, vocabulary: str = "train") -> str:
    """A counter-order for ``new_spec``, e.g. "no, grab the blue cup instead"; fills features like
    ``generate_sentence``."""
    template = INTERJECTION_TEMPLATES[int(rng.integers(len(INTERJECTION_TEMPLATES)))]
    return template.format(command=generate_sentence(new_spec, scene, rng, vocabulary))


def _choose(scene, kinds, rng, index, what) -> int:
    """Validate ``index`` (or sample one) among the scene objects of the given kinds."""
    candidates = [i for i, o in enumerate(scene) if o.kind in kinds]
    if index is None:
        if not candidates:
            raise ValueError(f"the scene has no {' or '.join(kinds)} for the {what}")
        return candidates[int(rng.integers(len(candidates)))]
    if index not in candidates:
        raise ValueError(f"{what} must be a {' or '.join(kinds)}, got index {index}")
    return int(index)


def _sub(features: dict, key: str) -> dict:
    return {"target": features[key]} if key in features else {}


def _word(base: str, rng, vocabulary: str) -> str:
    """A surface word for ``base``: its held-out word in heldout mode, else a random training synonym."""
    if vocabulary not in VOCABULARIES:
        raise ValueError(f"unknown vocabulary {vocabulary!r}; expected one of {VOCABULARIES}")
    if vocabulary == "heldout" and base in HELDOUT_WORDS:
        return HELDOUT_WORDS[base]
    synonyms = TRAIN_SYNONYMS[base]
    return synonyms[int(rng.integers(len(synonyms)))]


def _describe(scene, index, rng, vocabulary, code):
    """(noun, adjectives, feature code) for ``scene[index]``; ``code`` (if given) fixes the attributes.

    The minimal-attribute draw happens either way, so a seed gives the same words in both cases.
    """
    obj = scene[index]
    attributes = minimal_attributes(scene, index, rng)
    if code is not None:
        attributes = attributes_from_code(code)
    adjectives = " ".join(_word(getattr(obj, a), rng, vocabulary) for a in _WORD_ORDER if a in attributes)
    return _word(obj.kind, rng, vocabulary), adjectives, features_code(attributes)


def _compose(spec, scene, rng, vocabulary, templates, features):
    """Fill a random template for ``spec``; returns (sentence, features used)."""
    template = templates[int(rng.integers(len(templates)))]
    slots, used = {}, {}
    if spec.action in ("pick", "pick_pour"):
        slots["pick"], _, slots["pick_support"] = _word("pick", rng, vocabulary).partition("_")
        slots["cup"], slots["cup_description"], used["target"] = _describe(
            scene, spec.target_index, rng, vocabulary, features.get("target")
        )
    if spec.action in ("pour", "pick_pour"):
        key, index = ("bowl", spec.bowl_index) if spec.action == "pick_pour" else ("target", spec.target_index)
        slots["pour"] = _word("pour", rng, vocabulary)
        slots["amount"] = _word(spec.amount, rng, vocabulary)
        slots["bowl"], slots["bowl_description"], used[key] = _describe(
            scene, index, rng, vocabulary, features.get(key)
        )
    if spec.action == "push":
        slots["push"] = _word("push", rng, vocabulary)
        slots["object"], slots["object_description"], used["target"] = _describe(
            scene, spec.target_index, rng, vocabulary, features.get("target")
        )
    return " ".join(template.format(**slots).split()), used
