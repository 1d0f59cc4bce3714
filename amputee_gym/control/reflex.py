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

The residual thigh's GLU, HAM and HFL follow the same hip laws on the prosthetic leg's load.
The prosthetic knee is passive, so its stance needs the hip's extension: in prosthetic stance
the residual GLU and HAM get ``knee_lock`` × the leg's load on top (the passive knee's rule;
Thatte & Geyer's knee was powered, so their laws have none). Its value is tuned.

The controller's state (the delay line, each leg's phase and take-off lean) is the
simulator state's ``neural`` array, so that saving and restoring an episode continues bit
for bit.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import TYPE_CHECKING

import numpy as np

from ..finite import is_number

if TYPE_CHECKING:
    from ..equations.compiled import CompiledSystem
    from ..env.trunk_body import TrunkBody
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

#: the sensory signals, each with its joint level (so its delay)
SIGNALS = (
    ("F_sol", "ankle"), ("F_gas", "ankle"), ("l_ta", "ankle"),
    ("F_vas", "knee"), ("knee", "knee"), ("knee_rate", "knee"),
    ("lean", "hip"), ("lean_rate", "hip"), ("load_sound", "hip"), ("load_prosthetic", "hip"),
    ("x_sound", "hip"), ("x_prosthetic", "hip"),
    ("F_glu_sound", "hip"), ("F_ham_sound", "hip"), ("l_hfl_sound", "hip"), ("l_ham_sound", "hip"),
    ("F_glu_prosthetic", "hip"), ("F_ham_prosthetic", "hip"), ("l_hfl_prosthetic", "hip"),
    ("l_ham_prosthetic", "hip"),
)
_S = {name: k for k, (name, _) in enumerate(SIGNALS)}
#: the muscle elements the laws drive, by (side, muscle)
MUSCLES = {("sound", "sol"): "sol_sound", ("sound", "ta"): "ta_sound", ("sound", "gas"): "gas_sound",
           ("sound", "vas"): "vas_sound", ("sound", "ham"): "ham_sound", ("sound", "glu"): "glu_sound",
           ("sound", "hfl"): "hfl_sound", ("prosthetic", "glu"): "glu_residual",
           ("prosthetic", "hfl"): "hfl_residual", ("prosthetic", "ham"): "ham_residual"}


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
    (its ``model`` and the env's ``body``), with ``gains``. The simulator calls
    :meth:`advance` after each solver step."""

    def __init__(self, model: "Model", cs: "CompiledSystem", body: "TrunkBody", gains: ReflexGains | None = None,
                 body_weight_N: float | None = None):
        names = {el.name: el for el in model.elements if getattr(el, "MUSCLE", False)}
        missing = sorted(set(MUSCLES.values()) - set(names))
        if missing:
            raise ValueError(f"the reflex person needs the muscles {missing}, which model {model.name!r} lacks")
        self.gains = gains or ReflexGains()
        L = cs.aux_layout
        self.i_u = {k: cs.param(f"{n}.excitation") for k, n in MUSCLES.items()}
        self.i_l = {k: cs.param(f"{n}.fiber_length") for k, n in MUSCLES.items()}
        self.a_force = {k: L.index(f"{n}.tendon_force") for k, n in MUSCLES.items()}
        self.f_max = {k: float(names[n].max_isometric_force) for k, n in MUSCLES.items()}
        self.l_opt = {k: float(names[n].optimal_fiber_length) for k, n in MUSCLES.items()}
        #: the weight [N] that normalises the legs' loads: the episode's (the env sets it
        #: at each reset and restore, after its body draws)
        self.body_weight_N = float(body_weight_N) if body_weight_N is not None else float(
            sum(el.m for el in model.elements if getattr(el, "m", None)) * model.gravity)
        self.cs, self.body = cs, body
        self.knee_angle = body.joint_angle["knee_sound"]
        self.knee_rate = body.joint_rate["knee_sound"]
        self.knee_standing = float(body.standing["knee_sound"])
        self.line = DelayLine(len(SIGNALS))
        #: the state array: the delay line, then per leg (sound, prosthetic) its stance
        #: flag and its lean at take-off [rad]
        self.size = self.line.size + 4
        self._cols = {level: np.array([k for k, (_, lv) in enumerate(SIGNALS) if lv == level], dtype=np.intp)
                      for level in DELAYS_S}

    @classmethod
    def for_env(cls, model: "Model", cs: "CompiledSystem", body: "TrunkBody", gains: dict | None) -> "ReflexController":
        """The controller of an env's person (``gains``: a mapping over the defaults, or None)."""
        return cls(model, cs, body, ReflexGains.from_mapping(dict(gains or {})))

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
        """The sensory signals at ``s`` (its kernel outputs ``aux``), in :data:`SIGNALS`' order."""
        raw, q, qd = aux["raw"], aux["q"], aux["qd"]
        body = self.body
        x = np.empty(len(SIGNALS))

        def F(side, m):
            return float(raw[self.a_force[(side, m)]]) / self.f_max[(side, m)]

        def lce(side, m):
            return float(s.p[self.i_l[(side, m)]]) / self.l_opt[(side, m)]

        x[_S["F_sol"]], x[_S["F_gas"]], x[_S["l_ta"]] = F("sound", "sol"), F("sound", "gas"), lce("sound", "ta")
        x[_S["F_vas"]] = F("sound", "vas")
        x[_S["knee"]] = float(raw[self.knee_angle]) - self.knee_standing
        x[_S["knee_rate"]] = float(raw[self.knee_rate])
        x[_S["lean"]] = -float(q[body.trunk_angle_index])
        x[_S["lean_rate"]] = -float(qd[body.trunk_angle_index])
        loads = body.foot_loads(raw)
        for side in ("sound", "prosthetic"):
            x[_S[f"load_{side}"]] = loads[side] / self.body_weight_N
            x[_S[f"x_{side}"]] = float(np.mean([q[body.contact_x[c]] for c in body.contacts[side]]))
            x[_S[f"F_glu_{side}"]], x[_S[f"F_ham_{side}"]] = F(side, "glu"), F(side, "ham")
            x[_S[f"l_hfl_{side}"]], x[_S[f"l_ham_{side}"]] = lce(side, "hfl"), lce(side, "ham")
        return x

    # ---- the laws -----------------------------------------------------------------------
    def delayed(self, line: np.ndarray, t: float) -> dict[str, float]:
        """Every signal as its muscles' level senses it at ``t``: delayed by its level's delay."""
        out = {}
        for level, cols in self._cols.items():
            vals = self.line.at(line, t - DELAYS_S[level], cols)
            out.update({SIGNALS[c][0]: float(v) for c, v in zip(cols, vals)})
        return out

    def laws(self, d: dict[str, float], stance: dict[str, bool], lean_takeoff: dict[str, float]) -> dict:
        """Each muscle's excitation (keyed as :data:`MUSCLES`) from the delayed signals ``d``,
        each leg's phase and its lean at take-off."""
        g = self.gains
        pos = lambda v: v if v > 0.0 else 0.0  # noqa: E731
        u = {}
        double = stance["sound"] and stance["prosthetic"]
        pd = g.kp_trunk * (d["lean"] - g.lean_ref_rad) + g.kd_trunk * d["lean_rate"]
        for side, other in (("sound", "prosthetic"), ("prosthetic", "sound")):
            trailing = double and d[f"x_{side}"] < d[f"x_{other}"]
            if stance[side]:
                load = g.k_bw * d[f"load_{side}"]
                glu = g.p_hip_stance + g.K_glu * pos(pd) * load
                ham = g.p_hip_stance + g.K_ham * pos(pd) * load
                hfl = g.p_hip_stance + g.K_hfl * pos(-pd) * load
                if trailing:
                    glu -= g.delta_s
                    hfl += g.delta_s
                if side == "prosthetic":
                    glu += g.knee_lock * d["load_prosthetic"]
                    ham += g.knee_lock * d["load_prosthetic"]
            else:
                hfl = (g.p_hfl_swing + g.k_lean * (lean_takeoff[side] - g.lean_ref_rad)
                       + g.G_hfl * pos(d[f"l_hfl_{side}"] - g.l_off_hfl) - g.G_ham_hfl * pos(d[f"l_ham_{side}"] - g.l_off_ham))
                glu = g.p_glu_swing + g.G_glu_swing * d[f"F_glu_{side}"]
                ham = g.p_ham_swing + g.G_ham_swing * d[f"F_ham_{side}"]
            u[(side, "glu")], u[(side, "ham")], u[(side, "hfl")] = glu, ham, hfl
        ta_length = g.G_ta * pos(d["l_ta"] - g.l_off_ta)
        if stance["sound"]:
            u[("sound", "sol")] = g.p_sol + g.G_sol * d["F_sol"]
            u[("sound", "gas")] = g.p_gas + g.G_gas * d["F_gas"]
            u[("sound", "ta")] = g.p_ta + ta_length - g.G_sol_ta * d["F_sol"]
            overext = pos(g.knee_off_rad - d["knee"]) if d["knee_rate"] < 0.0 else 0.0
            vas = g.p_vas + g.G_vas * d["F_vas"] - g.k_knee_overext * overext
            if double and d["x_sound"] < d["x_prosthetic"]:
                vas -= g.k_bw * d["load_prosthetic"]
            u[("sound", "vas")] = vas
        else:
            u[("sound", "sol")], u[("sound", "gas")], u[("sound", "vas")] = g.p_sol, g.p_gas, g.p_vas
            u[("sound", "ta")] = g.p_ta + ta_length
        return {k: (min(v, U_MAX) if v >= U_MIN else U_MIN) for k, v in u.items()}  # NaN -> U_MIN

    # ---- the step -----------------------------------------------------------------------
    def advance(self, s: "State", aux: dict) -> None:
        """Sample ``s`` (its kernel outputs ``aux``), update the state's ``neural`` array and
        write the excitations for the next step into ``s.p``, in place."""
        x = self.sense(s, aux)
        n = self.line.size
        if s.neural is None or len(s.neural) != self.size:
            line = self.line.start(s.t, x)
            flags = np.array([x[_S["load_sound"]] > STANCE_LOAD_BW, x[_S["lean"]],
                              x[_S["load_prosthetic"]] > STANCE_LOAD_BW, x[_S["lean"]]], dtype=float)
        else:
            line = self.line.push(s.neural[:n], s.t, x)
            flags = s.neural[n:].copy()
        d = self.delayed(line, s.t)
        stance, takeoff = {}, {}
        for k, side in enumerate(("sound", "prosthetic")):
            now = d[f"load_{side}"] > STANCE_LOAD_BW
            if flags[2 * k] and not now:  # take-off: keep the lean
                flags[2 * k + 1] = d["lean"]
            flags[2 * k] = float(now)
            stance[side], takeoff[side] = now, float(flags[2 * k + 1])
        u = self.laws(d, stance, takeoff)
        p = s.p.copy()
        for k, v in u.items():
            p[self.i_u[k]] = v
        s.p = p
        s.neural = np.concatenate([line, flags])
        s.clear_cache()
