"""Parse a command sentence back to its action and target objects in a scene.

Tokenisation follows LP (lower-case, keep ``[a-z ]``; we also read "_" as a space). Tokens are then
grouped greedily into the longest known phrase, which settles the amount/size ambiguities:
"a little" / "a small amount" are amounts while a bare "little" / "small" is a size, and "all of it"
is a training amount while a bare "all" is the held-out one. Every training synonym and held-out
word is understood; any other word raises ``ValueError``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from .catalog import BOWL_COLORS, SHAPES, SIZES, ObjectSpec
from .vocab import (
    AMOUNTS,
    HELDOUT_WORDS,
    INTERJECTION_MARKERS,
    INTERJECTION_TEMPLATES,
    TEMPLATES,
    TRAIN_SYNONYMS,
)

_CATEGORY = {
    **{c: "color" for c in BOWL_COLORS},
    **{s: "size" for s in SIZES},
    **{s: "shape" for s in SHAPES},
    **{k: "noun" for k in ("cup", "bowl")},
    **{v: "verb" for v in ("pick", "pour", "push")},
    **{a: "amount" for a in AMOUNTS},
}
_ACTION_OF_VERBS = {
    frozenset({"pick"}): "pick",
    frozenset({"pour"}): "pour",
    frozenset({"push"}): "push",
    frozenset({"pick", "pour"}): "pick_pour",
}
_OBJECT_KINDS = {"pick": [["cup"]], "pour": [["bowl"]], "pick_pour": [["cup", "bowl"]], "push": [["cup"], ["bowl"]]}


def tokenize(sentence: str) -> list[str]:
    """LP-style tokens: lower-case, "_" -> space, drop everything but ``[a-z ]``, split on spaces."""
    return re.sub(r"[^a-z ]", "", sentence.lower().replace("_", " ")).split()


def _build_lexicon() -> dict[tuple[str, ...], tuple[str, str]]:
    """Phrase (tuple of tokens) -> (category, base word); template words map to ("filler", word)."""
    lexicon = {}
    for template in (*(t for ts in TEMPLATES.values() for t in ts), *INTERJECTION_TEMPLATES):
        for word in tokenize(re.sub(r"\{\w+\}", " ", template)):
            lexicon[(word,)] = ("filler", word)
    words = [(base, w) for base, ws in TRAIN_SYNONYMS.items() for w in ws] + list(HELDOUT_WORDS.items())
    for base, phrase in words:
        head, _, particle = phrase.partition("_")  # "pick_up": the verb is "pick", "up" ends the clause
        lexicon[tuple(tokenize(head))] = (_CATEGORY[base], base)
        if particle:
            lexicon[(particle,)] = ("filler", particle)
    return lexicon


_LEXICON = _build_lexicon()
_MAX_PHRASE = max(len(p) for p in _LEXICON)


@dataclass
class ParsedCommand:
    """A parsed command: ``target_index``/``bowl_index``/``amount`` follow ``TaskSpec``'s meaning."""

    action: str
    target_index: int
    bowl_index: int | None
    amount: str | None
    is_interjection: bool


def describe_vocabulary() -> list[str]:
    """Every word the generator can produce and the parser understands (train and held-out), sorted."""
    return sorted({word for phrase in _LEXICON for word in phrase})


def parse_command(sentence: str, scene: list[ObjectSpec]) -> ParsedCommand:
    """Map a command (any synonym, held-out words included) to its action and target indices in ``scene``."""
    items, unknown = _segment(sentence)
    verbs = {base for category, base in items if category == "verb"}
    action = _ACTION_OF_VERBS.get(frozenset(verbs))
    if action is None:
        raise ValueError(
            f"no known action (pick, pour, pick+pour or push) in {sentence!r}: "
            f"known verbs {sorted(verbs)}, unknown words {unknown}"
        )
    if unknown:
        raise ValueError(f"unknown word(s) {unknown} in {sentence!r}")
    amounts = [base for category, base in items if category == "amount"]
    if len(amounts) != (action in ("pour", "pick_pour")):
        raise ValueError(f"{action} command {sentence!r} has {len(amounts)} amount phrase(s)")
    phrases = _noun_phrases(items, sentence)
    kinds = [kind for kind, _ in phrases]
    if kinds not in _OBJECT_KINDS[action]:
        expected = " or ".join(map(str, _OBJECT_KINDS[action]))
        raise ValueError(f"{action} command {sentence!r} names {kinds or 'no object'}; expected {expected}")
    indices = [_resolve(kind, attributes, scene, sentence) for kind, attributes in phrases]
    return ParsedCommand(
        action=action,
        target_index=indices[0],
        bowl_index=indices[1] if action == "pick_pour" else None,
        amount=amounts[0] if amounts else None,
        is_interjection=any(category == "filler" and base in INTERJECTION_MARKERS for category, base in items),
    )


def _segment(sentence: str) -> tuple[list[tuple[str, str]], list[str]]:
    """Greedy longest-phrase match of the tokens against the lexicon: (known items, unknown words)."""
    tokens, items, unknown, i = tokenize(sentence), [], [], 0
    while i < len(tokens):
        lengths = range(min(_MAX_PHRASE, len(tokens) - i), 0, -1)
        n = next((n for n in lengths if tuple(tokens[i : i + n]) in _LEXICON), 0)
        if n:
            items.append(_LEXICON[tuple(tokens[i : i + n])])
        else:
            unknown.append(tokens[i])
        i += max(n, 1)
    return items, unknown


def _noun_phrases(items, sentence) -> list[tuple[str, list[tuple[str, str]]]]:
    """(kind, [(attribute, value), ...]) for each noun with the adjectives right before it."""
    phrases, adjectives = [], []
    for category, base in (*items, ("end", "")):
        if category in ("color", "size", "shape"):
            adjectives.append((category, base))
            continue
        if category == "noun":
            phrases.append((base, adjectives))
        elif adjectives:
            raise ValueError(f"adjectives {[b for _, b in adjectives]} are not followed by a noun in {sentence!r}")
        adjectives = []
    return phrases


def _resolve(kind, attributes, scene, sentence) -> int:
    """Index of the single ``kind`` object in ``scene`` that has all ``attributes``."""
    matches = [
        i for i, o in enumerate(scene) if o.kind == kind and all(getattr(o, a) == v for a, v in attributes)
    ]
    if len(matches) != 1:
        what = " ".join([v for _, v in attributes] + [kind])
        problem = "nothing" if not matches else f"{len(matches)} objects (indices {matches})"
        raise ValueError(f"'{what}' in {sentence!r} matches {problem} in the scene; need exactly one")
    return matches[0]
