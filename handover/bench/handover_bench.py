"""`handover bench`: seeded handover episodes in simulation, scored like Table I of the
paper and classified like the R2HandoverSim benchmark, plus one physics check of our own.

An episode: the object on the table, the receiver's hand sampled from the seed (as the
hand issue's sampler does), a request drawn from the intent development set for that
object, the whole handover diagram simulated. It fails at the first check it fails:

* intent — the request was understood as asking for another object than the one on
  the table (what followed acted on the wrong object);
* stability — no fitting grasp, or the object slipped out of the gripper;
* plan — no collision-free trajectory;
* reach — no part of the object arrived within 10 cm of the receiving point (12 cm out
  from the palm's centre, the wrist's and knuckles' mean, along its normal) by the release. Its nearest surface
  point, not its centre of mass: an object put into the palm lies 2-5 cm off it, so its
  centre of mass sits 7-10 cm from that point by construction, and a hammer passed by
  its handle has its head's mass further still;
* affordance — for S1 tools, the gripper's contacts lie on the human-usage region;
* safe — any robot contact with the receiver's hand or forearm;
* held — the receiver no longer holds the object 1 s after the gripper opened and
  the arm retreated (the object fell, or was never taken); the reason says how the
  simulated receiver's hold went (``ReceiverHoldTrace``): never formed, gone by the
  time the gripper opened, lost as the fingers opened, or lost as the arm withdrew;
* other stages (perception, intent, imagination) are named as themselves.

Times: the hand's perception (segmentation and fits, not the cameras' rendering), the
intent, imagination, selection and planning are wall-clock computation; execution is
simulated time from the first motion to the end of the release; total = computation +
execution. The planning done while the gripper closes at the pick (the withdrawals,
``planning_at_the_close``) counts in the computation only where it outlasts the close:
the arm is at rest until then in any case.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import sys
import time
import traceback
from dataclasses import asdict, dataclass, field

import numpy as np

from handover.control.sequencer import PLANNING_AT_THE_CLOSE
from handover.imagery.imagine import make_imaginer
from handover.multibody import instance_collision_geometries
from handover.objects import OBJECT_IDS, S1_IDS, load_object
from handover.planning.handover_motion import TRAJECTORIES
from handover.types import Failure, Hand, Stage

ABLATIONS = ("none", "no_usage_awareness", "no_hand_avoidance", "random_grasp")
REACH_TOLERANCE_M = 0.10
HOLD_CHECK_S = 1.0
MAX_GRIP_CREEP_M = 0.02  # more than this in the gripper between the lift and the hand: the grasp did not hold
MAX_EPISODE_S = 30.0
NOT_HOLDING = "the receiver was not holding the object"


@dataclass
class EpisodeRecord:
    object_id: str
    hand: str
    seed: int
    ablation: str
    utterance: str
    success: bool = False
    failure: str = ""  # the first check failed (stability, plan, reach, affordance, safe, held, or a stage)
    reason: str = ""
    # What the stage that failed ran into (``types.Failure``'s value; "" where no stage
    # failed, though a check after the run may have).
    stage_failure: str = ""
    task: str = ""
    receiver_grasp_type: str = ""
    mounting: str = ""  # the 2FG7 finger mounting used (the scenario's "auto" resolved)
    # A held failure's kind: how the receiver's hold went after the release
    # (``ReceiverHoldTrace.how_lost``), or what ended the wait before one (the sequencer's
    # reason up to its first colon: "protective stop", "the receiver did not take ...").
    held_how: str = ""
    stages: dict = field(default_factory=dict)
    times_s: dict = field(default_factory=dict)
    checks: dict = field(default_factory=dict)
    planning_s: dict = field(default_factory=dict)  # a planned episode's: "models", "ik", each of TRAJECTORIES, "total"
    planning_counts: dict = field(default_factory=dict)  # trajectories per TRAJECTORIES entry, where not one
    # Why the plan has no withdrawal after the release, so the arm would run the final
    # approach backwards (the plan's ``withdrawal_failed``); empty when it has one.
    withdrawal_failed: str = ""

    def as_dict(self) -> dict:
        return asdict(self)


@functools.lru_cache(maxsize=1)
def _dev_rows() -> tuple[dict, ...]:
    from handover.intent.bench import load_devset

    return tuple(load_devset(split="dev"))


def pick_utterance(object_id: str, hand: Hand, rng: np.random.Generator) -> str:
    """A request for ``object_id`` from the intent development set: one that names this
    hand, or names none (the perceived hand decides)."""
    rows = [r for r in _dev_rows() if r["object"] == object_id and (not r["hand_in_words"] or r["hand"] == hand.value)]
    if not rows:
        return f"Pass me the {object_id.replace('_', ' ')}"
    return rows[int(rng.integers(len(rows)))]["utterance"]


def _robot_touches_receiver(station, station_context, robot_geometries, receiver_geometries) -> bool:
    query = station.GetOutputPort("sim.query_object").Eval(station_context)
    for pair in query.ComputePointPairPenetration():
        a, b = pair.id_A, pair.id_B
        if (a in robot_geometries and b in receiver_geometries) or (b in robot_geometries and a in receiver_geometries):
            return True
    return False


def run_episode(object_id: str, hand: str, seed: int, ablation: str = "none", imaginer=None, intent_backend=None,
                record_html: str | None = None, utterance=None, recognizer=None, progress=None,
                meshcat=None) -> EpisodeRecord:
    """One seeded handover episode; never raises (a crash is recorded as the failure).
    ``utterance``: an ``Utterance`` (text or audio) instead of a development-set request;
    ``progress(stage, t_sim)`` is called at each new stage; ``meshcat`` shows it live."""
    from handover.types import Utterance

    rng = np.random.default_rng(seed)
    side = Hand(hand)
    if utterance is None:
        utterance = Utterance(seq=1, text=pick_utterance(object_id, side, rng))
    said = utterance.text if utterance.text is not None else f"(audio {utterance.wav_path})"
    rec = EpisodeRecord(object_id, side.value, seed, ablation, said)
    try:
        _run(rec, imaginer, intent_backend, record_html, utterance, recognizer, progress, meshcat)
    except Exception as e:  # noqa: BLE001  an episode never crashes the benchmark
        rec.success, rec.failure, rec.reason = False, "crash", f"{type(e).__name__}: {e}\n{traceback.format_exc(limit=4)}"
    return rec


def _run(rec: EpisodeRecord, imaginer, intent_backend, record_html, utterance, recognizer, progress, meshcat) -> None:
    from pydrake.systems.analysis import Simulator

    from handover.diagrams.handover_diagram import MakeHandoverDiagram
    from handover.diagrams.scenario import load_scenario, scenario_path
    from handover.diagrams.station import sample_receiver_hand, sim_plant
    from handover.grasping.selection import SelectionConfig

    scenario = load_scenario(scenario_path("handover"))
    scenario.object.id = rec.object_id
    scenario.receiver.side = rec.hand
    scenario.receiver.seed = rec.seed
    scenario.seed = rec.seed
    scenario.validate()
    true_hand = sample_receiver_hand(scenario)
    rec.mounting = scenario.mounting.value
    rec.receiver_grasp_type = true_hand.grasp_type.value
    strategy = {"no_hand_avoidance": "quality", "random_grasp": "random"}.get(rec.ablation, "objective")
    if record_html and meshcat is None:
        from pydrake.geometry import Meshcat

        meshcat = Meshcat()
    diagram = MakeHandoverDiagram(
        scenario, meshcat=meshcat, imaginer=imaginer, intent_backend=intent_backend, recognizer=recognizer,
        selection=SelectionConfig(strategy=strategy, seed=rec.seed), avoid_usage_region=rec.ablation != "no_usage_awareness")
    station = diagram.GetSubsystemByName("station")
    plant = sim_plant(station)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    diagram.GetInputPort("utterance").FixValue(context, utterance)
    station_context = station.GetMyContextFromRoot(context)
    plant_context = plant.GetMyContextFromRoot(context)
    body = plant.GetBodyByName(f"{rec.object_id}_body")
    inspector = station.GetOutputPort("sim.query_object").Eval(station_context).inspector()
    robot = set(instance_collision_geometries(plant, *(plant.GetModelInstanceByName(n) for n in ("ur5e", "gripper"))))
    receiver_instance = plant.GetModelInstanceByName("receiver")
    receiver = set(instance_collision_geometries(plant, receiver_instance))
    receiver |= {g for g in inspector.GetAllGeometryIds() if inspector.GetName(g).endswith("receiver_forearm")}
    visualizer = station.GetSubsystemByName("meshcat_visualizer") if meshcat is not None and record_html else None
    if visualizer is not None:
        visualizer.StartRecording()
    simulator.Initialize()
    wall0 = time.perf_counter()
    touched_receiver, release_pose, arrival_distance = False, None, None
    receiving_point = receiving_point_W(true_hand)
    status = diagram.GetOutputPort("status").Eval(context)
    last_stage = None
    tcp = plant.GetFrameByName("tcp")
    planner = diagram.GetSubsystemByName("motion_planning")
    t_lifted, X_GO_lifted, creep = None, None, None
    receiver_held = ReceiverHoldTrace()
    holding_port = station.GetOutputPort("sim.receiver.holding")  # looked up once: it is read every tick
    palm = plant.GetBodyByName("palm", receiver_instance)
    com_in_palm = None
    while context.get_time() < MAX_EPISODE_S:
        simulator.AdvanceTo(context.get_time() + 0.05)
        status = diagram.GetOutputPort("status").Eval(context)
        if progress is not None and status.stage != last_stage:
            progress(status, context.get_time())
            last_stage = status.stage
        # (And where the arm stopped: a protective stop on the person ends the episode
        # before the next look, with the arm still pressed on them.)
        if status.stage in (Stage.DELIVERING, Stage.WAITING_FOR_GRIP, Stage.RELEASING, Stage.RETREATING) or (
                status.stage == Stage.FAILED and status.failed_stage in (Stage.DELIVERING, Stage.WAITING_FOR_GRIP)):
            touched_receiver |= _robot_touches_receiver(station, station_context, robot, receiver)
        # Creep in the grip: the object's pose in the gripper once lifted against its pose
        # on arrival at the hand (the carry's whole turn and travel).
        if status.stage == Stage.DELIVERING and t_lifted is None:
            plan = planner.GetOutputPort("motion_plan").Eval(planner.GetMyContextFromRoot(context)).plan
            t_lifted = status.stage_times_s[Stage.DELIVERING.value] + lifted_at_s(plan)
        if t_lifted is not None and X_GO_lifted is None and context.get_time() >= t_lifted:
            X_GO_lifted = _object_in_gripper(tcp, body, plant_context)
        if X_GO_lifted is not None and creep is None and (status.stage != Stage.DELIVERING or status.finished):
            creep = _creep(X_GO_lifted, _object_in_gripper(tcp, body, plant_context))
        receiver_held.observe(status.stage, bool(holding_port.Eval(station_context)[0] > 0.5))
        if status.stage == Stage.WAITING_FOR_GRIP and com_in_palm is None:
            X_PW = palm.EvalPoseInWorld(plant_context).inverse()
            com_in_palm = X_PW.multiply(body.EvalPoseInWorld(plant_context).multiply(body.CalcCenterOfMassInBodyFrame(plant_context)))
        if (status.stage == Stage.RELEASING or status.released) and release_pose is None:
            release_pose = body.EvalPoseInWorld(plant_context)
            arrival_distance = distance_to_surface_m(load_object(rec.object_id).mesh, release_pose, receiving_point)
        if status.finished:
            break
    if status.stage == Stage.DONE:
        simulator.AdvanceTo(context.get_time() + HOLD_CHECK_S)
    rec.times_s["sim_wall"] = time.perf_counter() - wall0
    holding = bool(holding_port.Eval(station_context)[0] > 0.5)
    p_end = body.EvalPoseInWorld(plant_context).translation()
    if visualizer is not None:
        visualizer.StopRecording()
        visualizer.PublishRecording()
        with open(record_html, "w") as f:
            f.write(meshcat.StaticHtml())

    rec.task = status.task
    rec.stage_failure = status.failure.value if status.failure else ""
    rec.stages = dict(status.stage_times_s)
    compute = dict(status.compute_s)
    t_motion = status.stage_times_s.get(Stage.DELIVERING.value)
    t_released = status.stage_times_s.get(Stage.RETREATING.value)
    rec.times_s.update({
        "imagination": compute.get("imagination", 0.0),
        "selection": compute.get("selection", 0.0),
        "planning": compute.get("planning", 0.0),
        "intent": compute.get("intent", 0.0),
        "perception": compute.get("perception", 0.0),
        "execution": (t_released - t_motion) if (t_motion is not None and t_released is not None) else float("nan"),
    })
    stages_wall = sum(rec.times_s[k] for k in ("perception", "intent", "imagination", "selection", "planning"))
    rec.times_s["computation"] = stages_wall
    answer = planner.GetOutputPort("motion_plan").Eval(planner.GetMyContextFromRoot(context))
    # The planning done while the gripper closes at the pick: the simulation stood still
    # meanwhile, so the arm's wait on it, what outlasts the close, is counted here.
    at_close = compute.get(PLANNING_AT_THE_CLOSE, 0.0)
    rec.times_s["planning_at_the_close"] = at_close
    stages_wall += at_close
    if answer.ok:
        close_s = answer.plan.t_close_end_s - answer.plan.t_close_start_s
        rec.times_s["computation"] += max(0.0, at_close - close_s)
        # The planner's own figures: its set-up, and each trajectory it planned.
        rec.planning_s = {k: float(v) for k, v in answer.plan.planning_s.items()}
        rec.planning_counts = {k: int(v) for k, v in answer.plan.trajectory_counts.items()}
        rec.withdrawal_failed = answer.plan.withdrawal_failed if answer.plan.withdrawals_planned else ""
    rec.times_s["total"] = rec.times_s["computation"] + rec.times_s["execution"]
    # The simulation's own speed: simulated seconds per wall second of the loop, less the
    # stages' computation inside it (perception, intent, imagination, selection, planning,
    # the planning at the close; the cameras' rendering stays in, so it errs on the slow side).
    rec.times_s["simulated"] = float(context.get_time())
    physics_wall = rec.times_s["sim_wall"] - stages_wall
    rec.times_s["real_time_factor"] = rec.times_s["simulated"] / physics_wall if physics_wall > 0 else float("nan")
    rec.checks = {"grip_creep_m": None if creep is None else creep[0], "grip_creep_deg": None if creep is None else creep[1],
                  "arrival_distance_m": arrival_distance, "robot_touched_receiver": touched_receiver,
                  "receiver_holding_after": holding, "object_height_after_m": float(p_end[2]),
                  # How the receiver's hold went (the simulated hand's own flag, sampled as the
                  # checks are): held at all before the release, at the release, as the arm left.
                  **receiver_held.as_checks(),
                  "object_com_in_palm_at_arrival_m": None if com_in_palm is None else [float(v) for v in com_in_palm]}
    rec.checks["stopped_short_s"] = status.stopped_short_s  # the hand stopped the final approach this short
    # Which grasp the plan carries out: 0 the selected one, k the selection's k-th fallback.
    rec.checks["plan_fallback"] = answer.fallback if answer.ok else None

    # The first check failed, in the order of the module docstring.
    failed = status.stage == Stage.FAILED
    stage_failure = _failure_class(status, touched_receiver) if failed else ""
    misunderstood = another_object_asked_for(status, rec.object_id)
    if misunderstood:
        rec.failure, rec.reason = "intent", misunderstood
    elif creep is not None and creep[0] > MAX_GRIP_CREEP_M and stage_failure != "stability":
        # It arrived, but not as it was gripped: the grasp did not hold (first in the order).
        then = f"; then: {status.reason}" if failed and status.reason else ""
        rec.failure, rec.reason = "stability", f"the object crept {creep[0] * 100:.1f} cm ({creep[1]:.0f} deg) in the gripper during the carry{then}"
    elif failed:
        rec.failure, rec.reason = stage_failure, status.reason
        if stage_failure == "held":  # the wait ended before a release
            rec.held_how = _held_how_from_reason(status.reason)
    elif status.stage != Stage.DONE:
        rec.failure, rec.reason = "timeout", f"the episode did not finish in {MAX_EPISODE_S:.0f} s of simulation (at {status.stage.value})"
    elif arrival_distance is None or arrival_distance > REACH_TOLERANCE_M:
        rec.failure = "reach"
        rec.reason = f"the object arrived {arrival_distance * 100:.0f} cm from the receiving point" if arrival_distance is not None else "no release"
    elif rec.object_id in S1_IDS and _grasp_on_usage(diagram, context, rec.object_id):
        rec.failure, rec.reason = "affordance", "the gripper held the tool by its human-usage region"
    elif touched_receiver:
        rec.failure, rec.reason = "safe", "the robot touched the receiver's hand or forearm"
    elif not holding:
        rec.held_how = receiver_held.how_lost()
        rec.failure, rec.reason = "held", f"{NOT_HOLDING} {HOLD_CHECK_S:.0f} s after the release: {rec.held_how}"
    else:
        rec.success = True


def lifted_at_s(plan) -> float:
    """When, into the delivery, the object is off the table with the grip settled: the
    end of the plan's lift (the creep in the grip is measured from there to the hand)."""
    lift = next((end for name, _, end in plan.delivery_spans if name == "lift"), None)
    if lift is None:
        raise ValueError(f"the delivery plan has no 'lift' segment (its segments: {[n for n, _, _ in plan.delivery_spans]})")
    return float(lift)


@dataclass
class ReceiverHoldTrace:
    """The simulated receiver's holding flag through the handover (palm and a finger, or
    thumb and a finger, on the object), sampled at the bench's checks: whether a hold was
    formed by the release, whether it was there when the gripper began to open
    and when the arm began to leave. It tells a receiver that never got a grip from one
    that lost it as the gripper opened or as the arm withdrew."""

    before_release: bool = False
    at_release: bool | None = None
    at_retreat: bool | None = None

    def observe(self, stage: Stage, holding: bool) -> None:
        if stage in (Stage.DELIVERING, Stage.WAITING_FOR_GRIP):
            self.before_release |= holding
        elif stage == Stage.RELEASING and self.at_release is None:
            self.at_release = holding
            self.before_release |= holding  # the grip formed in the tick the gripper began to open
        elif stage == Stage.RETREATING and self.at_retreat is None:
            self.at_retreat = holding

    def how_lost(self) -> str:
        if not self.before_release:
            return "it never held it (no palm-and-finger or thumb-and-finger grip) before the gripper let go"
        if not self.at_release:
            return "it held it, but no longer when the gripper began to open"
        if self.at_retreat is False:
            return "it held it when the gripper began to open and lost it as the fingers opened"
        return "it held it when the gripper had opened and lost it as the arm withdrew or afterwards"

    def as_checks(self) -> dict:
        return {"receiver_held_before_release": self.before_release, "receiver_holding_at_release": self.at_release,
                "receiver_holding_at_retreat": self.at_retreat}


def held_breakdown(records: list[dict]) -> dict[str, int]:
    """The held failures by kind (``EpisodeRecord.held_how``)."""
    out: dict[str, int] = {}
    for r in records:
        if r.get("failure") == "held":
            why = r.get("held_how") or _held_how_from_reason(r["reason"])
            out[why] = out.get(why, 0) + 1
    return out


def _held_how_from_reason(reason: str) -> str:
    """``held_how`` from a held failure's reason (records written before it existed keep
    only that): "not holding ... after the release: <how>", or the sequencer's reason up
    to its first colon ("protective stop", "the receiver did not take ...")."""
    return reason.split(": ", 1)[1] if reason.startswith(NOT_HOLDING) and ": " in reason else reason.split(":")[0]


def receiving_point_W(hand) -> np.ndarray:
    """``RECEIVING_POINT_OFFSET_M`` out from the palm along its normal, from the palm's own
    centre (``hand.receiving_point``)."""
    from handover.hand import receiving_point

    return receiving_point(hand.keypoints_W_m, hand.frame.palm_normal)


def distance_to_surface_m(mesh, X_WO, point_W: np.ndarray) -> float:
    """From a point to the nearest point of the object's surface (mesh in its frame O, the
    object at X_WO): not to its nearest vertex, which on a long handle (a capsule's
    vertices are at its ends) lies centimetres from where the surface passes."""
    import trimesh

    p_O = X_WO.inverse().multiply(np.asarray(point_W, float))[None]
    if mesh.is_watertight and bool(mesh.contains(p_O)[0]):
        return 0.0
    _, distance, _ = trimesh.proximity.closest_point(mesh, p_O)
    return float(distance[0])


def another_object_asked_for(status, object_id: str) -> str:
    """Why the episode failed at intent, when the request was understood as asking for
    another object than ``object_id`` (the one on the table); "" when it was not."""
    if not status.object_id or status.object_id == object_id:
        return ""
    then = f"; then: {status.reason}" if status.stage == Stage.FAILED and status.reason else ""
    return f"the request was taken to ask for the {status.object_id}, not the {object_id}{then}"


# The benchmark's check each stage failure fails first (the R2HandoverSim order).
CHECK_OF_FAILURE = {
    Failure.NO_GRASP_HOLDS: "stability", Failure.SLIPPED: "stability",
    Failure.GRASP_NEAR_HAND: "safe",  # no grasp keeps 2 cm from the hand: it would touch the person
    Failure.GRASP_OUT_OF_REACH: "reach",
    Failure.NO_TRAJECTORY: "plan",
    Failure.NOT_TAKEN: "held", Failure.NO_FORCE_READING: "held",  # the receiver never took the object
}


def _failure_class(status, touched_receiver: bool) -> str:
    """The check a failed episode failed first, from what it failed of (``status.failure``),
    where, and whether the robot touched the person."""
    failed_stage = status.failed_stage.value if status.failed_stage else ""
    if status.failure in (Failure.PROTECTIVE_STOP, Failure.OFF_TRAJECTORY):
        if touched_receiver:
            return "safe"  # the robot pressed on the person
        # Pressed on something else: at the pick, its path ran into the object or the
        # table; waiting, the receiver pushed or pulled the object too hard.
        return "held" if failed_stage == Stage.WAITING_FOR_GRIP.value else "plan"
    if status.failure in CHECK_OF_FAILURE:
        return CHECK_OF_FAILURE[status.failure]
    return "selection" if failed_stage == Stage.SELECTING.value else failed_stage or "failed"


def _object_in_gripper(tcp_frame, body, plant_context) -> np.ndarray:
    X_WG = tcp_frame.CalcPoseInWorld(plant_context).GetAsMatrix4()
    return np.linalg.inv(X_WG) @ body.EvalPoseInWorld(plant_context).GetAsMatrix4()


def _creep(X_GO_before: np.ndarray, X_GO_after: np.ndarray) -> tuple[float, float]:
    """How far (m) and how much (deg) the object moved in the gripper."""
    from handover.hand.rotations import matrix_to_axis_angle_np

    angle = float(np.degrees(np.linalg.norm(matrix_to_axis_angle_np(X_GO_before[:3, :3].T @ X_GO_after[:3, :3]))))
    return float(np.linalg.norm(X_GO_after[:3, 3] - X_GO_before[:3, 3])), angle


def _grasp_on_usage(diagram, context, object_id: str) -> bool:
    """Whether the grasp carried out (the plan's: the selected one, or a fallback where
    its plan failed) touches the human-usage region."""
    planner = diagram.GetSubsystemByName("motion_planning")
    answer = planner.GetOutputPort("motion_plan").Eval(planner.GetMyContextFromRoot(context))
    grasp = answer.grasp if answer.ok and answer.grasp is not None else None
    if grasp is None:
        selection = diagram.GetOutputPort("grasp_selection").Eval(context)
        if not selection.feasible:
            return False
        grasp = selection.grasp
    return bool(load_object(object_id).is_usage_point(grasp.contact_points_O_m, 0.003).any())


def _episode_args(objects, hands, trials, seed, ablations):
    out = []
    for ablation in ablations:
        for object_id in objects:
            for hand in hands:
                for k in range(trials):
                    out.append((object_id, hand, seed + 1000 * k + 17 * OBJECT_IDS.index(object_id) + (hand == "left"), ablation))
    return out


def _worker(args):
    object_id, hand, seed, ablation, imagery = args
    import torch

    from handover.grasping import grasp_kernel

    torch.set_num_threads(1)  # the workers share the cores
    grasp_kernel.set_num_threads(1)
    return run_episode(object_id, hand, seed, ablation, imaginer=make_imaginer(imagery)).as_dict()


def wilson_interval(successes: int, episodes: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95 % at z = 1.96). Its half-width
    depends on the rate: at a hundred episodes about ±7 points near 15 % or 85 %, ±10 near
    50 %. Two runs over the same episodes (an ablation and the full system) are compared
    episode by episode instead (``paired_comparison``), which tells smaller differences
    apart. (nan, nan) without episodes."""
    if episodes <= 0:
        return float("nan"), float("nan")
    p, n = successes / episodes, episodes
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    # Exact at the ends (the float sum lands a hair inside them).
    return (0.0 if successes <= 0 else max(0.0, centre - half)), (1.0 if successes >= episodes else min(1.0, centre + half))


def _success_ci(rows: list[dict]) -> list[float]:
    return list(wilson_interval(sum(bool(r["success"]) for r in rows), len(rows)))


def paired_comparison(reference: list[dict], other: list[dict]) -> dict:
    """Two runs over the same episodes (object, hand, seed), such as an ablation against
    the full system: how many episodes only the reference handed over (``lost``), how
    many only the other (``gained``), and the exact two-sided McNemar p-value of that
    split (the chance of one at least this uneven if neither run were better). Episodes
    in only one of the runs are left out, and counted (``unpaired``). An episode twice in
    one run (two runs' records joined) is an error: which of its results counts?"""

    def by_episode(records: list[dict]) -> dict:
        out = {}
        for r in records:
            k = (r["object_id"], r["hand"], int(r["seed"]))
            if k in out:
                raise ValueError(f"episode {k} is in one run twice: compare runs whose records hold each episode once")
            out[k] = bool(r["success"])
        return out

    ref, oth = by_episode(reference), by_episode(other)
    common = ref.keys() & oth.keys()
    lost = sum(1 for k in common if ref[k] and not oth[k])
    gained = sum(1 for k in common if oth[k] and not ref[k])
    n = lost + gained
    # Integer arithmetic: exact, and no float overflow past a thousand discordant episodes.
    tail = sum(math.comb(n, k) for k in range(min(lost, gained) + 1))
    return {"episodes": len(common), "lost": lost, "gained": gained, "mcnemar_p": min(1.0, 2 * tail / 2**n) if n else 1.0,
            "unpaired": len(ref.keys() ^ oth.keys())}


def summarise(records: list[dict]) -> dict:
    """Per object and overall: success rate and median times; failures by check; the
    overall, S0 and S1 rates with their 95 % intervals (``wilson_interval``)."""
    out: dict = {"per_object": {}, "failures": {}}
    by_object: dict[str, list[dict]] = {}
    for r in records:
        by_object.setdefault(r["object_id"], []).append(r)
        if not r["success"]:
            out["failures"][r["failure"]] = out["failures"].get(r["failure"], 0) + 1

    def med(rows, key):
        v = [r["times_s"].get(key, float("nan")) for r in rows if r["success"]]
        v = [x for x in v if np.isfinite(x)]
        return float(np.median(v)) if v else float("nan")

    for object_id, rows in by_object.items():
        out["per_object"][object_id] = {
            "episodes": len(rows), "success_rate": float(np.mean([r["success"] for r in rows])),
            **{f"{k}_s": med(rows, k) for k in ("imagination", "planning", "execution", "total")},
            "failures": {f: sum(1 for r in rows if r["failure"] == f) for f in {r["failure"] for r in rows if not r["success"]}},
        }
    for subset, ids in (("S0", [o for o in OBJECT_IDS if o not in S1_IDS]), ("S1", list(S1_IDS))):
        rows = [r for r in records if r["object_id"] in ids]
        if rows:
            out[f"{subset}_success_rate"] = float(np.mean([r["success"] for r in rows]))
            out[f"{subset}_success_ci95"] = _success_ci(rows)
    out["success_rate"] = float(np.mean([r["success"] for r in records])) if records else float("nan")
    out["success_ci95"] = _success_ci(records)
    out["held_failures"] = held_breakdown(records)
    for k in ("perception", "imagination", "planning", "planning_at_the_close", "execution", "computation", "total"):
        out[f"median_{k}_s"] = med(records, k)
    # Per trajectory (the "planning per trajectory"), over every planned episode;
    # an entry that planned several (the withdrawals' parts) counts each at their mean.
    per_trajectory = []
    for r in records:
        for name in TRAJECTORIES:
            count = r.get("planning_counts", {}).get(name, 1)
            if name in r.get("planning_s", {}) and count > 0:
                per_trajectory += [r["planning_s"][name] / count] * count
    out["median_planning_per_trajectory_s"] = float(np.median(per_trajectory)) if per_trajectory else float("nan")
    out["planning_trajectories"] = len(per_trajectory)
    factors = real_time_factors(records)
    out["median_real_time_factor"] = float(np.median(factors)) if factors else float("nan")
    return out


def summarise_by_ablation(records: list[dict], ablations: list[str] | None = None) -> dict[str, dict]:
    """``summarise`` of each ablation's records (``ablations`` in that order; default those
    the records hold); with the full system ("none") among them, each other one also has
    its ``drop_vs_full`` and its ``paired_vs_full`` (``paired_comparison``)."""
    if ablations is None:
        ablations = list(dict.fromkeys(r["ablation"] for r in records))
    runs = {ablation: [r for r in records if r["ablation"] == ablation] for ablation in ablations}
    out = {ablation: summarise(rows) for ablation, rows in runs.items()}
    if "none" in out:
        for ablation in ablations:
            if ablation != "none":
                out[ablation]["drop_vs_full"] = out["none"]["success_rate"] - out[ablation]["success_rate"]
                out[ablation]["paired_vs_full"] = paired_comparison(runs["none"], runs[ablation])
    return out


def real_time_factors(records: list[dict]) -> list[float]:
    """Each record's ``real_time_factor``, over the episodes whose arm moved: one that ends
    at the grasp selection simulates a fraction of a second, against the fixed cost of
    rendering and fitting the hand. Records without the figure (older JSON) give none."""
    factors = [r["times_s"].get("real_time_factor", float("nan")) for r in records if Stage.DELIVERING.value in r.get("stages", {})]
    return [float(f) for f in factors if np.isfinite(f)]


def main_bench(argv=None) -> int:
    p = argparse.ArgumentParser(prog="handover bench", description="seeded handover episodes in simulation (Table I)")
    p.add_argument("--objects", default="all", help="all, or ids separated by commas")
    p.add_argument("--trials", type=int, default=3)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--hand", choices=["left", "right", "both"], default="both")
    p.add_argument("--ablations", default="none", help=f"none, all, or a comma list of {', '.join(ABLATIONS)}")
    p.add_argument("--workers", type=int, default=1, help="parallel processes")
    p.add_argument("--imagery", choices=["diffusion", "prior"], default="diffusion", help="the imagined hand's source")
    p.add_argument("--executor", choices=["process", "ray"], default="process", help="ray: run on a Ray cluster (RAY_ADDRESS, or a local one)")
    p.add_argument("--json", dest="json_out", help="write every episode's record and the summary here")
    a = p.parse_args(argv)
    objects = list(OBJECT_IDS) if a.objects == "all" else a.objects.split(",")
    bad = [o for o in objects if o not in OBJECT_IDS]
    if bad:
        print(f"handover bench: error: unknown object(s) {', '.join(bad)}; valid: {', '.join(OBJECT_IDS)}", file=sys.stderr)
        return 2
    ablations = list(ABLATIONS) if a.ablations == "all" else a.ablations.split(",")
    if any(x not in ABLATIONS for x in ablations):
        print(f"handover bench: error: ablations must be from {', '.join(ABLATIONS)}", file=sys.stderr)
        return 2
    if a.trials < 1 or a.workers < 1:
        print("handover bench: error: --trials and --workers must be at least 1", file=sys.stderr)
        return 2
    hands = ["left", "right"] if a.hand == "both" else [a.hand]
    jobs = [j + (a.imagery,) for j in _episode_args(objects, hands, a.trials, a.seed, ablations)]
    records: list[dict] = []
    t0 = time.perf_counter()

    def progress(r):
        records.append(r)
        mark = "ok" if r["success"] else f"{r['failure']}: {r['reason'][:90]}"
        print(f"[{len(records)}/{len(jobs)}] {r['ablation']:18s} {r['object_id']:15s} {r['hand']:5s} seed {r['seed']:5d}  {mark}",
              file=sys.stderr, flush=True)

    if a.executor == "ray":
        try:
            import ray
        except ImportError:
            print("handover bench: error: --executor ray needs the ray package (pip install 'ray[default]')", file=sys.stderr)
            return 2
        ray.init(ignore_reinit_error=True)
        remote = ray.remote(_worker)
        pending = [remote.remote(j) for j in jobs]
        while pending:
            done, pending = ray.wait(pending)
            for ref in done:
                progress(ray.get(ref))
    elif a.workers > 1:
        import multiprocessing as mp

        with mp.get_context("spawn").Pool(a.workers) as pool:
            for r in pool.imap_unordered(_worker, jobs):
                progress(r)
    else:
        for j in jobs:
            progress(_worker(j))
    summary = {"config": vars(a), "wall_s": time.perf_counter() - t0, **summarise_by_ablation(records, ablations)}
    if a.json_out:
        with open(a.json_out, "w") as f:
            json.dump({"summary": summary, "episodes": records}, f, indent=1, default=str)
    for ablation in ablations:
        s = summary[ablation]
        lo, hi = s["success_ci95"]
        print(f"{ablation}: success {s['success_rate'] * 100:.0f}% ({lo * 100:.0f}-{hi * 100:.0f}% at 95%; "
              f"S0 {s.get('S0_success_rate', float('nan')) * 100:.0f}%, "
              f"S1 {s.get('S1_success_rate', float('nan')) * 100:.0f}%); median perception {s['median_perception_s']:.2f} s, "
              f"imagination {s['median_imagination_s']:.2f} s, "
              f"planning {s['median_planning_s']:.2f} s ({s['median_planning_per_trajectory_s']:.2f} s per trajectory over "
              f"{s['planning_trajectories']}; {s['median_planning_at_the_close_s']:.2f} s more as the gripper closes), "
              f"computation {s['median_computation_s']:.2f} s, execution {s['median_execution_s']:.2f} s, "
              f"total {s['median_total_s']:.2f} s; "
              f"simulation at {s['median_real_time_factor']:.2f}x real time; "
              f"failures {s['failures']}")
        if "paired_vs_full" in s:
            c = s["paired_vs_full"]
            print(f"  against the full system on the same {c['episodes']} episodes: {c['lost']} lost, {c['gained']} gained "
                  f"(McNemar p = {c['mcnemar_p']:.2g})")
        for why, n in s["held_failures"].items():
            print(f"  held, {n}: {why}")
    return 0
