"""The muscle walker's action modes and observation (``AmputeeWalkTrunk-v1`` with a model
of muscle elements M, such as ``amputee_walker_muscle``).

| mode | entries |
|---|---|
| ``excitations`` | each muscle's excitation u = (a + 1)/2 ∈ [0, 1], in the model's order |
| ``excitations+damping`` | the excitations, then the hydraulic's c_flex and c_ext (``damping_bounds``) |
| ``excitations_residual`` | per muscle the reflex person drives, an excitation added to the person's (±``residual_fraction``, default 0.3) |
| ``excitations_residual+damping`` | those, then c_flex and c_ext |

The full observation ends, for each muscle in the model's order, with its activation
``muscle.<name>.activation`` [0, 1], its fibre length ``muscle.<name>.fiber_length`` per
optimal fibre length, and its tendon force ``muscle.<name>.force`` per maximum isometric
force (:class:`MuscleReadout`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .actions import ActionMode, Damping, register_action_mode
from .observations import ObservationEntry

if TYPE_CHECKING:
    from ..equations.compiled import CompiledSystem
    from ..model.model import Model


def muscle_elements(model: "Model") -> list:
    """The model's muscle elements (``Element.MUSCLE``), in the file's order."""
    return [el for el in model.elements if el.MUSCLE]


class Excitations(ActionMode):
    """One entry per muscle: its excitation u = (a + 1)/2, so that −1 leaves it at rest
    and +1 excites it fully."""

    name = "excitations"

    def __init__(self, names: list[str], params: list[int]):
        self.muscles = tuple(names)
        self.params = np.asarray(params, dtype=np.intp)
        self.size = len(names)
        self.names = tuple(f"excitation.{n}" for n in names)

    @classmethod
    def build(cls, model, cs, options):
        muscles = muscle_elements(model)
        if not muscles:
            raise ValueError(f"model {model.name!r} has no muscle elements (type M or MD); the excitations modes "
                             "need a muscle walker such as model='amputee_walker_muscle'")
        return cls([el.name for el in muscles], [cs.param(f"{el.name}.excitation") for el in muscles])

    def apply(self, a, p):
        p[self.params] = [0.5 * (x + 1.0) for x in a]

    def nominal(self):
        return [-1.0] * self.size

    def describe(self):
        return [(n, "[0, 1]", "-") for n in self.names]


#: the ``excitations_residual`` modes' default reach: a residual entry of ±1 adds ±0.3 to a
#: muscle's excitation (the trunk env's ``residual_fraction``, a number, sets it per env)
EXCITATION_RESIDUAL_FRACTION = 0.3


class ExcitationResidual(ActionMode):
    """One entry per muscle the reflex person drives (the walker map's, in the model's
    order): an excitation a · f added to the person's at every solver step of the control
    step, the sum clipped to the excitations' range (f the env's ``residual_fraction``,
    default :data:`EXCITATION_RESIDUAL_FRACTION`). The person's laws and delays stay; the
    env hands :attr:`residual` to the person after each action."""

    name = "excitations_residual"

    def __init__(self, names: list[str], fraction: float):
        self.muscles = tuple(names)
        self.size = len(names)
        self.names = tuple(f"residual.{n}" for n in names)
        self.fraction = float(fraction)
        #: the last action's residual excitation per muscle element
        self.residual: dict[str, float] = {}

    @classmethod
    def build(cls, model, cs, options):
        w = model.walker
        driven = {name for leg in (w.legs if w is not None else ()) for _role, name in leg.muscles}
        names = [el.name for el in muscle_elements(model) if el.name in driven]
        if not names:
            raise ValueError(f"model {model.name!r} names no muscles in its walker map (walker.legs.*.muscles); the "
                             "excitations_residual modes add to the reflex person's excitations, on a muscle walker "
                             "such as model='amputee_walker_muscle'")
        f = options.get("residual_fraction")
        return cls(names, EXCITATION_RESIDUAL_FRACTION if f is None else f)

    def apply(self, a, p):
        self.residual = {n: self.fraction * x for n, x in zip(self.muscles, a)}

    def nominal(self):
        return [0.0] * self.size

    def describe(self):
        return [(n, f"±{self.fraction:g} on the reflex person's excitation", "-") for n in self.names]


class MuscleReadout:
    """The observation's muscle entries: their names and units, and their values at a
    state's parameters ``p`` and kernel outputs ``raw``."""

    def __init__(self, model: "Model", cs: "CompiledSystem"):
        muscles = muscle_elements(model)
        L = cs.aux_layout
        e = ObservationEntry
        self.entries: list[ObservationEntry] = []
        for el in muscles:
            n = el.name
            self.entries += [e(f"muscle.{n}.activation", "1", f"the {n} muscle's activation"),
                             e(f"muscle.{n}.fiber_length", "l_opt", "its fibre length per optimal fibre length"),
                             e(f"muscle.{n}.force", "F_max", "its tendon force per maximum isometric force")]
        self._a = np.array([cs.param(f"{el.name}.activation") for el in muscles], dtype=np.intp)
        self._l = np.array([cs.param(f"{el.name}.fiber_length") for el in muscles], dtype=np.intp)
        self._f = np.array([L.index(f"{el.name}.tendon_force") for el in muscles], dtype=np.intp)
        self._l_opt = np.array([el.optimal_fiber_length for el in muscles])
        self._f_max = np.array([el.max_isometric_force for el in muscles])

    def __len__(self) -> int:
        return len(self.entries)

    def read(self, p: np.ndarray, raw: np.ndarray) -> np.ndarray:
        out = np.empty((len(self._a), 3))
        out[:, 0] = p[self._a]
        out[:, 1] = p[self._l] / self._l_opt
        out[:, 2] = raw[self._f] / self._f_max
        return out.reshape(-1)


register_action_mode("AmputeeWalkTrunk", "excitations", Excitations)
register_action_mode("AmputeeWalkTrunk", "excitations+damping", Excitations, Damping)
register_action_mode("AmputeeWalkTrunk", "excitations_residual", ExcitationResidual)
register_action_mode("AmputeeWalkTrunk", "excitations_residual+damping", ExcitationResidual, Damping)
#: the modes that drive a muscle walker's muscles
EXCITATION_MODES = ("excitations", "excitations+damping")
#: the modes in which the reflex person walks and the agent adds to its excitations
EXCITATION_RESIDUAL_MODES = ("excitations_residual", "excitations_residual+damping")
