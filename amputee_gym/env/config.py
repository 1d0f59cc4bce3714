"""The walker envs' arguments, declared once as typed records.

:class:`AmputeeWalkConfig` and :class:`AmputeeWalkTrunkConfig` list each env's
constructor arguments in order, with their defaults, units and meaning, and the check
of each that needs no model: the env's signature is tested against them
(``tests/test_env_config.py``), a training config's ``env:`` is checked through them
when it is read (:func:`check_env_arguments`), ``train/sweep.py --set env.ARG`` names
their fields, and ``docs/environments.md``'s argument tables are
:func:`argument_table`'s. A check that needs the model (a terrain's level start, the
payload a body-mass randomisation needs, the sensing's entries) runs when the env is
built. Each error names the argument and what would be valid.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from collections.abc import Mapping
from typing import Any, Callable, ClassVar

from ..equations.formulations import FORMULATIONS
from ..finite import is_number
from ..model.loader import resolve_model_path
from ..model.terrain import Terrain
from ..walkers.falls import FALL_HEIGHT, MAX_KNEE_FLEXION_RAD
from .actions import ACTION_MODES
from .conditions import check_push, check_target_speed
from .checks import check_action_noise, check_damping_bounds, check_noise_scale, check_solver, check_timing, short
from .excitations import EXCITATION_MODES, EXCITATION_RESIDUAL_MODES
from .muscles import TRUNK_ACTION_MODES, check_residual_fraction
from .rewards import resolve_weights
from .sensing import OBSERVATIONS
from .terrain_draw import TerrainDraw
from .termination import check_fall_limits

#: keys of ``AmputeeWalk``'s ``randomize`` and what each scales by U(1 ± value)
RANDOMIZE_KEYS = {"hat_mass": "the trunk's mass", "foot_mass": "the feet's masses",
                  "damping": "the hydraulic's nominal c_flex and c_ext"}

Check = Callable[[Any], Any]


def arg(default: Any, unit: str, doc: str, check: Check | None = None, mapping: bool = False) -> Any:
    """A config field: its default, unit, meaning, its check (a function of the value
    that raises ValueError naming it) and whether its value is a mapping whose keys
    ``--set env.ARG.KEY`` may name."""
    return field(default=default, metadata={"unit": unit, "doc": doc, "check": check, "mapping": mapping})


def _one_of(name: str, valid: Callable[[], Any], none_ok: bool = False) -> Check:
    def check(v: Any) -> None:
        options = valid()
        if not (v is None and none_ok) and (not isinstance(v, str) or v not in options):
            raise ValueError(f"{name}={short(v)}; valid: {options}{' or None' if none_ok else ''}")
    return check


def _flag(name: str, what: str) -> Check:
    def check(v: Any) -> None:
        if not isinstance(v, bool):
            raise ValueError(f"{name}={short(v)} must be True or False ({what})")
    return check


def _model(v: Any) -> None:
    resolve_model_path(v)  # a ModelError names a model that is neither shipped nor a file


def _reward_weights(v: Any) -> dict[str, float]:
    return resolve_weights(v)


def _positive_or_none(name: str, unit: str) -> Check:
    def check(v: Any) -> None:
        if v is not None and not (is_number(v) and v > 0):
            raise ValueError(f"{name}={short(v)} ({unit}) must be a positive finite number")
    return check


def _blas_threads(v: Any) -> None:
    if v is not None and (isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 1024):
        raise ValueError(f"blas_threads={short(v)} must be an integer >= 1, or None to leave BLAS alone")


def check_randomize(randomize: Any) -> dict[str, float]:
    """``AmputeeWalk``'s ``randomize``: keys of :data:`RANDOMIZE_KEYS`, each a fraction in [0, 1)."""
    if randomize is None:
        return {}
    if not isinstance(randomize, dict):
        raise ValueError(f"randomize={short(randomize)} must be a mapping of {list(RANDOMIZE_KEYS)} to fractions")
    for k, v in randomize.items():
        if k not in RANDOMIZE_KEYS:
            raise ValueError(f"randomize key {short(k)}; valid: {', '.join(repr(x) for x in RANDOMIZE_KEYS)}")
        if not (is_number(v) and 0 <= v < 1):
            raise ValueError(f"randomize[{k!r}] = {short(v)} must be a fraction in [0, 1): {RANDOMIZE_KEYS[k]} is "
                             "scaled by U(1 - value, 1 + value), which must stay positive")
    return {k: float(v) for k, v in randomize.items()}


def check_slope(slope_deg: Any, model_slope_rad: float) -> tuple[float, float]:
    """``slope_deg``: None (the model's), a number, or a (low, high) pair, in [-10, 10]."""
    if slope_deg is None:
        lo = hi = math.degrees(model_slope_rad)
    elif is_number(slope_deg):
        lo = hi = float(slope_deg)
    elif isinstance(slope_deg, (tuple, list)) and len(slope_deg) == 2 and all(is_number(x) for x in slope_deg):
        lo, hi = float(slope_deg[0]), float(slope_deg[1])
    else:
        raise ValueError(f"slope_deg={short(slope_deg)} must be a number of degrees, a (low, high) pair of them, or "
                         "None for the model's own slope")
    if not (-10 <= lo <= hi <= 10):
        raise ValueError(f"slope_deg={short(slope_deg)}: slopes must lie in [-10, 10] degrees, low <= high")
    return lo, hi


def _slope(v: Any) -> None:
    if v is not None:
        check_slope(v, 0.0)


def _terrain(v: Any) -> None:
    if isinstance(v, dict):
        TerrainDraw.build(v)
    elif v is not None and not isinstance(v, Terrain):
        raise ValueError(f"terrain={short(v)} must be an amputee_gym.model.terrain.Terrain, a mapping with 'kind' "
                         "(amputee_gym.env.terrain_draw, drawn per episode) or None (level ground)")


def _hat_range(v: Any) -> None:
    if not (isinstance(v, (tuple, list)) and len(v) == 2 and all(is_number(x) for x in v)
            and -math.pi < v[0] < 0 < v[1] < math.pi):
        raise ValueError(f"healthy_hat_angle_range={short(v)} must be (low, high) rad with -pi < low < 0 < high < pi")


def _hip_height(v: Any) -> None:
    if not (is_number(v) and 0 < v < 1):
        raise ValueError(f"healthy_hip_height={short(v)} must be a fraction of the leg length in (0, 1)")


def _observation(v: Any) -> None:
    if v is not None and (not isinstance(v, str) or v not in OBSERVATIONS):
        raise ValueError(f"observation={short(v)}; valid: {OBSERVATIONS} or None (knee_sensors in the damping mode, "
                         "full otherwise)")


def _trunk_randomize(v: Any) -> None:
    from .randomization import RANDOMIZE_KEYS as TRUNK_RANDOMIZE_KEYS

    if v is None:
        return
    if not isinstance(v, dict):
        raise ValueError(f"randomize={short(v)} must be a mapping of {list(TRUNK_RANDOMIZE_KEYS)} to (low, high) "
                         "ranges, or None")
    unknown = sorted(str(k) for k in v if k not in TRUNK_RANDOMIZE_KEYS)
    if unknown:
        raise ValueError(f"randomize={short(v)}: unknown keys {unknown}; valid: {list(TRUNK_RANDOMIZE_KEYS)}")


def _sensing(v: Any) -> None:
    from .sensing import Sensing

    if v is not None:
        names = tuple(v["noise_std"]) if isinstance(v, dict) and isinstance(v.get("noise_std"), dict) else ()
        Sensing(v, names)  # the entries a noise mapping names are checked against the layout when the env is built


def persons() -> tuple[str, ...]:
    """The persons of the trunk env's damping mode, as registered (``env/person.py``): the
    scripted ones (the torque walker's), then those that run inside the step (the muscle
    walker's)."""
    from .person import NEURAL_PERSONS, PERSONS

    return tuple(PERSONS) + tuple(n for n in NEURAL_PERSONS if n not in PERSONS)


def _reflex_gains(v: Any) -> None:
    if v is not None:
        from .person import neural_person

        if not isinstance(v, Mapping):
            raise ValueError(f"reflex_gains={short(v)}: give a mapping of gain names to numbers, or None")
        neural_person("reflex")[1](dict(v))


def _residual_fraction(v: Any) -> None:
    if v is not None and not isinstance(v, Mapping):  # a mapping's muscles depend on the mode (_check_together)
        check_residual_fraction(v)


def _formulation_arg() -> Any:
    return arg("reduced", "", "the equations' coordinates: reduced or full", _one_of("formulation", lambda: FORMULATIONS))


def _solver_arg() -> Any:
    return arg(None, "", "HHT settings over the defaults (alpha, tol_q, ..., control)", check_solver, mapping=True)


def _blas_threads_arg() -> Any:
    return arg(1, "", "BLAS threads of the process; None leaves them", _blas_threads)


def _gait_samples_arg() -> Any:
    return arg(True, "", "whether the gait lab samples every solver step (info['gait'])",
               _flag("gait_samples", "whether the gait lab samples every solver step"))


def _info_keys(v: Any) -> None:
    if v is not None and (isinstance(v, (str, bytes)) or not isinstance(v, (list, tuple))):
        raise ValueError(f"info_keys={short(v)}: give a list of per-step info keys (env.core.INFO_KEYS), [] for "
                         "the event keys alone, or None for every key")


def _info_keys_arg() -> Any:
    return arg(None, "", "the per-step info keys to build (core.INFO_KEYS); None: all; the keys of events and an "
               "episode's end come on their steps either way", _info_keys)


@dataclass(frozen=True)
class AmputeeWalkConfig:
    """The arguments of ``AmputeeWalk-v1`` (:class:`~amputee_gym.env.AmputeeWalkEnv`)."""

    #: the env's measures, which reward terms may read (``register(..., reads=...)``)
    MEASURES: ClassVar[tuple[str, ...]] = ("gravity_lead_m",)
    #: the arguments that shape a state: ``set_state`` refuses a state made under others
    STATE_ARGUMENTS: ClassVar[tuple[str, ...]] = ("model", "formulation", "action_mode", "control_dt", "sim_dt",
                                                  "solver", "slope_deg", "randomize", "max_hip_torque",
                                                  "damping_bounds")

    model: str = arg("amputee_walker", "", "the walker: a shipped model's name or a model file", _model)
    action_mode: str = arg("hip", "", "what the action sets: hip, damping, hip+damping (actions.py)",
                           _one_of("action_mode", lambda: tuple(ACTION_MODES)))
    slope_deg: Any = arg((2.0, 2.5), "deg", "the slope, or a (low, high) range drawn per episode; None: the "
                         "model's", _slope)
    control_dt: float = arg(0.02, "s", "the time between actions")
    sim_dt: float = arg(2e-3, "s", "the solver's time step")
    reward_weights: Any = arg(None, "", "reward term -> weight over the defaults (rewards.py)", _reward_weights,
                              mapping=True)
    max_hip_torque: Any = arg(None, "N·m", "the hip torque of an action of ±1; None: the model's actuator limit",
                              _positive_or_none("max_hip_torque", "N m"))
    damping_bounds: Any = arg((0.0, 3000.0), "N·s/m", "the hydraulic's damping of actions -1 and +1",
                              check_damping_bounds)
    reset_noise_scale: float = arg(0.002, "rad, rad/s", "uniform noise on the start angles and rates",
                                   check_noise_scale)
    randomize: Any = arg(None, "", "hat_mass, foot_mass, damping -> a fraction, each scaled by U(1 ± it) per "
                         "episode", check_randomize, mapping=True)
    action_noise: float = arg(0.0, "action units", "std of Gaussian noise added to each action entry before "
                              "clipping to [-1, 1] (0.1: 6 N·m of hip torque at 60 N·m), a disturbance to train "
                              "under", check_action_noise)
    fall_height: float = arg(FALL_HEIGHT, "leg lengths", "the hip height below which the walker has fallen")
    max_knee_flexion: float = arg(MAX_KNEE_FLEXION_RAD, "rad", "the knee flexion past which the walker has fallen")
    render_mode: Any = arg(None, "", "human, rgb_array or None", _one_of("render_mode", lambda: ["human", "rgb_array"], True))
    formulation: str = _formulation_arg()
    solver: Any = _solver_arg()
    blas_threads: Any = _blas_threads_arg()
    gait_samples: bool = _gait_samples_arg()
    info_keys: Any = _info_keys_arg()


@dataclass(frozen=True)
class AmputeeWalkTrunkConfig:
    """The arguments of ``AmputeeWalkTrunk-v1`` (:class:`~amputee_gym.env.AmputeeWalkTrunkEnv`)."""

    #: the env's measures, which reward terms may read (``register(..., reads=...)``)
    MEASURES: ClassVar[tuple[str, ...]] = ("gravity_lead_m", "trunk_angle_rad", "commanded_speed_m_s",
                                           "step_time_pairs_s", "swing_clearances_m")
    #: the arguments that shape a state: ``set_state`` refuses a state made under others
    STATE_ARGUMENTS: ClassVar[tuple[str, ...]] = ("model", "formulation", "action_mode", "control_dt", "sim_dt",
                                                  "solver", "observation", "sensing", "randomize", "terrain", "push",
                                                  "target_speed_m_s", "residual_fraction", "damping_bounds",
                                                  "person", "reflex_gains", "start")

    action_mode: str = arg("body", "", "what the action sets (muscles.py): hips, body, body+damping, *_targets, "
                           "body_pd, damping, body_residual; a muscle walker's " + ", ".join(EXCITATION_MODES + ("damping",)
                                                                                     + EXCITATION_RESIDUAL_MODES),
                           _one_of("action_mode", lambda: tuple(TRUNK_ACTION_MODES)))
    terrain: Any = arg(None, "", "a Terrain, a mapping drawn per episode (terrain_draw.py), or None (level)",
                       _terrain)
    control_dt: float = arg(0.02, "s", "the time between actions")
    sim_dt: float = arg(2e-3, "s", "the solver's time step, at most 0.005 s")
    reward_weights: Any = arg(None, "", "reward term -> weight over the defaults (rewards.py)", _reward_weights,
                              mapping=True)
    damping_bounds: Any = arg((0.0, 3000.0), "N·s/m", "the hydraulic's damping of actions -1 and +1",
                              check_damping_bounds)
    reset_noise_scale: float = arg(0.005, "rad, rad/s", "uniform noise on the start angles and rates",
                                   check_noise_scale)
    terminate_when_unhealthy: bool = arg(True, "", "whether leaving the healthy range ends the episode",
                                         _flag("terminate_when_unhealthy", "whether a fall ends the episode"))
    healthy_hat_angle_range: Any = arg((-1.0, 1.0), "rad", "the HAT's healthy angles from the vertical",
                                       _hat_range)
    healthy_hip_height: float = arg(0.6, "leg lengths", "the hip height below which the walker has fallen",
                                    _hip_height)
    render_mode: Any = arg(None, "", "rgb_array or None", _one_of("render_mode", lambda: ["rgb_array"], True))
    formulation: str = _formulation_arg()
    solver: Any = _solver_arg()
    blas_threads: Any = _blas_threads_arg()
    gait_samples: bool = _gait_samples_arg()
    model: str = arg("amputee_walker_trunk", "", "the walker: a shipped model's name or a model file", _model)
    target_speed_m_s: Any = arg(None, "m/s", "the commanded speed, or a (low, high) range drawn per episode",
                                check_target_speed)
    push: Any = arg(None, "N·s", "a push's impulse, or {impulse_Ns, direction, start_range_s}", check_push,
                    mapping=True)
    randomize: Any = arg(None, "", "body_mass_kg, friction, hydraulic_scale, foot_stiffness_scale -> (low, high) "
                         "drawn per episode", _trunk_randomize, mapping=True)
    observation: Any = arg(None, "", "full or knee_sensors; None: knee_sensors in the damping mode, full "
                           "otherwise", _observation)
    sensing: Any = arg(None, "", "{noise_std, latency_steps}: noise and delay on the observation",
                       _sensing, mapping=True)
    residual_fraction: Any = arg(None, "1", "body_residual: each muscle's reach, a fraction of its limits; the "
                                 "excitations_residual modes: the excitation a residual entry of ±1 adds (0.3)",
                                 _residual_fraction)
    person: Any = arg(None, "", "the person who walks in the damping and residual modes: simbicon (the torque walker's) or reflex "
                      "(the muscle walker's, control/reflex.py); None: the model's", _one_of("person", persons,
                                                                                          True))
    reflex_gains: Any = arg(None, "", "the reflex person's gains over its defaults (ReflexGains), {name: value}",
                            _reflex_gains, mapping=True)
    start: str = arg("standing", "", "where an episode starts: standing (the model's start, with its noise), or "
                     "walking (the reflex person's: the scripted person's state at its sound heel strike after 4 s of "
                     "walking at the commanded speed, 1.1 m/s without one, on the torque walker, seeded as the reset, "
                     "carried onto the muscle walker)", _one_of("start", lambda: START_KINDS))
    info_keys: Any = _info_keys_arg()


#: the kinds of start of AmputeeWalkTrunk-v1's episodes
START_KINDS = ("standing", "walking")

#: each env id's argument record
ENV_CONFIGS: dict[str, type] = {"AmputeeWalk-v1": AmputeeWalkConfig, "AmputeeWalkTrunk-v1": AmputeeWalkTrunkConfig}
#: the env id a mapping of arguments without ``id`` names
DEFAULT_ENV_ID = "AmputeeWalk-v1"


def config_class(env_id: Any) -> type:
    """The argument record of ``env_id``; a ValueError names the valid ids."""
    if not isinstance(env_id, str) or env_id not in ENV_CONFIGS:
        raise ValueError(f"env id={short(env_id)}; valid: {list(ENV_CONFIGS)}")
    return ENV_CONFIGS[env_id]


def arguments(env_id: str) -> tuple[str, ...]:
    """The argument names of ``env_id``, in the constructor's order."""
    return tuple(f.name for f in dataclasses.fields(config_class(env_id)))


def mapping_arguments(env_id: str) -> tuple[str, ...]:
    """The arguments of ``env_id`` whose values are mappings (``--set env.ARG.KEY``)."""
    return tuple(f.name for f in dataclasses.fields(config_class(env_id)) if f.metadata["mapping"])


def check_env_arguments(kwargs: Any, where: str = "env") -> str:
    """Check a mapping of env arguments (``id`` picks the env, default
    ``AmputeeWalk-v1``) without building the env: every name an argument of it, every
    value through its check, and the timing as a pair. Returns the env id; a ValueError
    starting with ``where.ARG`` names the argument at fault."""
    if not isinstance(kwargs, dict):
        raise ValueError(f"{where} = {short(kwargs)} must be a mapping of env arguments")
    env_id = kwargs.get("id", DEFAULT_ENV_ID)
    try:
        cls = config_class(env_id)
    except ValueError as e:
        raise ValueError(f"{where}.id: {e}") from None
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(str(k) for k in kwargs if k != "id" and k not in fields)
    if unknown:
        raise ValueError(f"{where}: unknown argument(s) {unknown} of {env_id}; valid: {', '.join(fields)}")
    for name, v in kwargs.items():
        check = fields[name].metadata["check"] if name in fields else None
        if check is not None:
            try:
                check(v)
            except ValueError as e:
                text = str(e)
                raise ValueError(f"{where}.{text}" if text.startswith(name) else f"{where}.{name}: {text}") from None
    given = {k: kwargs.get(k, fields[k].default) for k in fields}
    try:
        check_timing(given["control_dt"], given["sim_dt"], 5e-3 if env_id == "AmputeeWalkTrunk-v1" else 1e-2)
        if "fall_height" in given:
            check_fall_limits(given["fall_height"], given["max_knee_flexion"])
        _check_together(cls, given)
    except ValueError as e:
        raise ValueError(f"{where}: {e}") from None
    return env_id


def _check_together(cls: type, given: dict[str, Any]) -> None:
    """The checks of arguments that go together: the weighted reward terms' measures
    (the record's ``MEASURES``), a speed to track, a residual's mode."""
    from .rewards import REWARD_TERMS

    weights = resolve_weights(given["reward_weights"])
    for name, w in weights.items():
        missing = [r for r in REWARD_TERMS[name].reads if r not in cls.MEASURES]
        if w != 0.0 and missing:
            usable = [n for n, t in REWARD_TERMS.items() if all(r in cls.MEASURES for r in t.reads)]
            raise ValueError(f"reward_weights[{name!r}]: this env has no {missing[0]}(); the terms it can weight "
                             f"are {usable}")
    if "target_speed_m_s" in given and weights.get("speed_tracking", 0.0) != 0.0 and given["target_speed_m_s"] is None:
        raise ValueError("reward_weights['speed_tracking'] needs a commanded speed: give target_speed_m_s (a speed "
                         "in m/s or a (low, high) range)")
    person_modes = ("damping", "body_residual") + EXCITATION_RESIDUAL_MODES
    if given.get("person") is not None and given["action_mode"] not in person_modes:
        raise ValueError(f"person={short(given['person'])} walks in the modes {person_modes}, not "
                         f"action_mode={given['action_mode']!r}; leave it None")
    if given.get("reflex_gains") is not None and given.get("person") == "simbicon":
        raise ValueError("reflex_gains applies to person='reflex' only; leave it None")
    if given.get("start", "standing") == "walking" and (given.get("person") == "simbicon"
                                                         or given["action_mode"] not in person_modes):
        raise ValueError(f"start='walking' is the reflex person's start: give a muscle walker in one of the modes "
                         f"{person_modes} (person='reflex'), or start='standing'")
    fraction = given.get("residual_fraction")
    if fraction is not None and given["action_mode"] not in ("body_residual",) + EXCITATION_RESIDUAL_MODES:
        raise ValueError(f"residual_fraction={short(fraction)} applies to action_mode='body_residual' and the "
                         f"{EXCITATION_RESIDUAL_MODES} modes only, not {given['action_mode']!r}; leave it None")
    if fraction is not None and given["action_mode"] == "body_residual":
        check_residual_fraction(fraction)
    if fraction is not None and given["action_mode"] in EXCITATION_RESIDUAL_MODES and not (
            is_number(fraction) and 0.0 < fraction <= 1.0):
        raise ValueError(f"residual_fraction={short(fraction)}: in action_mode={given['action_mode']!r} give one "
                         "number in (0, 1], the excitation a residual entry of ±1 adds to every muscle's")


def argument_table(env_id: str) -> str:
    """The markdown table of ``env_id``'s arguments: name, default, unit, meaning."""
    rows = ["| argument | default | unit | meaning |", "|---|---|---|---|"]
    for f in dataclasses.fields(config_class(env_id)):
        rows.append(f"| `{f.name}` | `{f.default!r}` | {f.metadata['unit']} | {f.metadata['doc']} |")
    return "\n".join(rows)


def checked_arguments(cls: type, values: dict[str, Any]) -> dict[str, Any]:
    """An env constructor's arguments through its record ``cls``'s checks, in the
    record's order, then the checks of arguments that go together: each value as its
    check returns it (a range as a tuple of floats, a push as its mapping), or as given
    where the check returns nothing. A ValueError names the first argument at fault and
    what would be valid."""
    out = dict(values)
    for f in dataclasses.fields(cls):
        check = f.metadata["check"]
        if check is not None:
            got = check(out[f.name])
            if got is not None:
                out[f.name] = got
    _check_together(cls, {**out, "reward_weights": values["reward_weights"]})
    return out
