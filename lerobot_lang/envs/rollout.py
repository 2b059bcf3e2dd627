"""One scripted-expert episode in ``lang_tabletop``, recorded as an ``EpisodeRecord``."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from lerobot_lang.envs.episode import (
    ACTOR_EXPERT,
    ACTOR_FEATURE,
    ACTOR_POLICY,
    EpisodeRecord,
    Interjection,
    Subtask,
    to_jsonable,
)
from lerobot_lang.envs.expert import ExpertController, IKFailure
from lerobot_lang.envs.tabletop import LangTabletopEnv
from lerobot_lang.language import (
    generate_paraphrases,
    generate_sentence,
    subtask_sentences,
)
from lerobot_lang.tasks import MAX_EPISODE_STEPS, Protocol

N_PARAPHRASES = 5


Learner = Callable[[dict, str], np.ndarray]
"""A DAgger learner: ``learner(frame, sentence) -> (7,) action`` for one recorded frame (the dataset's
``observation.*`` arrays of this step) and the command in force; ``learner.reset()`` starts an episode."""


def collect_episode(task: str, seed: int, camera_size=(128, 128), protocol: Protocol | None = None,
                    cameras=("top",), expert_noise: float = 0.0, learner: Learner | None = None,
                    beta: float = 1.0) -> EpisodeRecord:
    """Run the expert on the scene of ``seed``; deterministic for a seed. ``record.success`` says if it worked.

    ``expert_noise`` > 0 makes it a DART demo (Laskey et al. 2017): the env executes the expert's
    action plus N(0, expert_noise²) rad on each arm joint (the gripper is left clean), and the frame's
    ``action`` label is the expert's clean action at the state the noise led to (the expert replans
    from the measured joints when they drift too far, ``ExpertController(replan_on_drift=True)``).

    With a ``learner`` it is a DAgger rollout (Ross et al. 2011): at each step the expert acts with
    probability ``beta`` and the learner otherwise (the learner is asked at every step, so that its
    own state follows the episode, and its command is executed where it acts); every frame's label is still the expert's action
    at the visited state (replanned from the measured joints as for DART), and the
    :data:`ACTOR_FEATURE` column says who acted. ``record.success`` is then the env's success alone:
    a rollout the expert could not finish (an IK failure from a state the learner led to) keeps the
    frames labelled so far.
    """
    env = LangTabletopEnv(task, camera_size=camera_size, cameras=cameras, protocol=protocol, terminate_on_success=False)
    try:
        obs, info = env.reset(seed=seed)
        first_spec, first_sentence = env.task_spec, env.task_description
        frames = {"observation.state": [], "action": [], "observation.objects": [], ACTOR_FEATURE: []}
        frames.update({f"observation.images.{c}": [] for c in cameras})
        phases: list[str] = []
        noise, mixing = np.random.default_rng([seed, 11]), np.random.default_rng([seed, 13])
        if learner is not None:
            learner.reset()
        try:
            expert = ExpertController(env, replan_on_drift=expert_noise > 0 or learner is not None)
            while not expert.done and len(phases) < MAX_EPISODE_STEPS[task]:
                action, phase, _ = expert.act()
                actor = ACTOR_EXPERT if learner is None or mixing.random() < beta else ACTOR_POLICY
                _append_frame(frames, obs, action, cameras, actor)
                phases.append(phase)
                # the learner sees every frame, also where the expert acts: FCVN's frame pair, an action
                # chunk's queue and a recurrent state must follow the episode step by step
                proposal = None if learner is None else learner(_last_frame(frames, cameras), env.task_description)
                executed = dart_action(action, expert_noise, noise) if actor == ACTOR_EXPERT else proposal
                obs, _, terminated, _, info = env.step(executed)
                if terminated:
                    break
            failure = None
        except IKFailure as err:
            failure = str(err)
        rng = np.random.default_rng([seed, 7])
        record = EpisodeRecord(
            frames={k: np.stack(v) if v else np.zeros((0,)) for k, v in frames.items()},
            task=first_sentence,
            spec=_spec_dict(env, first_spec),
            task_aug=generate_paraphrases(first_spec, env.scene, rng, n=N_PARAPHRASES,
                                          vocabulary=env.protocol.vocabulary, exclude=[first_sentence]),
            subtasks=_subtasks(env, phases, first_spec, first_sentence, rng),
            interjections=[Interjection(frame=t, text=text) for t, text, _ in env.interjections],
            success=(failure is None or learner is not None) and bool(info["is_success"]) and len(phases) > 0,
            info={k: to_jsonable(v) for k, v in info.items()} | {
                "replans": getattr(locals().get("expert"), "replans", 0), "failure": failure, "seed": seed,
            } | ({"expert_noise": expert_noise} if expert_noise > 0 else {})
              | ({"beta": beta, "policy_steps": int(np.sum(frames[ACTOR_FEATURE]))} if learner is not None else {}),
        )
        return record
    finally:
        env.close()


def dart_action(action: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """The executed action of a DART demo: ``action`` with N(0, sigma²) rad added to the six arm joints."""
    if sigma <= 0:
        return action
    executed = np.array(action, dtype=np.float32, copy=True)
    executed[:6] += rng.normal(0.0, sigma, 6).astype(np.float32)
    return executed


def _append_frame(frames: dict, obs: dict, action: np.ndarray, cameras, actor: int) -> None:
    frames["observation.state"].append(obs["agent_pos"])
    frames["action"].append(np.asarray(action, dtype=np.float32))
    frames["observation.objects"].append(obs["objects"])
    frames[ACTOR_FEATURE].append(np.array([actor], dtype=np.int64))
    for c in cameras:
        frames[f"observation.images.{c}"].append(obs["pixels"][c])


def _last_frame(frames: dict, cameras) -> dict:
    """The observations just appended, keyed as the dataset's features (what a learner reads)."""
    keys = ["observation.state", "observation.objects", *(f"observation.images.{c}" for c in cameras)]
    return {k: frames[k][-1] for k in keys}


def _phase_sentences(env: LangTabletopEnv, spec, sentence: str, rng) -> dict[str, str]:
    """The instruction of each LP phase under ``spec`` (pick_pour has one per phase)."""
    if env.task == "pick_pour":
        pick, pour = subtask_sentences(spec, env.scene, rng, env.protocol.vocabulary)
        return {"pick": pick, "pour": pour}
    return {"pick": sentence, "pour": sentence, "push": sentence}


def _subtasks(env: LangTabletopEnv, phases: list[str], first_spec, first_sentence: str, rng) -> list[Subtask]:
    """One ``subtask`` row per run of the same LP phase and command; an interjection starts a new row."""
    timeline = [(0, _phase_sentences(env, first_spec, first_sentence, rng))]
    for frame, _, spec in env.interjections:
        timeline.append((frame, _phase_sentences(env, spec, generate_sentence(spec, env.scene, rng, env.protocol.vocabulary), rng)))
    out: list[Subtask] = []
    for t, phase in enumerate(phases):
        text = next(s for start, s in reversed(timeline) if start <= t)[phase]
        if out and out[-1].text == text and out[-1].end == t:
            out[-1].end = t + 1
        else:
            out.append(Subtask(start=t, end=t + 1, text=text))
    return out


def _spec_dict(env: LangTabletopEnv, first_spec) -> dict:
    spec = first_spec.to_dict()
    spec["cup_index"] = int(env.cup_index) if env.task_spec is first_spec else None
    spec["scene"] = [o.to_dict() | {"xy": [round(float(v), 4) for v in env.start_xy[k]]}
                     for k, o in enumerate(env.scene)]
    spec["protocol"] = env.protocol.to_dict()
    if env.task_spec is not first_spec:
        spec["final"] = env.task_spec.to_dict()
    return spec

