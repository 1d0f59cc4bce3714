"""The walker description (``walker:`` in a model file, ``Model.walker``), the total
mass, and the fall checks (amputee_gym/walkers/falls.py).

The expected values are the model files' own numbers and the papers they cite (leg
lengths, masses), written out here by hand; the fall checks are run on configurations
built by hand, node by node."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from amputee_gym.equations.compiled import compile_model
from amputee_gym.model import Leg, ModelError, Walker, load_model, shipped_models
from amputee_gym.walkers.falls import ENV_FALL_LIMITS, WALK_FALL_LIMITS, FallCheck, FallLimits

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "amputee_gym" / "models"

#: per shipped walker: (foot, label, segments, thigh, shank) per leg, the leg length [m]
#: from its references, and its torque actuators
WALKERS = {
    # Goswami et al. 1998: legs of l = a + b = 1 m
    "compass_gait": ([("right", "right", ("leg_right",), "leg_right", None),
                      ("left", "left", ("leg_left",), "leg_left", None)], 1.0, ("hip_torque",)),
    # Garcia et al. 1998: massless 1 m legs with point feet
    "simplest_walker": ([("right", "right", ("leg_right", "foot_right"), "leg_right", None),
                         ("left", "left", ("leg_left", "foot_left"), "leg_left", None)], 1.0, ()),
    # Hsu Chen 2007: L = 1 m, shank 0.125 + 0.375, thigh 0.325 + 0.175
    "kneed_walker": ([("right", "right", ("thigh_right", "shank_right"), "thigh_right", "shank_right"),
                      ("left", "left", ("thigh_left", "shank_left"), "thigh_left", "shank_left")], 1.0,
                     ("hip_torque",)),
    # Winter's table: thigh 0.245 H + shank 0.246 H, H = 1.75 m
    "amputee_walker": ([("sound", "sound", ("thigh_sound", "shank_sound", "foot_sound"), "thigh_sound", "shank_sound"),
                        ("prosthetic", "prosthetic", ("socket", "pylon", "foot_prosthetic"), "socket", "pylon")],
                       (0.245 + 0.246) * 1.75, ("hip",)),
}


@pytest.mark.parametrize("name", sorted(WALKERS))
def test_each_shipped_walker_describes_its_legs_hip_and_leg_length(name):
    legs, length, torques = WALKERS[name]
    m = load_model(name)
    w = m.walker
    assert isinstance(w, Walker)
    assert [(lg.foot, lg.label, lg.segments, lg.thigh, lg.shank) for lg in w.legs] == legs
    assert w.hip_node == "H"  # every shipped walker's hip is its node H
    assert w.leg_length_m == pytest.approx(length, abs=1e-6)
    assert w.torque_actuators == torques
    assert w.symmetric is (name != "amputee_walker")
    # the leg length is the thigh's and the shank's lengths (c to each end) end to end;
    # the prosthetic knee's four-bar puts the pylon's top 40 mm below the socket's end
    # (scripts/build_amputee_walker.py)
    for lg in w.legs:
        bodies = [m.element(lg.thigh)] + ([m.element(lg.shank)] if lg.shank else [])
        knee_gap = 0.040 if lg.label == "prosthetic" else 0.0
        assert sum(b.la + b.lb for b in bodies) + knee_gap == pytest.approx(w.leg_length_m, abs=1e-6), lg.foot
    # a leg is found by its foot's name or its label
    for lg in w.legs:
        assert w.leg(lg.foot) is lg and w.leg(lg.label) is lg


def test_the_amputee_walker_records_the_body_it_was_built_for():
    w = load_model("amputee_walker").walker
    assert (w.body_mass_kg, w.height_m) == (75.0, 1.75)
    assert load_model("compass_gait").walker.body_mass_kg is None


@pytest.mark.parametrize("name", ["pendulum", "double_pendulum", "four_bar"])
def test_models_that_are_not_walkers_have_no_walker(name):
    assert load_model(name).walker is None


def test_leg_lookup_names_the_valid_legs():
    w = load_model("amputee_walker").walker
    with pytest.raises(ModelError, match=r"no leg 'left'; legs by foot: \['sound', 'prosthetic'\]"):
        w.leg("left")


def test_a_foot_leg_field_is_the_leg_label(tmp_path):
    d = yaml.safe_load((MODELS / "compass_gait.yaml").read_text())
    d["feet"][0]["leg"] = "sound"
    d["feet"][1]["leg"] = "prosthetic"
    path = tmp_path / "labelled.yaml"
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    w = load_model(path).walker
    assert [(lg.foot, lg.label) for lg in w.legs] == [("right", "sound"), ("left", "prosthetic")]
    assert w.leg("prosthetic").foot == "left" and w.leg("right").label == "sound"


def test_an_absent_hip_node_and_torque_list_take_their_defaults(tmp_path):
    # without hip_node: the first node of the element named hat, else of the first
    # element; without torque_actuators: every torque actuator
    d = yaml.safe_load((MODELS / "amputee_walker.yaml").read_text())
    del d["walker"]["hip_node"], d["walker"]["torque_actuators"]
    path = tmp_path / "old.yaml"
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    w = load_model(path).walker
    assert w.hip_node == "H" and w.torque_actuators == ("hip",)
    d = yaml.safe_load((MODELS / "compass_gait.yaml").read_text())
    del d["walker"]["hip_node"]
    d["elements"][0], d["elements"][1] = d["elements"][1], d["elements"][0]  # no hat: leg_right is first
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    assert load_model(path).walker.hip_node == "h1"


def _kneed():
    return yaml.safe_load((MODELS / "kneed_walker.yaml").read_text())


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda d: d["walker"]["legs"].update(right=["thigh_right", "shin_right"]),
         "walker.legs.right: unknown element 'shin_right'; elements are"),
        (lambda d: d["walker"]["legs"].update(hip=d["walker"]["legs"].pop("right")),
         "walker.legs.hip: 'hip' is not a pin; a leg is keyed by its foot's name, feet are ['left', 'right']"),
        (lambda d: d["walker"]["legs"].update(left=["thigh_left", "shank_right"]),
         "walker.legs.left: element 'shank_right' is listed in the leg of foot 'right' too"),
        (lambda d: d["walker"]["legs"].update(left=["thigh_left", "thigh_left"]),
         "walker.legs.left: element 'thigh_left' is listed twice in this leg"),
        (lambda d: [f.update(leg="same") for f in d["feet"]],
         "walker.legs.left: the label 'same' is used by the legs of feet 'right' and 'left'"),
        (lambda d: d["walker"].update(leg_length_m=-1),
         "walker.leg_length_m = -1.0 must be a positive finite number (the leg length [m], hip to foot)"),
        (lambda d: d["walker"].update(leg_length_m=0.0), "walker.leg_length_m = 0.0 must be a positive finite number"),
        (lambda d: d["walker"].update(leg_length_m=float("nan")),
         "walker.leg_length_m = nan must be a positive finite number"),
        (lambda d: d["walker"].update(leg_length_m="long"),
         "walker.leg_length_m = 'long' must be a positive finite number"),
        (lambda d: d["walker"].pop("leg_length_m"), "walker: needs 'leg_length_m'"),
        (lambda d: d["walker"].pop("legs"), "walker: needs 'legs'"),
        (lambda d: d["walker"].update(legs=["thigh_right"]), "walker.legs: expected a mapping of foot name"),
        (lambda d: d["walker"].update(colour="red"),
         "walker: unknown field(s) ['colour']; valid: ['body_mass_kg', 'height_m', 'hip_node', 'joint_actuators', "
         "'leg_length_m', 'legs', 'parts', 'symmetric', 'torque_actuators']"),
        (lambda d: d["walker"].update(parts={"head": "hip"}),
         "walker.parts.'head': not a role; roles are ['payload', 'prosthetic_ankle_spring', 'push', 'pylon', 'trunk']"),
        (lambda d: d["walker"].update(parts={"trunk": "torso"}), "walker.parts.'trunk': unknown element 'torso'"),
        (lambda d: d["walker"].update(parts={"push": "hip"}),
         "walker.parts.'push': 'hip' is R with 1 node(s); push is the external force element a push acts through, "
         "an element of type E"),
        (lambda d: d["walker"].update(parts={"pylon": "hip"}),
         "walker.parts.'pylon': 'hip' is not a segment of a leg"),
        (lambda d: d["walker"].update(parts=["trunk"]), "walker.parts: expected a mapping of role -> element name"),
        (lambda d: d["walker"].update(parts={"trunk": "thigh_left"}),
         "walker.parts.'trunk': 'thigh_left' is a segment of a leg; the trunk is the body above the hips"),
        (lambda d: d["walker"].update(parts={"trunk": "hip", "payload": "hip"}),
         "walker.parts.'payload': 'hip' fills the role 'trunk' too; each element fills one role"),
        (lambda d: d["walker"].update(joint_actuators={"hip_sound": "hip"}),
         "walker.joint_actuators.'hip_sound': 'hip' is R with 1 node(s); hip_sound is the sound hip's muscle, an "
         "element of type P"),
        (lambda d: d["walker"].update(symmetric="maybe"), "walker.symmetric = 'maybe' must be true or false"),
        (lambda d: d["walker"].update(symmetric=1), "walker.symmetric = 1 must be true or false"),
        (lambda d: d["walker"].update(torque_actuators=["knee_motor"]),
         "walker.torque_actuators: 'knee_motor' is not an actuator; torque actuators are ['hip_torque']"),
        (lambda d: d["walker"].update(torque_actuators="hip_torque"),
         "walker.torque_actuators: expected a list of actuator names"),
        (lambda d: d["walker"].update(hip_node="HIP"), "walker.hip_node: unknown node 'HIP'; nodes are"),
        (lambda d: d["walker"].update(body_mass_kg=-70), "walker.body_mass_kg = -70 must be a positive finite number"),
        (lambda d: d["walker"]["legs"].update(right=["hip", "thigh_right", "shank_right"]),
         "walker.legs.right: the first segment 'hip' (R with 1 node(s)) is not a body with an axis"),
        (lambda d: d["walker"]["legs"].update(right=["thigh_right"]),
         "walker.legs.right: the node 'f1' of foot 'right' is a node of none of the leg's segments ['thigh_right']"),
        (lambda d: d["walker"]["legs"].update(right=["thigh_right", "shank_right", "hip"]),
         "walker.symmetric: true needs two legs of as many segments each"),
        (lambda d: d["feet"][0].update(leg=7), "feet[0]: leg = 7 must be a name"),
        (lambda d: d.update(meta={"symmetric": True}), "top level: unknown field 'meta'; the walker's description "
         "(legs, leg_length_m, symmetric, ...) is the 'walker:' section"),
    ],
)
def test_walker_errors_name_the_file_the_field_and_what_is_valid(tmp_path, mutate, message):
    _assert_refused(tmp_path, _kneed(), mutate, message)


def _assert_refused(tmp_path, d: dict, mutate, message: str) -> None:
    """The model file ``d`` after ``mutate`` is refused, the error naming the file and
    containing ``message``."""
    mutate(d)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    with pytest.raises(ModelError) as exc:
        load_model(path)
    assert str(exc.value).startswith(f"{path}: ")
    assert message in str(exc.value), str(exc.value)


def test_a_leg_label_needs_a_walker_leg(tmp_path):
    d = _kneed()
    d["feet"][0]["leg"] = "sound"
    del d["walker"]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    with pytest.raises(ModelError, match=r"feet: \['right'\] give a leg label \(leg:\), but the file has no "
                                         r"'walker:' section"):
        load_model(path)
    d = _kneed()
    d["feet"][0]["leg"] = "sound"
    del d["walker"]["legs"]["right"]
    d["walker"]["symmetric"] = False
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    with pytest.raises(ModelError, match=r"foot 'right' gives the leg label 'sound', but walker.legs lists no leg"):
        load_model(path)


def test_a_leg_keyed_by_a_fixin_block_is_not_a_foot(tmp_path):
    d = _kneed()
    d["fixin"] = [{"name": "hold", "node": "H", "coords": ["x"]}]
    d["walker"]["legs"]["hold"] = d["walker"]["legs"].pop("right")
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    with pytest.raises(ModelError, match=r"walker.legs.hold: 'hold' is a fixin block, not a foot"):
        load_model(path)


def test_a_walker_built_in_memory_is_validated_as_the_file_is():
    m = load_model("kneed_walker")
    right = m.walker.leg("right")
    with pytest.raises(ModelError, match=r"the leg of foot 'right' is listed twice; list each foot once"):
        dataclasses.replace(m, walker=dataclasses.replace(m.walker, legs=(right, right), symmetric=False))
    wrong = Leg(label="right", foot="right", segments=right.segments, axis_segments=("thigh_right",))
    with pytest.raises(ModelError, match=r"axis_segments \['thigh_right'\] are not the leg's bodies with an axis "
                                         r"\['thigh_right', 'shank_right'\]"):
        dataclasses.replace(m, walker=dataclasses.replace(m.walker, legs=(wrong, m.walker.leg("left"))))
    with pytest.raises(ModelError, match=r"walker.legs must list at least one leg"):
        dataclasses.replace(m, walker=dataclasses.replace(m.walker, legs=(), symmetric=False))


def test_the_walker_section_shapes_no_equation(tmp_path):
    # the equation cache key is the same with or without the walker section
    d = _kneed()
    del d["walker"]
    path = tmp_path / "bare.yaml"
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    bare = load_model(path)
    assert bare.walker is None
    assert bare.equation_hash() == load_model("kneed_walker").equation_hash()


# ------------------------------------------------------------------------------------
# total mass
# ------------------------------------------------------------------------------------
def test_total_mass_of_the_compass_gait_is_its_legs_and_hip():
    assert load_model("compass_gait").total_mass == 2 * 5.0 + 10.0


def test_total_mass_of_the_amputee_walker_sums_its_file():
    # hat 0.678 M, sound thigh 0.100 M, shank 0.0465 M, foot 0.0145 M (M = 75 kg); socket
    # 5.5, four-bar links 2 x 0.05, pylon 0.8, foot 0.6, hydraulic 0.15, EBS 0.05 kg
    by_hand = (0.678 + 0.100 + 0.0465 + 0.0145) * 75 + 5.5 + 2 * 0.05 + 0.8 + 0.6 + 0.15 + 0.05
    assert load_model("amputee_walker").total_mass == pytest.approx(by_hand, abs=1e-9)
    assert by_hand == pytest.approx(70.125, abs=1e-12)


@pytest.mark.parametrize("name", sorted(shipped_models()))
def test_total_mass_is_the_compiled_systems_mass(name):
    # the same float as the sum of the compiled absolute masses (one per node's x): the
    # env's reward divides by it, and its recorded rollouts match bit for bit
    m = load_model(name)
    cs = compile_model(m)
    assert m.total_mass == float(cs.masses.reshape(-1, 3)[:, 0].sum())


# ------------------------------------------------------------------------------------
# fall checks on hand-built configurations
# ------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def amputee():
    m = load_model("amputee_walker")
    return m, compile_model(m)


def _standing(m, cs) -> np.ndarray:
    """Every node at 0.8 leg lengths, the feet on the ground, every angle 0."""
    L = m.walker.leg_length_m
    q = np.zeros(cs.nq)
    for n in m.nodes:
        q[cs.index(n, "y")] = 0.8 * L
    for f in m.feet:
        q[cs.index(f.node, "y")] = 0.0
    return q


def test_a_standing_walker_has_not_fallen(amputee):
    m, cs = amputee
    q = _standing(m, cs)
    q[cs.index("sf", "y")] = -0.01  # a foot below the ground is no fall
    for limits in (ENV_FALL_LIMITS, WALK_FALL_LIMITS):
        assert FallCheck(m, cs, limits).reason(q) is None


def test_a_low_hip_is_a_fall_for_the_env_and_not_for_walk(amputee):
    m, cs = amputee
    L = 0.85925
    q = _standing(m, cs)
    q[cs.index("H", "y")] = 0.6 * L  # at the limit: no fall yet
    env = FallCheck(m, cs, ENV_FALL_LIMITS)
    assert env.reason(q) is None
    q[cs.index("H", "y")] = 0.59 * L
    assert env.reason(q) == "hip below the fall height"
    assert FallCheck(m, cs, WALK_FALL_LIMITS).reason(q) is None  # other nodes are still high


def test_a_non_foot_node_below_the_ground_is_named(amputee):
    m, cs = amputee
    q = _standing(m, cs)
    q[cs.index("pc2", "y")] = -0.002  # the pylon's centre
    q[cs.index("ss", "y")] = -0.001  # the sound shank's centre, before pc2 in the node list
    assert FallCheck(m, cs, ENV_FALL_LIMITS).reason(q) == "node ss touched the ground"
    assert FallCheck(m, cs, FallLimits(hip_height_legs=0.6)).reason(q) is None  # not checked
    q[cs.index("H", "y")] = 0.1  # the hip is checked first
    assert FallCheck(m, cs, ENV_FALL_LIMITS).reason(q) == "hip below the fall height"


@pytest.fixture(scope="module")
def trunk():
    m = load_model("amputee_walker_trunk")
    return m, compile_model(m)


TRUNK_LIMITS = FallLimits(hip_height_legs=0.6, non_foot_node_on_ground=True, trunk_angle_range_rad=(-1.0, 1.0))


def test_the_trunk_walkers_feet_are_the_nodes_its_model_file_gives_its_feet(trunk):
    # read off amputee_walker_trunk.yaml: each foot segment (fa fc fb, pfa pfc pfb), its
    # heel link's end (fh, pfh), the ankle hinge's shank end (sa, pf); its contacts sit on
    # fh, fb, pfh, pfb
    from amputee_gym.walkers.falls import foot_nodes

    m, _ = trunk
    assert foot_nodes(m) == {"fa", "fc", "fb", "fh", "sa", "pfa", "pfc", "pfb", "pfh", "pf"}


def test_the_trunk_leaning_past_its_range_is_a_fall_named_with_its_angle(trunk):
    m, cs = trunk
    q = _standing(m, cs)
    check = FallCheck(m, cs, TRUNK_LIMITS)
    assert check.reason(q) is None
    q[cs.index("hc", "theta")] = 0.99
    assert check.reason(q) is None
    q[cs.index("hc", "theta")] = -1.02
    assert check.reason(q) == "HAT angle -1.020 rad outside (-1, 1)"
    q[cs.index("hc", "theta")] = 0.0
    q[cs.index("sk2", "y")] = -0.001  # the sound knee: no foot
    assert check.reason(q) == "node sk2 touched the ground"
    with pytest.raises(ModelError, match="needs a trunk segment"):  # the source walker's trunk is a point
        FallCheck(m_amp := load_model("amputee_walker"), compile_model(m_amp), TRUNK_LIMITS)


def test_heights_are_measured_above_the_ground_given(trunk):
    # a ground 0.2 leg lengths up: the hip at 0.8 leg lengths stands 0.6 above it (no fall)
    # and at 0.79 falls; a node between the two grounds is under the raised one only
    m, cs = trunk
    L = m.walker.leg_length_m
    check = FallCheck(m, cs, TRUNK_LIMITS)
    q = _standing(m, cs)
    for f in ("fa", "fc", "fb", "fh", "pfa", "pfc", "pfb", "pfh", "sa", "pf"):
        q[cs.index(f, "y")] = 0.2 * L
    raised = lambda x: np.full_like(np.asarray(x, dtype=float), 0.2 * L)  # noqa: E731
    assert check.reason(q, raised) is None
    q[cs.index("hb", "y")] = 0.79 * L
    assert check.reason(q, raised) == "hip below the fall height"
    assert check.reason(q) is None  # over level ground at 0
    q[cs.index("hb", "y")] = 0.8 * L
    q[cs.index("sk2", "y")] = 0.1 * L
    assert check.reason(q) is None and check.nodes_on_ground(q) == []
    assert check.reason(q, raised) == "node sk2 touched the ground" and check.nodes_on_ground(q, raised) == ["sk2"]


@pytest.mark.parametrize("thigh, shank", [("st", "ss"), ("pt", "pc2")])
def test_a_knee_flexed_past_100_degrees_is_a_fall(amputee, thigh, shank):
    # knee flexion: the thigh's angle minus the shank's (at their centre nodes)
    m, cs = amputee
    q = _standing(m, cs)
    check = FallCheck(m, cs, ENV_FALL_LIMITS)
    q[cs.index(thigh, "theta")] = 0.3
    q[cs.index(shank, "theta")] = 0.3 - math.radians(99.0)
    assert check.reason(q) is None
    q[cs.index(shank, "theta")] = 0.3 - math.radians(101.0)
    assert check.reason(q) == "knee flexed past the limit"
    q[cs.index("kp", "y")] = -0.001  # the node check comes before the knees
    assert check.reason(q) == "node kp touched the ground"


def test_walk_falls_when_the_highest_node_drops_below_half_a_leg(amputee):
    m, cs = amputee
    L = 0.85925
    q = _standing(m, cs)
    for n in m.nodes:
        if q[cs.index(n, "y")] > 0:
            q[cs.index(n, "y")] = 0.49 * L
    q[cs.index("H", "y")] = 0.51 * L
    walk = FallCheck(m, cs, WALK_FALL_LIMITS)
    assert walk.reason(q) is None
    q[cs.index("H", "y")] = 0.499 * L
    assert walk.reason(q) == "fell: the walker's highest point dropped below half a leg length"


def test_fall_heights_are_in_leg_lengths_of_each_walker():
    m = load_model("compass_gait")  # 1 m legs, no knees
    cs = compile_model(m)
    check = FallCheck(m, cs, ENV_FALL_LIMITS)
    assert check.hip_min_m == pytest.approx(0.6) and check.indices.knees == {}
    q = np.zeros(cs.nq)
    q[cs.index("H", "y")] = 0.65
    assert check.reason(q) is None
    q[cs.index("H", "y")] = 0.55
    assert check.reason(q) == "hip below the fall height"


def test_fall_limits_reject_what_is_not_a_limit():
    with pytest.raises(ValueError, match=r"hip_height_legs = -0.1 must be a finite number >= 0"):
        FallLimits(hip_height_legs=-0.1)
    with pytest.raises(ValueError, match=r"max_knee_flexion_rad = 0 must be a number > 0"):
        FallLimits(max_knee_flexion_rad=0)
    with pytest.raises(ValueError, match=r"non_foot_node_on_ground = 1 must be a bool"):
        FallLimits(non_foot_node_on_ground=1)


def test_a_fall_check_needs_a_walker():
    m = load_model("pendulum")
    with pytest.raises(ModelError, match=r"has no walker: section; a fall check needs"):
        FallCheck(m, compile_model(m), ENV_FALL_LIMITS)


def _able():
    return yaml.safe_load((MODELS / "able_walker_muscle.yaml").read_text())


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d["walker"]["legs"]["left"]["muscles"].update(quad="vas_left"),
     "walker.legs.left.muscles: 'quad' is not a muscle role; roles are ['gas', 'glu', 'ham', 'hfl', 'sol', 'ta', "
     "'vas']"),
    (lambda d: d["walker"]["legs"]["left"]["muscles"].update(vas="knee_left"),
     "walker.legs.left.muscles.vas: 'knee_left' is not a muscle element (type M or MD); muscle elements are"),
    (lambda d: d["walker"]["legs"]["left"]["muscles"].update(vas="vas_right"),
     "walker.legs.left.muscles.vas: 'vas_right' is listed in the leg of foot 'right' too"),
    (lambda d: d["walker"]["legs"]["left"].update(muscles=["vas_left"]),
     "walker.legs.left.muscles: expected a mapping of muscle role -> muscle element name"),
])
def test_a_legs_muscle_map_names_the_role_and_the_muscle_at_fault(tmp_path, mutate, message):
    _assert_refused(tmp_path, _able(), mutate, message)


def test_the_muscle_walkers_legs_name_their_muscles():
    amputee, able = load_model("amputee_walker_muscle").walker, load_model("able_walker_muscle").walker
    assert dict(amputee.leg("sound").muscles) == {r: f"{r}_sound" for r in ("sol", "ta", "gas", "vas", "ham", "glu",
                                                                               "hfl")}
    assert dict(amputee.leg("prosthetic").muscles) == {r: f"{r}_residual" for r in ("glu", "hfl", "ham")}
    for side in ("right", "left"):
        assert dict(able.leg(side).muscles) == {r: f"{r}_{side}" for r in ("sol", "ta", "gas", "vas", "ham", "glu",
                                                                            "hfl")}
