"""``lang_tabletop``: the gymnasium env (LanguagePolicies' scene in MuJoCo, with a sentence per episode).

Observations: ``pixels`` (dict of camera images, uint8 HxWx3), ``agent_pos`` (7: six joints in rad and
the gripper closure 0..1) and ``objects`` (LP's 6 detection rows of 5, flattened to a 1-D
float32[30]: the layout of ``observation.objects``, see :mod:`lerobot_lang.policies.common.constants`).
Action: 7-d absolute joint targets (the commanded next state) at 20 Hz. NaN/inf actions raise
``ValueError``; finite actions outside the joint limits are clipped to them.
"""

from __future__ import annotations

import logging

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from lerobot_lang.envs import scene as sc
from lerobot_lang.envs.recording import EpisodeRecorder
from lerobot_lang.envs.sim import (
    GRASP_CLOSURE,
    JOINT_LIMITS,
    N_DETECTIONS,
    PhysicsUnstable,
    TabletopSim,
)
from lerobot_lang.language import (
    generate_sentence,
    interjection_sentence,
    make_spec,
    subtask_sentences,
)
from lerobot_lang.tasks import CONTROL_HZ, TASKS, Protocol

ENV_FPS = CONTROL_HZ
OBJECTS_SHAPE = (N_DETECTIONS * 5,)  # the detection rows, flat: policies.common.constants.OBJECTS_SHAPE
PUSH_TRIGGER_CLOSURE = 0.1  # commanded gripper closure at which the "push" disturbance fires
PUSH_MAX_RADIUS = 0.94  # m from the base: a pushed cup may land a little beyond LP's 0.9 m, still in reach
PUSH_SUCCESS_DISTANCE = 0.08  # m moved to the right (+x, image right) for push success
PUSH_MAX_DRIFT = 0.5  # |sideways| / rightward motion: the push must head within ~27 deg of "right"
logger = logging.getLogger(__name__)


class LangTabletopEnv(gym.Env):
    """A UR5-like arm on a table with LP's cups and bowls; one language command per episode."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": ENV_FPS}

    def __init__(self, task: str = "pick", camera_size=(128, 128), cameras=("top",), protocol: Protocol | dict | None = None,
                 render_mode: str = "rgb_array", terminate_on_success: bool = True, record_dir: str | None = None,
                 subtask_commands: bool = False, record_rollouts: int = 0, scene_seeds=None, detector: str | None = None):
        if task not in TASKS:
            raise ValueError(f"unknown task {task!r}; choose one of {TASKS}")
        self.task = task
        self.camera_size = tuple(int(v) for v in camera_size)
        self.cameras = tuple(cameras)
        self.protocol = protocol if isinstance(protocol, Protocol) else Protocol(**(protocol or {}))
        self.render_mode = render_mode
        self.terminate_on_success = terminate_on_success
        # LP's evaluation gives a pick_pour task as two commands: the pick sentence, then, once the
        # cup is picked, the pour sentence (facts §1.8 "Sequential").
        self.subtask_commands = subtask_commands and task == "pick_pour"
        # Exact scenes to replay (e.g. a dataset's expert seeds): reset(seed=k) builds scene_seeds[k % n].
        self.scene_seeds = tuple(int(s) for s in scene_seeds) if scene_seeds else None
        # observation.objects: the scene's exact rows, or a trained detector's on the top camera (issue 18)
        self.detector = detector
        self._detector_model = None
        h, w = self.camera_size
        self.observation_space = spaces.Dict({
            "pixels": spaces.Dict({c: spaces.Box(0, 255, (h, w, 3), dtype=np.uint8) for c in self.cameras}),
            "agent_pos": spaces.Box(JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1], dtype=np.float32),
            "objects": spaces.Box(0.0, 23.0, OBJECTS_SHAPE, dtype=np.float32),  # N_DETECTIONS rows of 5, flat
        })
        self.action_space = spaces.Box(JOINT_LIMITS[:, 0].astype(np.float32), JOINT_LIMITS[:, 1].astype(np.float32), dtype=np.float32)
        self.sim: TabletopSim | None = None
        self.recorder = EpisodeRecorder(record_dir, rollouts=record_rollouts) if record_dir else None
        self.task_description = ""
        self.task_spec = None

    # ------------------------------------------------------------------------------ episode setup
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None and self.scene_seeds:
            seed = self.scene_seeds[seed % len(self.scene_seeds)]
        super().reset(seed=seed)
        from lerobot_lang.envs.expert import home_joints

        if self.sim is not None:
            self.sim.close()
        rng = self.np_random
        for _ in range(100):
            layout = sc.sample_layout(rng, self.protocol.clutter, self.protocol.illumination,
                                      self.protocol.visual_distractor)
            candidates = self._candidates(layout)
            if len(candidates) >= (2 if self.protocol.interjection else 1):
                break
        self.sim = TabletopSim(layout, self.camera_size, self.cameras)
        self.t = 0
        self._move_gorilla()
        self.scene = layout.specs
        self.task_spec = make_spec(self.task, self.scene, rng, target_index=int(rng.choice(candidates)))
        self.task_description = generate_sentence(self.task_spec, self.scene, rng, self.protocol.vocabulary)
        if self.subtask_commands:
            self.phase_sentences = subtask_sentences(self.task_spec, self.scene, rng, self.protocol.vocabulary)
            self.task_description = self.phase_sentences[0]
        self.home = home_joints()
        self.sim.set_arm(self.home)
        self.cup_index = self.task_spec.target_index if self.task in ("pick", "pick_pour") else int(rng.choice(self.sim.cup_indices))
        self.t = 0
        self.events: list[tuple[int, str]] = []
        self.interjections: list[tuple[int, str, object]] = []  # (frame, sentence, new TaskSpec)
        self._init_latches()
        if self.task == "pour":
            self._start_with_cup_in_hand()
        self._schedule_events(rng)
        self.start_xy = {k: self.sim.object_pos(k)[:2].copy() for k in range(len(layout.objects))}
        obs = self._observation()
        if self.recorder:
            self.recorder.start(seed, self.task, self.protocol.to_dict(), self.task_description, self._spec_record(), obs)
        return obs, self._info(False, self._balls())

    def _spec_record(self) -> dict:
        """The task spec plus the scene, as the metrics need them."""
        return self.task_spec.to_dict() | {"cup_index": int(self.cup_index), "scene": [o.to_dict() for o in self.scene]}

    def _candidates(self, layout: sc.SceneLayout) -> list[int]:
        """Objects that can be this task's target (for push: only those whose push stays in reach)."""
        from lerobot_lang.envs.expert import push_reachable

        kind = {"pick": "cup", "pick_pour": "cup", "pour": "bowl"}.get(self.task)
        if kind:
            return [o.index for o in layout.objects if o.spec.kind == kind]
        return [o.index for o in layout.objects if o.spec.kind in ("cup", "bowl")
                and push_reachable(o.xy, sc.footprint_radius(o.spec))]

    def _init_latches(self) -> None:
        self.closest_at_grasp: int | None = None
        self.closest_at_drop: int | None = None
        self.drop_xy: np.ndarray | None = None
        self.pick_done = False
        self.physics_unstable = False
        self.disturbed = False  # a disturbance event actually moved an object
        self._last_gripper = self.sim.gripper

    def _start_with_cup_in_hand(self) -> None:
        """``pour`` starts where LP's pick sub-task ends: the cup grasped and lifted."""
        from lerobot_lang.envs.expert import plan_pick

        plan = plan_pick(self.home, 0.0, self.sim.object_pos(self.cup_index)[:2])
        for _, _, a in plan.actions():
            self.sim.step(a)
        self.home = plan.q.copy()
        self.pick_done = True
        if self.sim.held != self.cup_index:
            logger.warning("pour reset: the scripted pick did not grasp the cup")

    def _schedule_events(self, rng: np.random.Generator) -> None:
        """Disturbance and interjection times, as fractions of a typical expert episode."""
        typical = {"pick": 75, "pour": 70, "pick_pour": 150, "push": 80}[self.task]
        if self.protocol.disturbance == "move" or (self.protocol.disturbance and self.task in ("pour", "push")):
            self.events.append((int(typical * rng.uniform(0.2, 0.35)), "move"))
        elif self.protocol.disturbance in ("knock", "push"):
            self.events.append((-1, self.protocol.disturbance))  # knock: once the cup is lifted; push: as the grasp closes
        if self.protocol.interjection:
            self.events.append((int(typical * rng.uniform(0.15, 0.3)), "interjection"))

    # ------------------------------------------------------------------------------ stepping
    def step(self, action):
        action = self._validate_action(action)
        self._move_gorilla()
        try:
            self.sim.step(action)
        except PhysicsUnstable as err:
            logger.warning("lang_tabletop: %s; the episode ends and reset() rebuilds the scene", err)
            self.physics_unstable = True
            return self._last_obs, 0.0, True, False, self._info(False, self._balls())
        self.t += 1
        self._fire_events()
        balls = self._balls()
        self._update_latches(balls[0])
        success = self._success(balls)
        obs = self._observation()
        info = self._info(success, balls)
        if self.recorder:
            self.recorder.step(obs["agent_pos"][:6], self.sim.tcp(), info, action, obs, self.task_description)
        return obs, float(success), bool(success and self.terminate_on_success), False, info

    def _validate_action(self, action) -> np.ndarray:
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (7,):
            raise ValueError(f"lang_tabletop action must have 7 values (6 joints + gripper), got shape {np.shape(action)}")
        if not np.isfinite(a).all():
            raise ValueError(f"lang_tabletop action contains NaN/inf: {a.tolist()}")
        return np.clip(a, JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1])

    def _fire_events(self) -> None:
        for when, kind in list(self.events):
            lifted = self.sim.held == self.cup_index and self.sim.object_pos(self.cup_index)[2] > 0.08
            due = {"knock": lifted, "push": kind == "push" and self._closing_on_cup()}.get(kind, self.t == when)
            if due:
                self.events.remove((when, kind))
                getattr(self, f"_event_{kind}")()

    def _event_move(self) -> None:
        """Disturbance: the current target jumps to a new free spot (LP's distance rules)."""
        k = self._current_target()
        if self.sim.held == k:
            return
        self._teleport(k, self._free_spot(k))
        self.disturbed = True

    def _free_spot(self, k: int) -> np.ndarray:
        """A new place for object k under LP's distance rules (for push: one the push can reach)."""
        from lerobot_lang.envs.expert import push_reachable

        others = [self.sim.object_pos(j)[:2] for j in range(len(self.scene)) if j != k]
        for _ in range(200):
            xy = sc.sample_positions(self.np_random, 1, taken=others)[0]
            if self.task != "push" or push_reachable(xy, sc.footprint_radius(self.scene[k])):
                return xy
        return self.sim.object_pos(k)[:2]

    def _closing_on_cup(self) -> bool:
        """The gripper has started to close around the (not yet held) target cup."""
        tcp, cup = self.sim.tcp(), self.sim.object_pos(self.cup_index)
        return (self.sim.held is None and self.sim.gripper >= PUSH_TRIGGER_CLOSURE
                and np.linalg.norm(tcp[:2] - cup[:2]) < 0.06 and tcp[2] < cup[2] + 0.15)

    def _event_push(self) -> None:
        """TFA's disturbance (a): the cup is pushed 7-10 cm across the table just before the grasp closes.

        The push goes away from the robot's base (the arm reaches over the inner side) and must leave
        the cup touching nothing but the table and its own balls."""
        k = self.cup_index
        xy = self.sim.object_pos(k)[:2].copy()
        outward = xy / np.linalg.norm(xy)
        others = [self.sim.object_pos(j)[:2] for j in range(len(self.scene)) if j != k]
        for _ in range(100):
            angle, dist = self.np_random.uniform(-np.pi / 2, np.pi / 2), self.np_random.uniform(0.07, 0.10)
            c, s_ = np.cos(angle), np.sin(angle)
            new = xy + dist * np.array([c * outward[0] - s_ * outward[1], s_ * outward[0] + c * outward[1]])
            r = float(np.hypot(*new))
            if not (sc.RADIUS_RANGE[0] <= r <= PUSH_MAX_RADIUS and not (new[0] > 0 and new[1] > 0)
                    and all(np.linalg.norm(new - q) > 0.6 * sc.MIN_SEPARATION for q in others)):
                continue
            self._teleport(k, new)
            if not self._cup_touches_something(k):
                self.disturbed = True
                return
        self._teleport(k, xy)  # no free spot outward (a cup at the edge of reach): not disturbed

    def _cup_touches_something(self, k: int) -> bool:
        """Whether object k is in contact with anything but the table and its own balls."""
        m, d = self.sim.model, self.sim.data
        own = {int(self.sim.obj_bodies[k]), 0, *map(int, self.sim.ball_bodies.get(k, []))}
        for c in d.contact[:d.ncon]:
            bodies = {int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])}
            if int(self.sim.obj_bodies[k]) in bodies and not bodies <= own:
                return True
        return False

    def _move_gorilla(self) -> None:
        """The visual distractor's crossing (a mocap body, no collisions)."""
        if "gorilla" in self.sim.layout.extra:
            self.sim.data.mocap_pos[0] = sc.gorilla_position(self.sim.layout.extra["gorilla"], self.t)

    def _event_knock(self) -> None:
        """Disturbance: the held cup is knocked out of the gripper and lands upright near its start."""
        k = self.cup_index
        self.sim.release()
        self._teleport(k, self._free_spot(k))
        self.disturbed = True

    def _teleport(self, k: int, xy: np.ndarray) -> None:
        """Move object k (and, for a cup, its balls) upright to ``xy`` on the table."""
        import mujoco

        m, d = self.sim.model, self.sim.data
        body = self.sim.obj_bodies[k]
        adr = m.jnt_qposadr[m.body_jntadr[body]]
        shift = np.array([xy[0], xy[1], 0.0]) - d.qpos[adr:adr + 3]
        d.qpos[adr:adr + 3] += shift
        d.qpos[adr + 3:adr + 7] = [1, 0, 0, 0]
        for b in self.sim.ball_bodies.get(k, []):
            badr = m.jnt_qposadr[m.body_jntadr[b]]
            d.qpos[badr:badr + 3] += shift
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        self.start_xy[k] = np.asarray(xy, dtype=np.float64).copy()

    def _event_interjection(self) -> None:
        """The command changes mid-episode to another object of the same role."""
        role = "bowl_index" if self.task == "pick_pour" and self.pick_done else "target_index"
        current = getattr(self.task_spec, role)
        if self.task == "push":
            options = [j for j in self._candidates(self.sim.layout) if j != current]
        else:
            options = [j for j, o in enumerate(self.scene) if o.kind == self.scene[current].kind and j != current]
        if not options:
            return
        kwargs = dict(target_index=self.task_spec.target_index, bowl_index=self.task_spec.bowl_index, amount=self.task_spec.amount)
        kwargs[role] = int(self.np_random.choice(options))
        self.task_spec = make_spec(self.task, self.scene, self.np_random, **kwargs)
        if self.task in ("pick", "pick_pour"):
            self.cup_index = self.task_spec.target_index
        self.task_description = interjection_sentence(self.task_spec, self.scene, self.np_random, self.protocol.vocabulary)
        self.interjections.append((self.t, self.task_description, self.task_spec))
        if self.recorder:
            self.recorder.interjection(self.t, self.task_description, self._spec_record())

    def _current_target(self) -> int:
        if self.task == "pick_pour" and self.pick_done:
            return self.task_spec.bowl_index
        return self.task_spec.target_index

    def _balls(self) -> tuple[np.ndarray, dict[int, int]]:
        """(per ball: still in a cup, balls per bowl): measured once a step for the latches, success and info."""
        return self.sim.balls_in_cups(), self.sim.balls_in_bowls()

    def _update_latches(self, in_cups: np.ndarray) -> None:
        s = self.sim
        if self._last_gripper < GRASP_CLOSURE <= s.gripper and self.closest_at_grasp is None:
            self.closest_at_grasp = s.closest_object(exclude=None)
        self._last_gripper = s.gripper
        if self.task in ("pick", "pick_pour") and not self.pick_done:
            self.pick_done = self._picked()
            if self.pick_done and self.subtask_commands:
                self.task_description = self.phase_sentences[1]
        out_of_cups = ~in_cups
        if self.closest_at_drop is None and out_of_cups.any():
            # LP takes the closest object at the first ball drop; we measure it from that first ball
            # (the cup's mouth), as our pour holds the grasp point beside the bowl.
            first_ball = s.ball_positions()[np.flatnonzero(out_of_cups)[0]]
            self.closest_at_drop = s.closest_object(exclude=s.held, point=first_ball)
            self.drop_xy = first_ball[:2].copy()

    # ------------------------------------------------------------------------------ success
    def _picked(self) -> bool:
        k = self.cup_index
        return (self.sim.held == k and self.sim.object_pos(k)[2] > 0.05
                and self.closest_at_grasp == k)

    def _pour_stats(self, balls: tuple[np.ndarray, dict[int, int]]) -> tuple[int, int]:
        """(balls dropped out of their cup, balls resting in the target bowl), from :meth:`_balls`."""
        in_cups, in_bowls = balls
        bowl = self.task_spec.bowl_index if self.task == "pick_pour" else self.task_spec.target_index
        return int((~in_cups).sum()), in_bowls.get(bowl, 0)

    def _poured(self, balls: tuple[np.ndarray, dict[int, int]]) -> bool:
        # LP: > 50 % of the dropped balls in the target bowl, and the closest object at the first drop is it.
        bowl = self.task_spec.bowl_index if self.task == "pick_pour" else self.task_spec.target_index
        dropped, inside = self._pour_stats(balls)
        return dropped > 0 and inside > 0.5 * dropped and self.closest_at_drop == bowl

    def _pushed(self) -> bool:
        k = self.task_spec.target_index
        moved = self.sim.object_pos(k)[:2] - self.start_xy[k]
        return (moved[0] >= PUSH_SUCCESS_DISTANCE and abs(moved[1]) <= PUSH_MAX_DRIFT * moved[0]
                and self.sim.object_up(k)[2] > 0.9)

    def _success(self, balls: tuple[np.ndarray, dict[int, int]]) -> bool:
        if self.task == "pick":
            return self._picked()
        if self.task == "pour":
            return self._poured(balls)
        if self.task == "pick_pour":
            return self.pick_done and self._poured(balls)
        return self._pushed()

    # ------------------------------------------------------------------------------ outputs
    def _observation(self) -> dict:
        pixels = {c: self.sim.render(c) for c in self.cameras}
        obs = {"pixels": pixels, "agent_pos": self.sim.state(), "objects": self._detection_rows(pixels.get("top"))}
        self._last_obs = obs
        return obs

    def _detection_rows(self, top: np.ndarray | None) -> np.ndarray:
        """The (30,) rows of ``observation.objects``: the oracle's, or the detector's on the top camera's
        frame ``top`` (rendered here when the env does not record that camera)."""
        if self.detector is None:
            return self.sim.detections("top").reshape(OBJECTS_SHAPE)
        import torch

        if self._detector_model is None:
            from lerobot_lang.detect.model import load_detector

            self._detector_model = load_detector(self.detector)
        frame = torch.from_numpy(np.ascontiguousarray(top if top is not None else self.sim.render("top"))[None])
        return self._detector_model.detect(frame)[0].numpy().reshape(OBJECTS_SHAPE).astype(np.float32)

    def _info(self, success: bool, balls: tuple[np.ndarray, dict[int, int]]) -> dict:
        s = self.sim
        bowls = np.full(N_DETECTIONS, -1, dtype=np.int64)
        for k, n in balls[1].items():
            if k < N_DETECTIONS:
                bowls[k] = n
        dropped, in_target = (self._pour_stats(balls) if self.task in ("pour", "pick_pour") else (0, 0))
        target = self._current_target()
        return {
            "is_success": bool(success),
            "grasped": -1 if s.held is None else int(s.held),
            "balls_in_bowls": bowls,
            "balls_dropped": dropped,
            "balls_in_target": in_target,
            "tcp_to_target": float(np.linalg.norm(s.tcp() - s.object_pos(target))),
            "lp_distance_xy": self._lp_distance_xy(target),
            "closest_object": s.closest_object(exclude=s.held),
            "closest_at_grasp": -1 if self.closest_at_grasp is None else self.closest_at_grasp,
            "closest_at_drop": -1 if self.closest_at_drop is None else self.closest_at_drop,
            "target_index": int(target),
            "pick_done": bool(self.pick_done),
            "physics_unstable": bool(self.physics_unstable),
            "disturbed": bool(self.disturbed),
        }

    def _lp_distance_xy(self, target: int) -> float:
        """LP's Dst distance (m, table plane): from the TCP (pick, push) or, once a ball fell, from the
        first dropped ball (pour: where the pour went) to the target's centre."""
        pouring = self.task == "pour" or (self.task == "pick_pour" and self.pick_done)
        point = self.drop_xy if pouring and self.drop_xy is not None else self.sim.tcp()[:2]
        return float(np.linalg.norm(point - self.sim.object_pos(target)[:2]))

    def render(self):
        return self.sim.render("top") if self.sim is not None else np.zeros((*self.camera_size, 3), np.uint8)

    def close(self):
        if self.recorder:
            self.recorder.flush()
        if self.sim is not None:
            self.sim.close()
            self.sim = None
