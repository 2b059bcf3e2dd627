"""Scripted expert with LanguagePolicies' primitives, IK through mink.

LP's collect_data.py builds every demo from waypoint primitives: J (joint-linear), L (tool-linear),
G (close the gripper), P (pour: a wrist-3 rotation) and an idle. Pick = approach -> grasp -> lift;
pour = (collision waypoint) -> move over the bowl -> pour -> idle (facts §1.7). We add push. All
joint paths use a minimum-jerk time law, so there are no joint jumps, and the expert replans from
the measured state when the target moves or the cup leaves the gripper.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mink
import mujoco
import numpy as np

from lerobot_lang.envs import scene as sc
from lerobot_lang.tasks import CONTROL_HZ

GRASP_HEIGHT = 0.06  # m, TCP height when grasping a cup (LP: 0.115 m for its taller cups)
APPROACH_BACKOFF = 0.12  # m, pre-grasp distance behind the cup along the approach
SAFE_HEIGHT = 0.24  # m, TCP height of the collision waypoints
LIFT = 0.12  # m
POUR_HEIGHT = 0.16  # m, TCP height over the bowl while pouring
PUSH_HEIGHT = 0.05  # m, TCP (finger-pad centre) height; the fingertips reach 3.5 cm lower
PUSH_DISTANCE = 0.16
TOOL_SPEED = 0.35  # m/s for tool-linear moves
# LP pours 110 deg for "a little" and 180 deg for "all" (facts §1.6, `amount`); its sim spawned balls
# while wrist-3 > 3 rad. Our balls are physical and 110 deg already empties the cup, so "a little" is
# 106 deg with no hold (1-6 of 8 balls over 30 scenes, measured) and "all" 180 deg held 0.7 s (8 of 8).
POUR_ANGLE = {"little": np.deg2rad(106), "all": np.deg2rad(180)}
POUR_THROW = 0.05  # m, measured mean sideways flight of the poured balls
POUR_ROLL_STEP = 0.08  # rad per control step on average (1.6 rad/s) for the wrist-3 roll
POUR_RETRY_EXTRA = np.deg2rad(6)  # if a pour dropped nothing, it is redone this much further (twice at most)
POUR_HOLD = {"little": 0, "all": 14}  # control steps held at the pour angle
HOME_TCP = np.array([-0.3, -0.3, 0.32])
HOME_SEED = np.array([-2.36, -0.3, 1.9, 0.0, 1.57, 0.0])
# A top-down configuration (tool pointing at the table) found once by multi-start IK for a TCP at
# (-0.45, -0.45, 0.24); plan_push seeds from it after turning the base towards the target.
TOP_DOWN_SEED = np.array([-2.529, 0.344, 1.359, -0.133, -1.571, 0.613])
TOP_DOWN_AZIMUTH = np.arctan2(-0.45, -0.45)


def turned_towards(q: np.ndarray, azimuth_of_q: float, pos: np.ndarray) -> np.ndarray:
    """``q`` with the base pan turned so that the TCP's azimuth moves to that of ``pos``."""
    out = q.copy()
    out[0] += np.angle(np.exp(1j * (np.arctan2(pos[1], pos[0]) - azimuth_of_q)))
    return out


def min_jerk(n: int) -> np.ndarray:
    """n samples of the minimum-jerk time law s(t) = 10t^3 - 15t^4 + 6t^5 on (0, 1]."""
    t = np.arange(1, n + 1) / n
    return 10 * t**3 - 15 * t**4 + 6 * t**5


def tool_rotation(direction_xy: np.ndarray, roll: float = 0.0, down: bool = False) -> np.ndarray:
    """TCP orientation: approach axis z horizontal along ``direction_xy``, fingers closing horizontally.

    ``roll`` turns the frame about the approach axis, which is what a wrist-3 pour does.
    ``down`` points the approach axis at the table instead (push).
    """
    u = np.array([direction_xy[0], direction_xy[1], 0.0])
    u /= np.linalg.norm(u)
    if down:
        z, x = np.array([0.0, 0.0, -1.0]), np.array([-u[1], u[0], 0.0])
    else:
        z, x = u, np.array([-u[1], u[0], 0.0])
    y = np.cross(z, x)
    c, s = np.cos(roll), np.sin(roll)
    x, y = c * x + s * y, -s * x + c * y
    return np.stack([x, y, z], axis=1)


class ArmIK:
    """Differential IK on an arm-only copy of the scene (mink FrameTask on the ``tcp`` site)."""

    def __init__(self):
        self.model = mujoco.MjModel.from_xml_string(sc.build_mjcf(sc.SceneLayout(objects=[])))
        self.configuration = mink.Configuration(self.model)
        self.frame = mink.FrameTask("tcp", "site", position_cost=1.0, orientation_cost=0.5, lm_damping=1e-3)
        self.posture = mink.PostureTask(self.model, cost=1e-4)
        self.limits = [mink.ConfigurationLimit(self.model)]

    def solve(self, pos: np.ndarray, rot: np.ndarray, q_seed: np.ndarray, max_iters: int = 400) -> np.ndarray:
        """Joint angles (6) that put the TCP at ``pos`` with orientation ``rot``, near ``q_seed``."""
        q = np.zeros(self.model.nq)
        q[:6] = q_seed
        self.configuration.update(q)
        self.posture.set_target(q)
        self.frame.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(rot), pos))
        for _ in range(max_iters):
            vel = mink.solve_ik(self.configuration, [self.frame, self.posture], 0.1, "daqp", 1e-4, limits=self.limits)
            self.configuration.integrate_inplace(vel, 0.1)
            err = self.frame.compute_error(self.configuration)
            if np.linalg.norm(err[:3]) < 5e-4 and np.linalg.norm(err[3:]) < 5e-3:
                return self.configuration.q[:6].copy()
        raise IKFailure(f"IK did not converge for TCP target {np.round(pos, 3).tolist()}")

    def fk(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        data = self.configuration.data
        data.qpos[:6] = q
        mujoco.mj_kinematics(self.model, data)
        return data.site_xpos[0].copy(), data.site_xmat[0].reshape(3, 3).copy()


class IKFailure(RuntimeError):
    pass


_IK: ArmIK | None = None


def arm_ik() -> ArmIK:
    global _IK
    if _IK is None:
        _IK = ArmIK()
    return _IK


def home_joints() -> np.ndarray:
    """The home pose: TCP above the workspace, pointing out along the workspace diagonal."""
    return arm_ik().solve(HOME_TCP, tool_rotation(HOME_TCP[:2]), HOME_SEED)


@dataclass
class Segment:
    """A run of 7-d joint targets produced by one primitive."""

    primitive: str
    phase: str
    actions: list[np.ndarray]


@dataclass
class PlanBuilder:
    """Chains primitives from a start configuration, keeping track of where the arm will be."""

    q: np.ndarray
    gripper: float
    phase: str
    segments: list[Segment] = field(default_factory=list)

    def _add(self, primitive: str, qs: list[np.ndarray], grippers: list[float]) -> None:
        acts = [np.append(q, g).astype(np.float32) for q, g in zip(qs, grippers, strict=True)]
        self.segments.append(Segment(primitive, self.phase, acts))
        if acts:
            self.q, self.gripper = acts[-1][:6].astype(np.float64), float(acts[-1][6])

    def joint_move(self, primitive: str, q_goal: np.ndarray, n: int | None = None) -> None:
        """J: joint-linear with a minimum-jerk profile; n from the largest joint change if None."""
        n = n or max(8, int(np.ceil(np.max(np.abs(q_goal - self.q)) / 0.06)))
        q0 = self.q.copy()
        self._add(primitive, [q0 + s * (q_goal - q0) for s in min_jerk(n)], [self.gripper] * n)

    def tool_move(self, primitive: str, p_goal: np.ndarray, rot: np.ndarray) -> None:
        """L: tool-linear (straight TCP line, fixed orientation) by chained IK solves."""
        ik = arm_ik()
        p0, _ = ik.fk(self.q)
        n = max(6, int(np.ceil(np.linalg.norm(p_goal - p0) / (TOOL_SPEED / CONTROL_HZ))))
        qs, q = [], self.q
        for s in min_jerk(n):
            q = ik.solve(p0 + s * (p_goal - p0), rot, q)
            qs.append(q)
        self._add(primitive, qs, [self.gripper] * n)

    def grip(self, primitive: str, closure: float, n: int = 8) -> None:
        """G: close (or open) the gripper in place."""
        g0 = self.gripper
        self._add(primitive, [self.q.copy()] * n, [g0 + s * (closure - g0) for s in min_jerk(n)])

    def wrist_roll(self, primitive: str, angle: float, n: int) -> None:
        """P: LP's pour is a wrist-3 rotation (joint index 5)."""
        q0 = self.q.copy()
        qs = []
        for s in min_jerk(n):
            q = q0.copy()
            q[5] += s * angle
            qs.append(q)
        self._add(primitive, qs, [self.gripper] * n)

    def idle(self, primitive: str, n: int) -> None:
        self._add(primitive, [self.q.copy()] * n, [self.gripper] * n)

    def actions(self) -> list[tuple[str, str, np.ndarray]]:
        return [(s.phase, s.primitive, a) for s in self.segments for a in s.actions]


def _rise_to_safe_height(plan: PlanBuilder, primitive: str = "approach") -> None:
    """LP's collision waypoint: lift the tool straight up before any joint move near the table."""
    tcp, rot = arm_ik().fk(plan.q)
    if tcp[2] < SAFE_HEIGHT - 0.03:
        plan.tool_move(primitive, np.array([tcp[0], tcp[1], SAFE_HEIGHT]), rot)


def plan_pick(q: np.ndarray, gripper: float, cup_xy: np.ndarray) -> PlanBuilder:
    """Approach (via a collision waypoint above the pre-grasp) -> grasp -> lift."""
    ik, plan = arm_ik(), PlanBuilder(q=q.copy(), gripper=gripper, phase="pick")
    rot = tool_rotation(cup_xy)
    u = np.append(cup_xy / np.linalg.norm(cup_xy), 0.0)
    grasp = np.array([cup_xy[0], cup_xy[1], GRASP_HEIGHT])
    pre = grasp - APPROACH_BACKOFF * u
    if gripper > 0.05:
        plan.grip("open", 0.0, n=6)
    _rise_to_safe_height(plan)
    above = ik.solve(pre + [0, 0, SAFE_HEIGHT - GRASP_HEIGHT], rot, plan.q)
    plan.joint_move("approach", above)
    plan.tool_move("approach", pre, rot)
    plan.tool_move("approach", grasp, rot)
    plan.grip("grasp", 1.0)
    plan.tool_move("lift", grasp + [0, 0, LIFT], rot)
    return plan


def pour_offset(angle: float) -> float:
    """Sideways offset (m) of the cup's mouth from the grasp point after rolling by ``angle``."""
    return (sc.CUP_HEIGHT - GRASP_HEIGHT + 0.01) * np.sin(angle)


def plan_pour(q: np.ndarray, gripper: float, bowl_xy: np.ndarray, amount: str) -> PlanBuilder:
    """(collision waypoint) -> move over the bowl -> pour (wrist-3 roll) and hold.

    The roll back is planned separately (``plan_pour_return``), once the controller has seen balls fall.
    """
    ik, plan = arm_ik(), PlanBuilder(q=q.copy(), gripper=gripper, phase="pour")
    _rise_to_safe_height(plan, "move")
    angle = POUR_ANGLE[amount]
    # Put the grasp point beside the bowl centre so that the tilted mouth ends over it. Rolling
    # the wrist by +angle swings the cup's mouth towards -x of the tool frame, and the roll flings
    # the balls a further ~5 cm that way (measured), hence POUR_THROW.
    rot = tool_rotation(bowl_xy)
    side = rot[:, 0]
    target = np.array([bowl_xy[0], bowl_xy[1], POUR_HEIGHT]) + (pour_offset(angle) + POUR_THROW) * side
    above = ik.solve(target + [0, 0, SAFE_HEIGHT - POUR_HEIGHT], rot, plan.q)
    plan.joint_move("move", above)
    plan.tool_move("move", target, rot)
    plan.wrist_roll("pour", angle, n=int(np.ceil(angle / POUR_ROLL_STEP)))
    plan.idle("pour", POUR_HOLD[amount])
    return plan


def plan_pour_roll(q: np.ndarray, gripper: float, angle: float, hold: int, primitive: str = "pour") -> PlanBuilder:
    """A wrist-3 roll by ``angle`` (negative rolls back), then ``hold`` idle steps."""
    plan = PlanBuilder(q=q.copy(), gripper=gripper, phase="pour")
    plan.wrist_roll(primitive, angle, n=int(np.ceil(abs(angle) / POUR_ROLL_STEP)))
    plan.idle(primitive, hold)
    return plan


def push_path(obj_xy: np.ndarray, obj_radius: float) -> tuple[np.ndarray, np.ndarray]:
    """TCP start (left of the object, -x) and end of a push to the right (+x, image right)."""
    start = np.array([obj_xy[0] - obj_radius - 0.05, obj_xy[1], PUSH_HEIGHT])
    return start, start + [PUSH_DISTANCE + obj_radius + 0.03, 0.0, 0.0]


def push_reachable(obj_xy: np.ndarray, obj_radius: float) -> bool:
    """Whether the whole push stays in the arm's comfortable top-down reach (0.35 .. 0.82 m from the base)."""
    return all(0.35 <= np.hypot(*p[:2]) <= 0.82 for p in push_path(obj_xy, obj_radius))


def plan_push(q: np.ndarray, gripper: float, obj_xy: np.ndarray, obj_radius: float) -> PlanBuilder:
    """Closed gripper to the object's left (-x), push it right (+x) by PUSH_DISTANCE, back off.

    The tool points down with the closed fingers side by side across the push, a narrow paddle.
    """
    ik, plan = arm_ik(), PlanBuilder(q=q.copy(), gripper=gripper, phase="push")
    rot = tool_rotation(np.array([1.0, 0.0]), down=True)
    start, end = push_path(obj_xy, obj_radius)
    plan.grip("close", 1.0, n=6)
    _rise_to_safe_height(plan)
    above_pos = start + [0, 0, SAFE_HEIGHT - PUSH_HEIGHT]
    above = ik.solve(above_pos, rot, turned_towards(TOP_DOWN_SEED, TOP_DOWN_AZIMUTH, above_pos))
    plan.joint_move("approach", above)
    plan.tool_move("approach", start, rot)
    plan.tool_move("push", end, rot)
    plan.tool_move("retreat", end + [0, 0, SAFE_HEIGHT - PUSH_HEIGHT], rot)
    return plan


REPLAN_DISTANCE = 0.03  # m the target may drift from where the plan expected it before we replan
# DART (Laskey et al. 2017): how far (rad, any arm joint) the measured joints may be from the last
# planned target before the expert replans its phase from the measured state. Above the PD servo's own
# tracking lag (at most 0.056 rad in a clean pick, measured) and 4 sigma of the noise levels that keep
# the expert useful (0.02-0.05 rad), so neither lag nor a single noisy step trips it: with 0.12 rad,
# 0.05 rad of noise made it replan up to 47 times an episode and finish 2 of 10 picks, against 5 of 10.
DRIFT_REPLAN_TOLERANCE = 0.2
DRIFT_PRIMITIVES = ("approach", "move")  # free-space moves; replanning a grasp or a pour midway would undo it


class ExpertController:
    """Closed-loop scripted expert for a ``LangTabletopEnv``: plans per phase, replans on surprises.

    It replans when the current target moved (disturbance), when the cup left the gripper (knock:
    it picks the cup again, then pours), and when the command changed (interjection). With
    ``replan_on_drift`` (DART demos, whose executed actions are noisy) it also replans its phase from
    the measured joints when they are over ``DRIFT_REPLAN_TOLERANCE`` from its last target during a
    free-space move; below that, its next target along the plan is already the correction.
    """

    def __init__(self, env, replan_on_drift: bool = False):
        self.env = env
        self.replan_on_drift = replan_on_drift
        phases = {"pick": ["pick"], "pour": ["pour"], "pick_pour": ["pick", "pour"], "push": ["push"]}[env.task]
        self.todo = phases[1:]
        self.replans = 0
        self.q = env.sim.state()[:6].astype(np.float64)
        self.gripper = float(env.sim.gripper)
        self._plan_phase(phases[0])

    @property
    def done(self) -> bool:
        return not self.queue and not self.todo

    def _target_xy(self, phase: str) -> np.ndarray:
        env = self.env
        k = {"pick": env.cup_index, "push": env.task_spec.target_index,
             "pour": env.task_spec.bowl_index if env.task == "pick_pour" else env.task_spec.target_index}[phase]
        return env.sim.object_pos(k)[:2]

    def _plan_phase(self, phase: str) -> None:
        xy = self._target_xy(phase)
        if phase == "pick":
            plan = plan_pick(self.q, self.gripper, xy)
        elif phase == "pour":
            plan = plan_pour(self.q, self.gripper, xy, self.env.task_spec.amount)
        else:
            obj = self.env.scene[self.env.task_spec.target_index]
            radius = sc.CUP_RADIUS if obj.kind == "cup" else sc.BOWL_RADIUS[obj.size]
            plan = plan_push(self.q, self.gripper, xy, radius)
        self.current, self.planned_xy, self.planned_spec = phase, xy.copy(), self.env.task_spec
        self.queue = plan.actions()
        self.rolled, self.retries = (POUR_ANGLE[self.env.task_spec.amount] if phase == "pour" else 0.0), 0
        self.primitive = self.queue[0][1] if self.queue else "idle"

    def _phase_to_replan(self) -> str | None:
        env = self.env
        moved = np.linalg.norm(self._target_xy(self.current) - self.planned_xy) > REPLAN_DISTANCE
        if env.task_spec is not self.planned_spec:
            return self.current
        if self.current == "pick" and self.primitive == "lift" and env.sim.held is None:
            return "pick"  # knocked out while lifting
        if self.current == "pour" and env.sim.held is None:
            self.todo.insert(0, "pour")  # the cup was knocked out of the gripper: pick it again, then pour
            return "pick"
        # Only a target that moves before contact is a disturbance; a push moves its target on purpose.
        if moved and self.primitive in ("approach", "open", "close", "move"):
            return self.current
        if self.replan_on_drift and self.primitive in DRIFT_PRIMITIVES and self.drift() > DRIFT_REPLAN_TOLERANCE:
            return self.current
        return None

    def drift(self) -> float:
        """Largest gap (rad) between the measured arm joints and the expert's last target."""
        return float(np.abs(self.env.sim.state()[:6] - self.q).max())

    def _continue_pour(self) -> None:
        """Closed-loop pour: roll back after the roll; if no ball fell at all, pour again a bit further."""
        if self.primitive == "pour":
            self.queue = plan_pour_roll(self.q, self.gripper, -self.rolled, 0, "pour_back").actions()
        elif self.primitive == "pour_back" and self.env.sim.balls_in_cups().all() and self.retries < 2:
            self.retries += 1
            self.rolled = POUR_ANGLE[self.env.task_spec.amount] + self.retries * POUR_RETRY_EXTRA
            self.queue = plan_pour_roll(self.q, self.gripper, self.rolled, POUR_HOLD[self.env.task_spec.amount]).actions()
        elif self.primitive == "pour_back":
            self.queue = plan_pour_roll(self.q, self.gripper, 0.0, 6, "idle").actions()

    def act(self) -> tuple[np.ndarray, str, str]:
        """The next 7-d joint target, with the LP phase and primitive it belongs to."""
        phase = self._phase_to_replan()
        if phase is not None:
            self.replans += 1
            self.q = self.env.sim.state()[:6].astype(np.float64)
            self._plan_phase(phase)
        if not self.queue and self.todo:
            self._plan_phase(self.todo.pop(0))
        if not self.queue:  # finished: hold the last pose
            return np.append(self.q, self.gripper).astype(np.float32), self.current, "idle"
        phase, self.primitive, action = self.queue.pop(0)
        self.q, self.gripper = action[:6].astype(np.float64), float(action[6])
        if not self.queue and self.current == "pour":
            self._continue_pour()
        return action, phase, self.primitive
