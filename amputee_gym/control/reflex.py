"""The reflex person: Geyer & Herr's (2010) muscle reflexes on the muscle walker, run at the
solver's rate with neural delays.

Each solver step, after the muscles' own step (``solver/muscles.py``), :class:`ReflexController`
samples the sensory signals at the step's end, keeps them in a delay line, and sets each
muscle's excitation for the next step from the signals as they were one neural delay ago:
5 ms for the hip's muscles, 10 ms for the knee's, 20 ms for the ankle's (one way; the delays
of Thatte & Geyer's model code, ``ControlParams.m`` lines 17–19). The delay line interpolates
linearly between its samples, so that a delay need not be a multiple of the step; samples
closer than :data:`MIN_SAMPLE_SPACING_S` are not kept, which bounds the line's length when
events cut the steps short.

The laws are Geyer & Herr's, their kinds and gains as Thatte & Geyer's ``ControlParams.m``
(section 2, lines 25–100) names and sets them; the 2010 paper itself was not read here.
Each gain per newton there is applied to F / F_max here. Forces
are tendon forces per F_max, lengths fibre lengths per optimal fibre length, the trunk's lean
is forward from the vertical [rad], a leg's load its feet's normal force per body weight:

stance (a leg whose feet carry load):
- SOL: u = p + G_SOL F_SOL; GAS: u = p + G_GAS F_GAS (positive force feedback);
- TA: u = p + G_TA [l_TA − l_off,TA]⁺ − G_SOL,TA F_SOL;
- VAS: u = p + G_VAS F_VAS − k_φ [φ_off − φ_k]⁺ (while the knee extends past φ_off)
  − k_bw L_contra in double support when this leg trails;
- GLU, HAM, HFL balance the trunk, scaled by the leg's load:
  u_ext = p + K [k_p (θ − θ_ref) + k_d θ̇]⁺ k_bw L, u_HFL = p + [−(k_p (θ − θ_ref) + k_d θ̇)]⁺ k_bw L;
  the trailing leg in double support starts its swing: GLU − ΔS, HFL + ΔS;

swing:
- HFL: u = p + k_lean (θ_TO − θ_ref) + G_HFL [l_HFL − l_off,HFL]⁺ − G_HAM,HFL [l_HAM − l_off,HAM]⁺,
  θ_TO the lean at the leg's take-off;
- GLU, HAM: u = p + G F (force feedback); TA: as in stance without SOL's inhibition; SOL,
  GAS, VAS: their pre-stimulation.

The laws run on each leg the walker map (``walker.legs.*.muscles``) gives muscles: on both
legs of the able-bodied twin (``able_walker_muscle``), and on the amputee
(``amputee_walker_muscle``) all of them on the sound leg and the hip's on the residual thigh,
whose GLU, HAM and HFL follow the same hip laws on the prosthetic leg's load. The prosthetic
knee is passive, so its stance needs the hip's extension: in its stance a leg with the hip's
muscles only gets ``knee_lock`` × the leg's load on top in GLU and HAM (the passive knee's
rule; Thatte & Geyer's knee was powered, so their laws have none). Its value is tuned. The
knee's angle is its flexion from straight, the thigh's angle less the shank's.

The controller's state (the delay line, each leg's phase and take-off lean) is the
simulator state's ``neural`` array, so that saving and restoring an episode continues bit
for bit.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import TYPE_CHECKING, Sequence

import numpy as np

from ..finite import is_number

if TYPE_CHECKING:
    from ..equations.compiled import CompiledSystem
    from ..model.model import Model
    from ..solver.state import State

#: the neural delays [s], one way, by joint level (Thatte & Geyer's ControlParams.m, 17-19)
DELAYS_S = {"hip": 0.005, "knee": 0.010, "ankle": 0.020}
#: the delay line keeps no two samples closer than this [s]
MIN_SAMPLE_SPACING_S = 0.0005
#: how many samples the delay line holds: the longest delay at the closest spacing, and spare
CAPACITY = int(math.ceil(max(DELAYS_S.values()) / MIN_SAMPLE_SPACING_S)) + 4
#: a leg is in stance while its feet carry more than this share of body weight
STANCE_LOAD_BW = 0.01
#: the lowest and highest excitation
U_MIN, U_MAX = 0.01, 1.0
#: the largest gain magnitude accepted (a bound far above any published gain)
MAX_GAIN = 1e4
#: the force-length curve's width (Geyer & Herr 2010; ``muscle.curves``' w), for TA's offset
_W = 0.56

#: the order of the gains in ``reflex_step.c``'s RG_* enum (ReflexGains' fields: a test reads
#: both), the kinds of its signals (RK_*) and its residual's roles (RR_*)
_GAIN_ORDER = ("G_sol", "G_sol_ta", "G_ta", "l_off_ta", "G_gas", "G_vas", "k_knee_overext", "knee_off_rad",
               "kp_trunk", "kd_trunk", "lean_ref_rad", "K_glu", "K_ham", "K_hfl", "k_bw", "delta_s", "k_lean",
               "G_hfl", "l_off_hfl", "G_ham_hfl", "l_off_ham", "G_glu_swing", "G_ham_swing", "p_sol", "p_ta",
               "p_gas", "p_vas", "p_hip_stance", "p_hfl_swing", "p_glu_swing", "p_ham_swing", "knee_lock")
_RK = {k: i for i, k in enumerate(("neg_q", "neg_qd", "raw_per", "p_per", "q_diff", "qd_diff", "raw_sum_per",
                                   "q_mean"))}
_RESIDUAL_ROLES = ("sol", "ta", "gas", "vas", "glu", "ham", "hfl")

#: the roles of a leg's muscles that the laws drive: every leg needs the hip's, a leg
#: with a knee and an ankle of its own (a "full" leg) all seven (``walker.legs.*.muscles``)
HIP_ROLES = ("glu", "ham", "hfl")
FULL_ROLES = ("sol", "ta", "gas", "vas") + HIP_ROLES


def leg_signals(label: str, full: bool) -> tuple[tuple[str, str], ...]:
    """The sensory signals of leg ``label``, each with its joint level (so its delay)."""
    own = ((f"F_sol_{label}", "ankle"), (f"F_gas_{label}", "ankle"), (f"l_ta_{label}", "ankle"),
           (f"F_vas_{label}", "knee"), (f"knee_{label}", "knee"), (f"knee_rate_{label}", "knee")) if full else ()
    return own + ((f"load_{label}", "hip"), (f"x_{label}", "hip"), (f"F_glu_{label}", "hip"),
                  (f"F_ham_{label}", "hip"), (f"l_hfl_{label}", "hip"), (f"l_ham_{label}", "hip"))


@dataclass(frozen=True)
class ReflexGains:
    """The laws' gains (module docstring), Thatte & Geyer's ``ControlParams.m`` values as
    defaults (per F_max where theirs are per newton); ``knee_lock`` is this model's own."""

    G_sol: float = 1.2
    G_sol_ta: float = 0.4
    G_ta: float = 1.1
    l_off_ta: float = 1.0 - 0.5 * _W
    G_gas: float = 1.1
    G_vas: float = 1.5
    k_knee_overext: float = 2.0
    knee_off_rad: float = 10.0 * math.pi / 180.0
    kp_trunk: float = 1.0 / (30.0 * math.pi / 180.0)
    kd_trunk: float = 0.2
    lean_ref_rad: float = 6.0 * math.pi / 180.0
    K_glu: float = 0.7
    K_ham: float = 1.0
    K_hfl: float = 1.0
    k_bw: float = 1.2
    delta_s: float = 0.25
    k_lean: float = 1.15
    G_hfl: float = 0.35
    l_off_hfl: float = 0.6
    G_ham_hfl: float = 4.0
    l_off_ham: float = 0.85
    G_glu_swing: float = 0.5
    G_ham_swing: float = 0.3
    p_sol: float = 0.01
    p_ta: float = 0.01
    p_gas: float = 0.01
    p_vas: float = 0.08
    p_hip_stance: float = 0.05
    p_hfl_swing: float = 0.05
    p_glu_swing: float = 0.01
    p_ham_swing: float = 0.01
    knee_lock: float = 0.2

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_mapping(cls, values: dict[str, float]) -> "ReflexGains":
        """Gains from a mapping of some of :meth:`names` to finite numbers of magnitude at
        most :data:`MAX_GAIN`; an unknown name or another value is refused, naming it."""
        cls.check_mapping(values)
        return replace(cls(), **{k: float(v) for k, v in values.items()})

    @classmethod
    def check_mapping(cls, values: dict[str, float]) -> None:
        """Refuse a mapping that :meth:`from_mapping` would not take, naming the entry."""
        unknown = sorted(str(k) for k in set(values) - set(cls.names()))
        if unknown:
            raise ValueError(f"reflex gains: unknown {unknown}; the gains are {list(cls.names())}")
        for k, v in values.items():
            if not is_number(v) or not abs(float(v)) <= MAX_GAIN:
                raise ValueError(f"reflex gain {k} = {v!r:.40}: give a finite number of magnitude at most {MAX_GAIN:g}")

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def gains_between(nodes: "Sequence[tuple[float, dict[str, float]]]", speed_m_s: float) -> dict[str, float]:
    """The gains at ``speed_m_s`` [m/s] from gain sets tuned at speed nodes (``nodes``:
    (speed [m/s], gains) pairs, each gains mapping as :meth:`ReflexGains.from_mapping` takes
    it): each gain's logarithm interpolated linearly in speed between the two nodes that
    bracket it (a node's own gains at its speed). A reflex gait has its own speed and takes
    no command, so a speed between the nodes gets gains between theirs. Refused: a speed
    outside the nodes' range, two nodes at one speed, a gain of either node that is not
    positive (its logarithm is what is interpolated)."""
    if not nodes:
        raise ValueError("gains_between: give at least one (speed [m/s], gains) node")
    pts = sorted(((float(v), dict(g)) for v, g in nodes), key=lambda node: node[0])
    speeds = [v for v, _ in pts]
    if len(set(speeds)) != len(speeds):
        raise ValueError(f"gains_between: two nodes at one speed among {speeds} m/s")
    for v, g in pts:
        ReflexGains.check_mapping(g)
    v = float(speed_m_s)
    if not (is_number(v) and speeds[0] <= v <= speeds[-1]):
        raise ValueError(f"gains_between: speed {speed_m_s!r} m/s lies outside the nodes' range "
                         f"[{speeds[0]:g}, {speeds[-1]:g}] m/s; tune a node there")
    k = max(i for i, x in enumerate(speeds) if x <= v)
    if speeds[k] == v:
        return ReflexGains.from_mapping(pts[k][1]).as_dict()
    (v0, g0), (v1, g1) = pts[k], pts[k + 1]
    a, b = ReflexGains.from_mapping(g0).as_dict(), ReflexGains.from_mapping(g1).as_dict()
    bad = sorted(n for n in a if not (a[n] > 0.0 and b[n] > 0.0))
    if bad:
        raise ValueError(f"gains_between: gains {bad} are not positive at both nodes ({v0:g} and {v1:g} m/s); "
                         "their logarithms are interpolated")
    w = (v - v0) / (v1 - v0)
    return {n: float(math.exp((1.0 - w) * math.log(a[n]) + w * math.log(b[n]))) for n in a}


class DelayLine:
    """A flat array's view as a delay line of ``CAPACITY`` samples of ``width`` signals:
    ``[count, head, t_0 … t_{K-1}, x_0 … x_{K-1}]`` (a ring; ``head`` is the newest)."""

    def __init__(self, width: int, capacity: int = CAPACITY):
        self.width, self.capacity = width, capacity
        self.size = 2 + capacity + capacity * width

    def start(self, t: float, x: np.ndarray) -> np.ndarray:
        """A line holding the one sample ``x`` at ``t``."""
        a = np.zeros(self.size)
        a[0], a[1], a[2] = 1, 0, t
        a[2 + self.capacity:2 + self.capacity + self.width] = x
        return a

    def _times(self, a: np.ndarray) -> np.ndarray:
        return a[2:2 + self.capacity]

    def _values(self, a: np.ndarray) -> np.ndarray:
        return a[2 + self.capacity:].reshape(self.capacity, self.width)

    def push(self, a: np.ndarray, t: float, x: np.ndarray) -> np.ndarray:
        """The line after the sample ``x`` at ``t`` (a new array); a sample closer than
        :data:`MIN_SAMPLE_SPACING_S` to the newest replaces nothing and is not kept."""
        n, head = int(a[0]), int(a[1])
        if t - a[2 + head] < MIN_SAMPLE_SPACING_S * (1.0 - 1e-6):  # steps of exactly the spacing are kept
            return a
        b = a.copy()
        head = (head + 1) % self.capacity
        b[0], b[1] = min(n + 1, self.capacity), head
        self._times(b)[head] = t
        self._values(b)[head] = x
        return b

    def at(self, a: np.ndarray, t: float, columns: np.ndarray) -> np.ndarray:
        """The signals ``columns`` as they were at ``t`` [s]: linear between the samples that
        bracket it, the oldest sample's before the line begins, the newest's after it."""
        n, head, K = int(a[0]), int(a[1]), self.capacity
        order = [(head - k) % K for k in range(n)]  # newest first
        times, values = self._times(a), self._values(a)
        if t >= times[order[0]]:
            return values[order[0], columns]
        for newer, older in zip(order, order[1:]):
            t1, t0 = times[newer], times[older]
            if t >= t0:
                w = (t - t0) / (t1 - t0)
                return (1.0 - w) * values[older, columns] + w * values[newer, columns]
        return values[order[-1], columns]


class ReflexController:
    """The reflex laws of the module's docstring on a muscle walker's compiled system ``cs``
    (of ``model``, whose walker map names each leg's muscles and contacts), with ``gains``.
    A walker has two legs; a leg with all seven of :data:`FULL_ROLES` gets the ankle's and
    knee's laws, a leg with the hip's three only (a residual thigh over a passive knee) the
    hip's and ``knee_lock``. The simulator calls :meth:`advance` after each solver step."""

    def __init__(self, model: "Model", cs: "CompiledSystem", gains: ReflexGains | None = None,
                 body_weight_N: float | None = None, compiled: bool | None = None):
        w = model.walker
        if w is None or len(w.legs) != 2:
            raise ValueError(f"the reflex person walks a walker of two legs; model {model.name!r} has "
                             f"{0 if w is None else len(w.legs)}")
        self._layout: tuple[np.ndarray, np.ndarray] | None = None
        self.gains = gains or ReflexGains()
        elements = {el.name: el for el in model.elements}
        #: the legs' labels, and which of them have a knee and an ankle of their own
        self.legs = tuple(leg.label for leg in w.legs)
        self.full = {}
        #: (leg, role) -> the muscle element the laws drive
        self.muscles: dict[tuple[str, str], str] = {}
        for leg in w.legs:
            have = dict(leg.muscles)
            full = set(FULL_ROLES) <= set(have)
            need = FULL_ROLES if full or set(have) & {"sol", "ta", "gas", "vas"} else HIP_ROLES
            missing = sorted(set(need) - set(have))
            if missing:
                raise ValueError(f"the reflex person needs the muscles {missing} of leg {leg.label!r}, which model "
                                 f"{model.name!r}'s walker map (walker.legs.*.muscles) does not name")
            self.full[leg.label] = full
            self.muscles.update({(leg.label, r): have[r] for r in need})
        #: the sensory signals, in the order of a sample, each with its joint level
        self.signals = (("lean", "hip"), ("lean_rate", "hip")) + tuple(
            sig for leg in self.legs for sig in leg_signals(leg, self.full[leg]))
        #: signal name -> its place in a sample
        self.index = {name: k for k, (name, _) in enumerate(self.signals)}
        L = cs.aux_layout
        self.i_u = {k: cs.param(f"{n}.excitation") for k, n in self.muscles.items()}
        self.i_l = {k: cs.param(f"{n}.fiber_length") for k, n in self.muscles.items()}
        self.a_force = {k: L.index(f"{n}.tendon_force") for k, n in self.muscles.items()}
        self.f_max = {k: float(elements[n].max_isometric_force) for k, n in self.muscles.items()}
        self.l_opt = {k: float(elements[n].optimal_fiber_length) for k, n in self.muscles.items()}
        #: the weight [N] that normalises the legs' loads: the episode's (the env sets it
        #: at each reset and restore, after its body draws)
        self.body_weight_N = float(body_weight_N) if body_weight_N is not None else float(
            sum(el.m for el in model.elements if getattr(el, "m", None)) * model.gravity)
        self.cs = cs
        #: the q index of the trunk's angle from the vertical (+ backward)
        self.trunk_angle = cs.index(model.element(w.part("trunk")).nodes[1], "theta")
        #: per full leg, the q indices of its thigh's and shank's angles (the knee's flexion
        #: is their difference)
        self.knee = {leg.label: (cs.index(elements[leg.thigh].nodes[1], "theta"),
                                 cs.index(elements[leg.shank].nodes[1], "theta"))
                     for leg in w.legs if self.full[leg.label]}
        #: per leg, its contacts' aux indices of their normal forces and q indices of their x
        self.normal_force = {leg.label: [L.index(f"{c}.normal_force") for c in leg.contacts] for leg in w.legs}
        self.contact_x = {leg.label: [cs.index(elements[c].nodes[0], "x") for c in leg.contacts] for leg in w.legs}
        self.line = DelayLine(len(self.signals))
        #: the state array: the delay line, then per leg its stance flag and its lean at
        #: take-off [rad]
        self.size = self.line.size + 2 * len(self.legs)
        self._cols = {level: np.array([k for k, (_, lv) in enumerate(self.signals) if lv == level], dtype=np.intp)
                      for level in DELAYS_S}
        #: an excitation added to each muscle's law (by element name; an env's
        #: ``excitations_residual`` action), before the clip to [U_MIN, U_MAX]
        self.residual: dict[str, float] = {}
        self._fn = getattr(cs, "reflex_step_fn", None)
        #: whether the compiled step (``control/reflex_step.c``) takes this walker: two legs
        #: of one or more contacts each, at most 64 signals
        self.compilable = bool(self._fn is not None and len(self.signals) <= 64
                               and all(len(v) >= 1 for v in self.contact_x.values()))
        self._layout = self._compiled_layout() if self.compilable else None
        self._residual_of: dict | None = None  # the residual mapping the layout's residual was written from
        self.compiled = self.compilable if compiled is None else bool(compiled)

    @property
    def compiled(self) -> bool:
        """Whether :meth:`advance` and :meth:`excite` run compiled; set it False for the
        Python reference (True is refused where :attr:`compilable` is not)."""
        return self._compiled

    @compiled.setter
    def compiled(self, value: bool) -> None:
        if value and not self.compilable:
            raise ValueError("ReflexController.compiled = True: the compiled reflex step takes two legs of one or "
                             "more contacts each and at most 64 signals; this walker steps in Python")
        self._compiled = bool(value)

    @property
    def gains(self) -> ReflexGains:
        """The laws' gains (:class:`ReflexGains`); setting them sets the compiled step's too."""
        return self._gains

    @gains.setter
    def gains(self, g: ReflexGains) -> None:
        self._gains = g
        if self._layout is not None:
            self._layout[1][:len(_GAIN_ORDER)] = [getattr(g, n) for n in _GAIN_ORDER]

    def _compiled_layout(self) -> tuple[np.ndarray, np.ndarray]:
        """``reflex_step.c``'s ``lay`` (int32) and ``dbl`` (float64) arrays (its header)."""
        S = self.index
        levels = {"hip": 0, "knee": 1, "ankle": 2}
        rows: dict[str, tuple[int, int, int]] = {"lean": (_RK["neg_q"], self.trunk_angle, 0),
                                                 "lean_rate": (_RK["neg_qd"], self.trunk_angle, 0)}
        scale = {"lean": 1.0, "lean_rate": 1.0}
        lists: list[int] = []
        for leg in self.legs:  # each signal of leg_signals, by its role
            for name, _level in leg_signals(leg, self.full[leg]):
                role = name[: -len(leg) - 1]
                if role in ("F_sol", "F_gas", "F_vas", "F_glu", "F_ham"):
                    m = (leg, role[2:])
                    rows[name], scale[name] = (_RK["raw_per"], self.a_force[m], 0), self.f_max[m]
                elif role in ("l_ta", "l_hfl", "l_ham"):
                    m = (leg, role[2:])
                    rows[name], scale[name] = (_RK["p_per"], self.i_l[m], 0), self.l_opt[m]
                elif role in ("knee", "knee_rate"):
                    rows[name], scale[name] = (_RK["q_diff" if role == "knee" else "qd_diff"], *self.knee[leg]), 1.0
                elif role == "load":  # the body weight is set at each call: it changes per episode
                    rows[name], scale[name] = (_RK["raw_sum_per"], len(lists), len(self.normal_force[leg])), 1.0
                    lists.extend(self.normal_force[leg])
                else:
                    assert role == "x", name
                    rows[name], scale[name] = (_RK["q_mean"], len(lists), len(self.contact_x[leg])), 1.0
                    lists.extend(self.contact_x[leg])
        sig_rows = [(rows[name][0], levels[level], rows[name][1], rows[name][2]) for name, level in self.signals]
        legs = []
        for leg in self.legs:
            sig = [S.get(f"{r}_{leg}", -1) for r in ("F_sol", "F_gas", "l_ta", "F_vas", "knee", "knee_rate", "load",
                                                      "x", "F_glu", "F_ham", "l_hfl", "l_ham")]
            u = [self.i_u.get((leg, r), -1) for r in _RESIDUAL_ROLES]
            legs.append([int(self.full[leg])] + sig + u)
        lay = np.array([len(self.signals), self.line.capacity, S["lean"], S["lean_rate"]]
                       + [v for row in legs for v in row] + [v for row in sig_rows for v in row] + lists, dtype=np.int32)
        consts = [MIN_SAMPLE_SPACING_S, STANCE_LOAD_BW, U_MIN, U_MAX, 0.0]
        dbl = np.array([getattr(self._gains, n) for n in _GAIN_ORDER]
                       + [DELAYS_S["hip"], DELAYS_S["knee"], DELAYS_S["ankle"]] + consts
                       + [scale[name] for name, _ in self.signals] + [0.0] * (2 * len(_RESIDUAL_ROLES)))
        #: where dbl keeps the residual's flag, the loads' scales and the residual
        at_scale = len(_GAIN_ORDER) + 3 + len(consts)
        self._at_has_residual = at_scale - 1
        self._at_load = [at_scale + S[f"load_{leg}"] for leg in self.legs]
        self._at_res = at_scale + len(self.signals)
        return lay, dbl

    def _call(self, advance: int, s: "State", raw: np.ndarray, p_out: np.ndarray, neural_out: np.ndarray | None) -> None:
        """One ``reflex_step`` call: ``p_out`` (a float64 copy of ``s.p``, or ``s.p``'s
        target) gets the excitations; with ``advance``, ``neural_out`` the new state."""
        lay, dbl = self._layout
        dbl[self._at_load] = self.body_weight_N
        if self.residual is not self._residual_of:  # the env sets a new mapping per action
            self._residual_of = self.residual
            dbl[self._at_has_residual] = 1.0 if self.residual else 0.0
            dbl[self._at_res:] = [self.residual.get(self.muscles[(leg, r)], 0.0) if (leg, r) in self.muscles else 0.0
                                  for leg in self.legs for r in _RESIDUAL_ROLES]
        neural = s.neural if s.neural is not None and len(s.neural) == self.size else None
        if neural is not None and not (neural.dtype == np.float64 and neural.flags.c_contiguous):
            neural = np.ascontiguousarray(neural, dtype=np.float64)
        p_in = s.p if (s.p.dtype == np.float64 and s.p.flags.c_contiguous) else np.ascontiguousarray(s.p, np.float64)
        nq = self.cs.aux_layout.q.stop
        r = raw.ctypes.data
        rc = self._fn(advance, float(s.t), r, r, r + 8 * nq, p_in.ctypes.data, p_out.ctypes.data,
                      neural.ctypes.data if neural is not None else None, int(neural is not None),
                      neural_out.ctypes.data if neural_out is not None else None, lay.ctypes.data, dbl.ctypes.data)
        if rc:  # pragma: no cover - the layout is this controller's own
            raise RuntimeError(f"reflex_step refused this controller's layout (code {rc})")

    @classmethod
    def for_env(cls, model: "Model", cs: "CompiledSystem", gains: dict | None) -> "ReflexController":
        """The controller of an env's person (``gains``: a mapping over the defaults, or None)."""
        return cls(model, cs, ReflexGains.from_mapping(dict(gains or {})))

    def check(self, neural: object, what: str) -> None:
        """Refuse a state's ``neural`` array that this controller did not write: None is
        taken (the line starts afresh at the next step)."""
        if neural is None:
            return
        n, K = self.line.size, self.line.capacity
        ok = (isinstance(neural, np.ndarray) and neural.shape == (self.size,) and neural.dtype.kind == "f"
              and bool(np.all(np.isfinite(neural))))
        if ok:
            count, head = neural[0], neural[1]
            ok = count == int(count) and 1 <= count <= K and head == int(head) and 0 <= head < K
            if ok:
                times = self.line._times(neural)[[(int(head) - k) % K for k in range(int(count))]]
                ok = bool(np.all(np.diff(times) < 0)) and set(neural[n::2].tolist()) <= {0.0, 1.0}
        if not ok:
            raise ValueError(f"{what}: its reflex controller's state (neural) is not one this env's reflex person "
                             f"writes: give None, or a finite float array of {self.size} whose delay line holds 1 to "
                             f"{K} samples in time order (a state get_state returned)")

    # ---- sensing ------------------------------------------------------------------------
    def sense(self, s: "State", aux: dict) -> np.ndarray:
        """The sensory signals at ``s`` (its kernel outputs ``aux``), in :attr:`signals`' order."""
        raw, q, qd = aux["raw"], aux["q"], aux["qd"]
        x = np.empty(len(self.signals))
        S = self.index

        def F(leg, m):
            return float(raw[self.a_force[(leg, m)]]) / self.f_max[(leg, m)]

        def lce(leg, m):
            return float(s.p[self.i_l[(leg, m)]]) / self.l_opt[(leg, m)]

        x[S["lean"]] = -float(q[self.trunk_angle])
        x[S["lean_rate"]] = -float(qd[self.trunk_angle])
        for leg in self.legs:
            if self.full[leg]:
                i, j = self.knee[leg]
                x[S[f"F_sol_{leg}"]], x[S[f"F_gas_{leg}"]], x[S[f"l_ta_{leg}"]] = F(leg, "sol"), F(leg, "gas"), \
                    lce(leg, "ta")
                x[S[f"F_vas_{leg}"]] = F(leg, "vas")
                x[S[f"knee_{leg}"]] = float(q[i] - q[j])
                x[S[f"knee_rate_{leg}"]] = float(qd[i] - qd[j])
            x[S[f"load_{leg}"]] = sum(float(raw[k]) for k in self.normal_force[leg]) / self.body_weight_N
            x[S[f"x_{leg}"]] = sum(float(q[k]) for k in self.contact_x[leg]) / len(self.contact_x[leg])
            x[S[f"F_glu_{leg}"]], x[S[f"F_ham_{leg}"]] = F(leg, "glu"), F(leg, "ham")
            x[S[f"l_hfl_{leg}"]], x[S[f"l_ham_{leg}"]] = lce(leg, "hfl"), lce(leg, "ham")
        return x

    # ---- the laws -----------------------------------------------------------------------
    def delayed(self, line: np.ndarray, t: float) -> dict[str, float]:
        """Every signal as its muscles' level senses it at ``t``: delayed by its level's delay."""
        out = {}
        for level, cols in self._cols.items():
            vals = self.line.at(line, t - DELAYS_S[level], cols)
            out.update({self.signals[c][0]: float(v) for c, v in zip(cols, vals)})
        return out

    def laws(self, d: dict[str, float], stance: dict[str, bool], lean_takeoff: dict[str, float]) -> dict:
        """Each muscle's excitation (keyed as :attr:`muscles`) from the delayed signals ``d``,
        each leg's phase and its lean at take-off."""
        g = self.gains
        pos = lambda v: v if v > 0.0 else 0.0  # noqa: E731
        u = {}
        double = all(stance.values())
        pd = g.kp_trunk * (d["lean"] - g.lean_ref_rad) + g.kd_trunk * d["lean_rate"]
        a, b = self.legs
        for leg, other in ((a, b), (b, a)):
            trailing = double and d[f"x_{leg}"] < d[f"x_{other}"]
            if stance[leg]:
                load = g.k_bw * d[f"load_{leg}"]
                glu = g.p_hip_stance + g.K_glu * pos(pd) * load
                ham = g.p_hip_stance + g.K_ham * pos(pd) * load
                hfl = g.p_hip_stance + g.K_hfl * pos(-pd) * load
                if trailing:
                    glu -= g.delta_s
                    hfl += g.delta_s
                if not self.full[leg]:
                    glu += g.knee_lock * d[f"load_{leg}"]
                    ham += g.knee_lock * d[f"load_{leg}"]
            else:
                hfl = (g.p_hfl_swing + g.k_lean * (lean_takeoff[leg] - g.lean_ref_rad)
                       + g.G_hfl * pos(d[f"l_hfl_{leg}"] - g.l_off_hfl) - g.G_ham_hfl * pos(d[f"l_ham_{leg}"] - g.l_off_ham))
                glu = g.p_glu_swing + g.G_glu_swing * d[f"F_glu_{leg}"]
                ham = g.p_ham_swing + g.G_ham_swing * d[f"F_ham_{leg}"]
            u[(leg, "glu")], u[(leg, "ham")], u[(leg, "hfl")] = glu, ham, hfl
            if not self.full[leg]:
                continue
            ta_length = g.G_ta * pos(d[f"l_ta_{leg}"] - g.l_off_ta)
            if stance[leg]:
                u[(leg, "sol")] = g.p_sol + g.G_sol * d[f"F_sol_{leg}"]
                u[(leg, "gas")] = g.p_gas + g.G_gas * d[f"F_gas_{leg}"]
                u[(leg, "ta")] = g.p_ta + ta_length - g.G_sol_ta * d[f"F_sol_{leg}"]
                overext = pos(g.knee_off_rad - d[f"knee_{leg}"]) if d[f"knee_rate_{leg}"] < 0.0 else 0.0
                vas = g.p_vas + g.G_vas * d[f"F_vas_{leg}"] - g.k_knee_overext * overext
                if trailing:
                    vas -= g.k_bw * d[f"load_{other}"]
                u[(leg, "vas")] = vas
            else:
                u[(leg, "sol")], u[(leg, "gas")], u[(leg, "vas")] = g.p_sol, g.p_gas, g.p_vas
                u[(leg, "ta")] = g.p_ta + ta_length
        if self.residual:
            u = {k: v + self.residual.get(self.muscles[k], 0.0) for k, v in u.items()}
        return {k: (min(v, U_MAX) if v >= U_MIN else U_MIN) for k, v in u.items()}  # NaN -> U_MIN

    # ---- the step -----------------------------------------------------------------------
    def advance(self, s: "State", aux: dict) -> None:
        """Sample ``s`` (its kernel outputs ``aux``), update the state's ``neural`` array and
        write the excitations for the next step into ``s.p``, in place."""
        if self.compiled:
            raw = aux["raw"]
            if not (raw.flags.c_contiguous and raw.dtype == np.float64):
                raw = np.ascontiguousarray(raw, dtype=np.float64)
            p, neural = np.array(s.p, dtype=np.float64), np.empty(self.size)
            self._call(1, s, raw, p, neural)
            s.p, s.neural = p, neural
            s.clear_cache()
            return
        x = self.sense(s, aux)
        n = self.line.size
        if s.neural is None or len(s.neural) != self.size:
            line = self.line.start(s.t, x)
            flags = np.array([v for leg in self.legs
                              for v in (x[self.index[f"load_{leg}"]] > STANCE_LOAD_BW, x[self.index["lean"]])],
                             dtype=float)
        else:
            line = self.line.push(s.neural[:n], s.t, x)
            flags = s.neural[n:].copy()
        d = self.delayed(line, s.t)
        for k, leg in enumerate(self.legs):
            now = d[f"load_{leg}"] > STANCE_LOAD_BW
            if flags[2 * k] and not now:  # take-off: keep the lean
                flags[2 * k + 1] = d["lean"]
            flags[2 * k] = float(now)
        p = s.p.copy()
        self._write(d, flags, p)
        s.p = p
        s.neural = np.concatenate([line, flags])
        s.clear_cache()

    def excite(self, s: "State", p: np.ndarray) -> None:
        """Write into ``p`` the excitations for the step that starts at ``s``: the laws on
        the signals and phases ``s.neural`` holds, as :meth:`advance` wrote them at the end
        of the step before, with the :attr:`residual` in force now (an env calls it after
        each action, so that a residual acts from the control step's first solver step).
        Nothing is written before the first step (no ``neural`` yet)."""
        if s.neural is None or len(s.neural) != self.size:
            return
        if self.compiled:
            if not (p.flags.c_contiguous and p.dtype == np.float64 and p.flags.writeable):
                raise ValueError("ReflexController.excite: p must be a writeable C-contiguous float64 array")
            self._call(0, s, np.zeros(1), p, None)
            return
        n = self.line.size
        self._write(self.delayed(s.neural[:n], s.t), s.neural[n:], p)

    def _write(self, d: dict[str, float], flags: np.ndarray, p: np.ndarray) -> None:
        """The laws' excitations on the delayed signals ``d`` and the legs' phase ``flags``, into ``p``."""
        stance = {leg: bool(flags[2 * k]) for k, leg in enumerate(self.legs)}
        takeoff = {leg: float(flags[2 * k + 1]) for k, leg in enumerate(self.legs)}
        for k, v in self.laws(d, stance, takeoff).items():
            p[self.i_u[k]] = v
