"""Tests for the LanguagePolicies-style sentence generator and parser (lerobot_lang.language)."""

from __future__ import annotations

import json
import re
from itertools import combinations

import numpy as np
import pytest

from lerobot_lang.language import (
    ACTIONS,
    BOWL_COLORS,
    HELDOUT_WORDS,
    SHAPES,
    SIZES,
    TRAIN_SYNONYMS,
    VOCABULARIES,
    ObjectSpec,
    TaskSpec,
    attributes_from_code,
    describe_vocabulary,
    generate_paraphrases,
    generate_sentence,
    interjection_sentence,
    make_spec,
    parse_command,
    sample_lp_objects,
    subtask_sentences,
    tokenize,
)
from lerobot_lang.language.vocab import ATTRIBUTES

N_SCENES = 1000
ADJECTIVES = {
    phrase: (attribute, base)
    for attribute, bases in (("color", BOWL_COLORS), ("size", SIZES), ("shape", SHAPES))
    for base in bases
    for phrase in (*TRAIN_SYNONYMS[base], HELDOUT_WORDS[base])
}
NOUNS = {w: kind for kind in ("cup", "bowl") for w in TRAIN_SYNONYMS[kind]}
# Training amounts hiding a size adjective or a held-out word: "a little", "a small amount", "all of it".
_AMOUNTS = sorted(TRAIN_SYNONYMS["little"] + TRAIN_SYNONYMS["all"], key=len, reverse=True)
TRAIN_AMOUNTS = re.compile(r"\b(%s)\b" % "|".join(_AMOUNTS))


def _strip_train_amounts(sentence: str) -> str:
    return " ".join(TRAIN_AMOUNTS.sub(" ", sentence).split())


def noun_phrases(sentence: str) -> list[tuple[str, dict[str, str]]]:
    """Independent reading of the descriptions: (kind, {attribute: base}) per noun, in order."""
    phrases, adjectives = [], {}
    for word in tokenize(_strip_train_amounts(sentence)):
        if word in ADJECTIVES:
            attribute, base = ADJECTIVES[word]
            adjectives[attribute] = base
        else:
            if word in NOUNS:
                phrases.append((NOUNS[word], adjectives))
            adjectives = {}
    return phrases


def contains(sentence: str, phrase: str) -> bool:
    return f" {phrase} " in f" {sentence} "


def check_parse(sentence, scene, expected, interjection=False):
    """``expected``: a TaskSpec or an (action, target_index, bowl_index, amount) tuple."""
    if isinstance(expected, TaskSpec):
        expected = (expected.action, expected.target_index, expected.bowl_index, expected.amount)
    parsed = parse_command(sentence, scene)
    assert (parsed.action, parsed.target_index, parsed.bowl_index, parsed.amount) == expected, sentence
    assert parsed.is_interjection == interjection, sentence


@pytest.fixture(scope="module")
def cases():
    """(scene, vocabulary, spec, canonical, paraphrases, subtasks, new_spec, interjection) over seeded scenes."""
    rng = np.random.default_rng(1234)
    out = []
    for _ in range(N_SCENES):
        scene = sample_lp_objects(rng)
        for action in ACTIONS:
            for vocabulary in VOCABULARIES:
                spec = make_spec(action, scene, rng)
                canonical = generate_sentence(spec, scene, rng, vocabulary)
                paraphrases = generate_paraphrases(spec, scene, rng, 5, vocabulary, exclude=[canonical])
                subtasks = subtask_sentences(spec, scene, rng, vocabulary)
                new_spec = make_spec(action, scene, rng)
                interjection = interjection_sentence(new_spec, scene, rng, vocabulary)
                out.append((scene, vocabulary, spec, canonical, paraphrases, subtasks, new_spec, interjection))
    return out


def test_parser_recovers_every_generated_sentence(cases):
    for scene, _, spec, canonical, paraphrases, subtasks, new_spec, interjection in cases:
        for sentence in (canonical, *paraphrases):
            check_parse(sentence, scene, spec)
        check_parse(interjection, scene, new_spec, interjection=True)
        if spec.action == "pick_pour":
            check_parse(subtasks[0], scene, ("pick", spec.target_index, None, None))
            check_parse(subtasks[1], scene, ("pour", spec.bowl_index, None, spec.amount))
        else:
            check_parse(subtasks[0], scene, spec)


def test_sentence_format(cases):
    for *_, canonical, paraphrases, subtasks, _, interjection in cases:
        for sentence in (canonical, *paraphrases, *subtasks, interjection):
            assert re.fullmatch(r"(no|wait)(,? wait)?,? [a-z]+( [a-z]+)*|[a-z]+( [a-z]+)*", sentence), sentence


def test_minimal_unique_descriptions_and_features(cases):
    for scene, _, spec, canonical, paraphrases, _, _, _ in cases:
        indices = [spec.target_index] + ([spec.bowl_index] if spec.action == "pick_pour" else [])
        keys = ["target", "bowl"][: len(indices)]
        for sentence in (canonical, *paraphrases):
            phrases = noun_phrases(sentence)
            assert [kind for kind, _ in phrases] == [scene[i].kind for i in indices], sentence
            for key, index, (kind, adjectives) in zip(keys, indices, phrases, strict=True):
                target = scene[index]
                same_kind = [o for o in scene if o.kind == kind]
                assert [o for o in same_kind if all(getattr(o, a) == v for a, v in adjectives.items())] == [target]
                assert all(getattr(target, a) == v for a, v in adjectives.items())
                if kind == "cup":
                    assert bool(adjectives) == (len(same_kind) == 2), sentence
                if len(same_kind) == 1:
                    assert not adjectives, sentence
                assert len(adjectives) == min(len(c) for c in _unique_subsets(target, same_kind)), sentence
                if sentence == canonical:
                    assert set(attributes_from_code(spec.features[key])) == set(adjectives), sentence


def _unique_subsets(target, same_kind):
    """All attribute subsets that single out ``target`` among ``same_kind``."""
    available = [a for a in ATTRIBUTES if getattr(target, a) is not None]
    others = [o for o in same_kind if o is not target]
    return [
        c for r in range(len(available) + 1) for c in combinations(available, r)
        if not any(all(getattr(o, a) == getattr(target, a) for a in c) for o in others)
    ]


def test_heldout_words_only_in_heldout_sentences(cases):
    heldout = set(HELDOUT_WORDS.values())
    for _, vocabulary, _, canonical, paraphrases, subtasks, _, interjection in cases:
        for sentence in (canonical, *paraphrases, *subtasks, interjection):
            stripped = _strip_train_amounts(sentence)
            found = [w for w in heldout if contains(stripped, w)]
            if vocabulary == "heldout":
                assert found, sentence
            else:
                assert not found, sentence


def test_no_dead_synonyms(cases):
    sentences = {"train": [], "heldout": []}
    for _, vocabulary, _, canonical, paraphrases, subtasks, _, interjection in cases:
        sentences[vocabulary] += [canonical, *paraphrases, *subtasks, interjection]
    train_text = " | ".join(sentences["train"])
    heldout_text = " | ".join(sentences["heldout"])
    for base, words in TRAIN_SYNONYMS.items():
        for word in words:
            head, _, particle = word.partition("_")
            pattern = rf"\b{head}\b [a-z ]*\b{particle}\b" if particle else rf"\b{head}\b"
            assert re.search(pattern, train_text), f"{base}: {word!r} is never generated"
    for word in HELDOUT_WORDS.values():
        assert re.search(rf"\b{word}\b", heldout_text), f"held-out {word!r} is never generated"
    words = {w for s in sentences["train"] + sentences["heldout"] for w in tokenize(s)}
    assert words <= set(describe_vocabulary())


@pytest.mark.parametrize("vocabulary", ["train", "heldout"])
def test_every_synonym_is_understood(vocabulary):
    def words(base):
        if vocabulary == "heldout" and base in HELDOUT_WORDS:
            return [HELDOUT_WORDS[base]]
        return list(TRAIN_SYNONYMS[base])

    bowls = [ObjectSpec("bowl", c, s, sh) for c, s, sh in
             [("red", "small", "round"), ("green", "large", "square"), ("blue", "small", "square"),
              ("yellow", "large", "round"), ("pink", "small", "round")]]
    scene = [ObjectSpec("cup", "red"), ObjectSpec("cup", "blue"), ObjectSpec("plate", "gray"), *bowls]
    for i, bowl in enumerate(bowls, start=3):
        for noun in words("bowl"):
            for adjective in words(bowl.color):
                assert parse_command(f"push the {adjective} {noun} to the right", scene).target_index == i
    two = [ObjectSpec("bowl", "red", "small", "round"), ObjectSpec("bowl", "red", "large", "square")]
    for j, bowl in enumerate(two):
        for adjective in words(bowl.size) + words(bowl.shape):
            assert parse_command(f"push the {adjective} bowl to the right", two).target_index == j
    for verb in words("pick"):
        head, _, particle = verb.partition("_")
        for noun in words("cup"):
            for color, index in (("red", 0), ("blue", 1)):
                for adjective in words(color):
                    parsed = parse_command(f"{head} the {adjective} {noun} {particle}".strip(), scene)
                    assert (parsed.action, parsed.target_index) == ("pick", index)
    for verb in words("pour"):
        for amount in ("little", "all"):
            for phrase in words(amount):
                parsed = parse_command(f"{verb} {phrase} into the pink bowl", scene)
                assert (parsed.action, parsed.target_index, parsed.amount) == ("pour", 7, amount)
    for verb in words("push"):
        assert parse_command(f"{verb} the blue cup to the right", scene).action == "push"


def test_amount_size_ambiguities():
    scene = [
        ObjectSpec("cup", "red"),
        ObjectSpec("bowl", "red", "small", "round"),
        ObjectSpec("bowl", "blue", "large", "round"),
    ]
    for sentence, amount in [("transfer a bit into the little bowl", "little"),
                             ("pour a little into the little basin", "little"),
                             ("pour a small amount into the small dish", "little"),
                             ("transfer all into the little bowl", "all"),
                             ("spill all of it into the tiny pot", "all")]:
        parsed = parse_command(sentence, scene)
        assert (parsed.target_index, parsed.amount) == (1, amount), sentence


def test_interjections_parse():
    scene = [ObjectSpec("cup", "red"), ObjectSpec("cup", "blue"), ObjectSpec("bowl", "green", "small", "round"),
             ObjectSpec("bowl", "red", "small", "round")]
    parsed = parse_command("no, take the blue cup up instead", scene)
    assert (parsed.action, parsed.target_index, parsed.is_interjection) == ("pick", 1, True)
    parsed = parse_command("wait, pour some into the green dish instead", scene)
    assert (parsed.action, parsed.target_index, parsed.amount, parsed.is_interjection) == ("pour", 2, "little", True)


def test_parser_errors():
    scene = [
        ObjectSpec("cup", "red"),
        ObjectSpec("bowl", "red", "small", "round"),
        ObjectSpec("bowl", "blue", "small", "round"),
    ]
    with pytest.raises(ValueError, match="pour some into the bowl.*2 objects"):
        parse_command("pour some into the bowl", scene)
    with pytest.raises(ValueError, match="matches nothing"):
        parse_command("pour some into the large bowl", scene)
    with pytest.raises(ValueError, match="no known action.*throw"):
        parse_command("throw the red cup", scene)
    with pytest.raises(ValueError, match="unknown word.*purple"):
        parse_command("pour some into the purple bowl", scene)


def test_clutter_is_ignored():
    rng = np.random.default_rng(7)
    for _ in range(200):
        scene = sample_lp_objects(rng)
        for k in range(2):
            scene.insert(int(rng.integers(len(scene) + 1)), ObjectSpec(("plate", "box")[k], "gray"))
        for action in ACTIONS:
            spec = make_spec(action, scene, rng)
            assert scene[spec.target_index].kind in ("cup", "bowl")
            check_parse(generate_sentence(spec, scene, rng), scene, spec)


def test_paraphrases_distinct(cases):
    for *_, canonical, paraphrases, _, _, _ in cases:
        assert len(set(paraphrases)) == len(paraphrases) == 5
        assert canonical not in paraphrases


def test_spec_round_trip_and_determinism():
    scene = sample_lp_objects(np.random.default_rng(3))
    for action in ACTIONS:
        spec = make_spec(action, scene, np.random.default_rng(5))
        sentence = generate_sentence(spec, scene, np.random.default_rng(9))
        assert TaskSpec.from_dict(json.loads(json.dumps(spec.to_dict()))) == spec
        again = make_spec(action, scene, np.random.default_rng(5))
        assert again == TaskSpec.from_dict({**spec.to_dict(), "features": {}})
        assert generate_sentence(again, scene, np.random.default_rng(9)) == sentence
        assert again.features == spec.features
        # A spec with fixed features reproduces the same sentence from the same seed.
        assert generate_sentence(spec, scene, np.random.default_rng(9)) == sentence


def test_make_spec_validates():
    scene = [ObjectSpec("cup", "red"), ObjectSpec("bowl", "red", "small", "round")]
    with pytest.raises(ValueError):
        make_spec("throw", scene, np.random.default_rng(0))
    with pytest.raises(ValueError):
        make_spec("pick", scene, np.random.default_rng(0), target_index=1)
    with pytest.raises(ValueError):
        make_spec("pour", scene, np.random.default_rng(0), amount="half")
