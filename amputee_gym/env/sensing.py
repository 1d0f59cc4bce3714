"""What a policy senses on the trunk walker: the knee's own sensors, noise and latency.

**The knee's sensors** (``AmputeeWalkTrunkEnv(observation="knee_sensors")``, the default
of the ``damping`` mode): what a microprocessor knee measures on the prosthesis, and
nothing of the rest of the body (not the centre of mass, not the other leg):

| entry | what | unit |
|---|---|---|
| ``knee.angle``, ``knee.rate`` | the prosthetic knee's flexion from standing, and its rate | rad, rad/s |
| ``pylon.axial_load`` | the pylon's axial compression per body weight: the prosthetic foot's ground reaction along the pylon's axis (the foot's 0.6 kg of inertia neglected) | - |
| ``shank.angle``, ``shank.rate`` | the pylon's angle from the vertical (+ leaning back, as ``hat.angle``) and its rate: a shank IMU's gyroscope, integrated | rad, rad/s |
| ``shank.acc_axial``, ``shank.acc_normal`` | the specific force a − g at the pylon's centre, along its axis (up) and normal to it (forward): a shank IMU's accelerometer | m/s² |

The acceleration is the solver's: the pylon centre's velocity differentiated along the
state's own rates, (q̇(z + ε ż, ż + ε z̈) − q̇(z, ż)) / ε with ε = 1e-7 s.

**Noise and latency** (``sensing={"noise_std": ..., "latency_steps": k}``): the policy
sees the observation of k control steps before (the reset's observation until the
buffer fills) plus Gaussian noise of standard deviation ``noise_std``: one number for
every entry, or a mapping of entry names to numbers (entries not named: none), in each
entry's unit. The noise is drawn from its own generator, seeded from the reset's seed,
so it leaves the env's own draws (start noise, command, push, randomisation) as they
were.
"""

from __future__ import annotations

import math
import reprlib
from collections import deque
from typing import Any

import numpy as np

from ..finite import is_number
from .observations import Layout, ObservationEntry

#: the knee's sensors: (name, unit, meaning), in the observation's order
KNEE_SENSORS = (
    ObservationEntry("knee.angle", "rad", "the prosthetic knee's flexion from standing"),
    ObservationEntry("knee.rate", "rad/s", "its rate"),
    # the load is the foot's contact forces (their penetration of the terrain) per body
    # weight (a drawn payload's); the accelerations are the dynamics', contacts included
    ObservationEntry("pylon.axial_load", "1", "the pylon's axial compression per body weight",
                     ("sim", "terrain", "randomized")),
    ObservationEntry("shank.angle", "rad", "the pylon's angle from the vertical (+ leaning back)"),
    ObservationEntry("shank.rate", "rad/s", "its rate (a shank IMU's gyroscope)"),
    ObservationEntry("shank.acc_axial", "m/s²", "the specific force at the pylon's centre along its axis",
                     ("sim", "terrain")),
    ObservationEntry("shank.acc_normal", "m/s²", "the specific force normal to the axis (forward)",
                     ("sim", "terrain")),
)
KNEE_SENSOR_NAMES = tuple(e.name for e in KNEE_SENSORS)
OBSERVATIONS = ("full", "knee_sensors")
#: the most control steps of latency accepted
MAX_LATENCY_STEPS = 50
#: the noise generator's stream, beside the reset's seed
NOISE_STREAM = 0x5E45
#: the time step [s] of the acceleration's directional difference
ACCELERATION_EPS_S = 1e-7
_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = 60


class KneeSensors(Layout):
    """Reads :data:`KNEE_SENSOR_NAMES` from a trunk walker's state: built from its model,
    its compiled system, the q indices (thigh angle, pylon angle) of the prosthetic
    knee and the knee's standing flexion [rad], and the aux indices of the prosthetic
    foot's contacts' ground reaction (x and y)."""

    def __init__(self, m, cs, knee_indices: tuple[int, int], knee_standing_rad: float, grf_x: list[int],
                 grf_y: list[int]) -> None:
        self._set_entries(list(KNEE_SENSORS))
        self._cs = cs
        pylon = m.element(m.walker.part("pylon"))
        top, centre, bottom = pylon.nodes
        self._i_theta = cs.index(centre, "theta")
        self._i_top = (cs.index(top, "x"), cs.index(top, "y"))
        self._i_bottom = (cs.index(bottom, "x"), cs.index(bottom, "y"))
        self._i_centre = (cs.index(centre, "x"), cs.index(centre, "y"))
        self._i_knee = tuple(knee_indices)
        self._knee0 = float(knee_standing_rad)
        self._gx, self._gy = list(grf_x), list(grf_y)
        self._g = float(m.gravity)

    def read(self, s, aux: dict, weight_N: float) -> np.ndarray:
        """The sensors at the simulator state ``s`` with its ``aux``, the ground reaction
        per body weight ``weight_N`` [N]."""
        q, qd, raw = aux["q"], aux["qd"], aux["raw"]
        i, j = self._i_knee
        (tx, ty), (bx, by) = self._i_top, self._i_bottom
        ux, uy = q[tx] - q[bx], q[ty] - q[by]
        L = math.hypot(ux, uy)
        ux, uy = ux / L, uy / L  # the pylon's axis, ankle to knee
        nx, ny = uy, -ux  # normal to it, forward when upright
        fx, fy = float(sum(raw[k] for k in self._gx)), float(sum(raw[k] for k in self._gy))
        eps = ACCELERATION_EPS_S
        qd2 = self._cs.aux(s.z + eps * s.zd, s.zd + eps * s.zdd, s.p)["qd"]
        cx, cy = self._i_centre
        ax, ay = (qd2[cx] - qd[cx]) / eps, (qd2[cy] - qd[cy]) / eps
        sx, sy = ax, ay + self._g  # specific force: a − g, g = (0, −g)
        return np.array([q[i] - q[j] - self._knee0, qd[i] - qd[j], (fx * ux + fy * uy) / weight_N,
                         q[self._i_theta], qd[self._i_theta], sx * ux + sy * uy, sx * nx + sy * ny])


#: the largest noise std, in each entry's unit: well past any entry's range (a contact
#: force per body weight, an angle, a speed), short of turning the observation into noise's
MAX_NOISE_STD = 1e3


class Sensing:
    """Noise and latency on the observation: :meth:`reset` with the episode's first
    observation and generator, then :meth:`observe` each step's true observation."""

    def __init__(self, spec: Any, names: tuple[str, ...]) -> None:
        where = f"sensing={_REPR.repr(spec)}"
        if not isinstance(spec, dict):
            raise ValueError(f"{where} must be a mapping {{'noise_std': std or {{entry: std}}, 'latency_steps': k}}, "
                             "or None")
        unknown = sorted(str(k) for k in spec if k not in ("noise_std", "latency_steps"))
        if unknown:
            raise ValueError(f"{where}: unknown keys {unknown}; valid: noise_std, latency_steps")
        k = spec.get("latency_steps", 0)
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k <= MAX_LATENCY_STEPS:
            raise ValueError(f"{where}: latency_steps must be a whole number of control steps in "
                             f"[0, {MAX_LATENCY_STEPS}]")
        std = spec.get("noise_std", 0.0)
        sigma = np.zeros(len(names))
        if isinstance(std, dict):
            bad = sorted(str(n) for n in std if n not in names)
            if bad:
                raise ValueError(f"{where}: noise_std names {bad}, which are not observation entries; entries: "
                                 f"{list(names)}")
            for n, v in std.items():
                if not (is_number(v) and 0 <= v <= MAX_NOISE_STD):
                    raise ValueError(f"{where}: noise_std[{n!r}] must be a number in [0, {MAX_NOISE_STD:g}] (the "
                                     "entry's unit)")
                sigma[names.index(n)] = float(v)
        elif is_number(std) and 0 <= std <= MAX_NOISE_STD:
            sigma[:] = float(std)
        else:
            raise ValueError(f"{where}: noise_std must be a number in [0, {MAX_NOISE_STD:g}], or a mapping of "
                             f"observation entries to such numbers (each entry's unit)")
        self.latency_steps = int(k)
        self.noise_std = sigma
        self._buf: deque[np.ndarray] = deque(maxlen=self.latency_steps + 1)
        self._rng = np.random.default_rng(0)
        self._last = np.zeros(len(names))

    def reset(self, obs: np.ndarray, seed: int | None) -> np.ndarray:
        """Start an episode; a reset with a seed reseeds the noise from it (one without
        continues the noise's own stream)."""
        if seed is not None:
            self._rng = np.random.default_rng((int(seed), NOISE_STREAM))
        self._buf.clear()
        for _ in range(self.latency_steps + 1):
            self._buf.append(obs.copy())
        return self._noisy(obs)

    def observe(self, obs: np.ndarray) -> np.ndarray:
        """The policy's observation after the true ``obs`` of this step."""
        self._buf.append(obs.copy())
        return self._noisy(self._buf[0])

    def _noisy(self, obs: np.ndarray) -> np.ndarray:
        out = obs.copy() if not self.noise_std.any() else obs + self._rng.standard_normal(obs.shape) * self.noise_std
        self._last = out.copy()
        return out

    def get_state(self) -> dict[str, Any]:
        """The buffer, the noise generator and the last observation given (copies)."""
        return {"buffer": [b.copy() for b in self._buf], "rng": self._rng.bit_generator.state,
                "last": self._last.copy()}

    def set_state(self, st: dict[str, Any]) -> np.ndarray:
        """Restore :meth:`get_state`'s state; returns the observation given then."""
        self._buf.clear()
        for b in st["buffer"]:
            self._buf.append(b.copy())
        self._rng.bit_generator.state = st["rng"]
        self._last = st["last"].copy()
        return self._last.copy()
