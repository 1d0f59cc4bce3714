"""The walker's description: its legs, hip node, leg length, actuators and body map.

A model file's ``walker:`` section says which elements form each leg (from thigh to
foot, keyed by the foot pin's name), where the hip is, and the leg length [m] that
the fall heights are measured in. Its body map (``parts:`` and ``joint_actuators:``)
names the elements that code looks up by role, so that no element name lives in the
code: the envs, the scripted person and the randomisation find the trunk, the pylon,
the payload, the push and each joint's actuator there. Models that are not walkers
(the pendulums, the four-bar) have none. The section shapes no equation: it is not
part of the equation cache key.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from ..finite import is_number
from .elements import MAX_PARAMETER, Element
from .model import ModelError, names_repr, short_repr

if TYPE_CHECKING:
    from .model import Model

#: the fields of a ``walker:`` section
WALKER_FIELDS = ("legs", "hip_node", "leg_length_m", "symmetric", "torque_actuators", "body_mass_kg", "height_m",
                 "parts", "joint_actuators")

#: the roles of ``walker.parts``: role -> (the element types it may be, its node
#: count or None for any, what code uses it for)
PART_ROLES: dict[str, tuple[tuple[str, ...], int | None, str]] = {
    "trunk": (("R",), None, "the trunk (HAT): its mass, and with three nodes its angle from the vertical"),
    "payload": (("R",), 1, "a point mass with a runtime mass (the body-mass randomisation)"),
    "push": (("E",), None, "the external force element a push acts through"),
    "pylon": (("R", "F", "S", "D", "O"), None, "the prosthesis's pylon, a segment of a leg (its knee's lower "
              "frame and its axial load)"),
    "prosthetic_ankle_spring": (("K",), None, "the prosthetic foot's ankle spring (its angle, its stiffness)"),
}
#: the roles of a leg's ``muscles`` map (``walker.legs.<foot>.muscles``): Geyer & Herr's
#: (2010) seven units, which the reflex person drives (element types M or MD)
MUSCLE_ROLES: dict[str, str] = {
    "sol": "soleus (ankle)", "ta": "tibialis anterior (ankle)", "gas": "gastrocnemius (ankle and knee)",
    "vas": "vasti (knee)", "ham": "hamstrings (hip, and knee where the leg has one)", "glu": "glutei (hip)",
    "hfl": "hip flexors (hip)",
}
#: the roles of ``walker.joint_actuators``: each joint's PD actuator (type P)
JOINT_ACTUATOR_ROLES: dict[str, str] = {
    "hip_sound": "the sound hip's muscle",
    "hip_prosthetic": "the residual hip's muscle",
    "knee_sound": "the sound knee's muscle",
    "ankle_sound": "the sound ankle's muscle",
    "ankle_sound_balance": "the sound ankle's balance PD on the shank's angle against the world",
}


def is_axis_body(el: Element) -> bool:
    """Whether ``el`` is a body with an axis and a centre node (R or F with three
    nodes, S, D, O): the segments whose angle is a leg's joint angle."""
    return el.is_segment


@dataclass(frozen=True)
class Leg:
    """One leg: its ``label`` ("sound", "prosthetic", "left", ...), the name of its
    foot pin, its element names from thigh to foot, and which of them are bodies with
    an axis (:func:`is_axis_body`), in the same order."""

    label: str
    foot: str
    segments: tuple[str, ...]
    axis_segments: tuple[str, ...]
    #: the foot's ground contact elements (G), heel first, for a foot with contact
    #: forces; empty for a point foot, whose foot is the pin ``foot``
    contacts: tuple[str, ...] = ()
    #: (role, muscle element) pairs of the leg's muscles (:data:`MUSCLE_ROLES`)
    muscles: tuple[tuple[str, str], ...] = ()

    def muscle(self, role: str) -> str | None:
        """The leg's muscle element for ``role`` (:data:`MUSCLE_ROLES`), or None where it has none."""
        return dict(self.muscles).get(role)

    @property
    def thigh(self) -> str:
        """The first segment (a body with an axis)."""
        return self.segments[0]

    @property
    def foot_segment(self) -> str | None:
        """The foot's body: the last segment of a leg of three or more (thigh, shank,
        ..., foot), else None."""
        return self.segments[-1] if len(self.segments) >= 3 else None

    @property
    def shank(self) -> str | None:
        """The second segment when it is a body with an axis (the leg has a knee), else None."""
        if len(self.segments) >= 2 and self.segments[1] in self.axis_segments:
            return self.segments[1]
        return None


def make_leg(label: str, foot: str, segments: tuple[str, ...] | list[str], elements: list[Element],
             contacts: tuple[str, ...] | list[str] = (), muscles: dict[str, str] | None = None) -> Leg:
    """A :class:`Leg` whose ``axis_segments`` are read from ``elements`` (names not
    among them are left for :meth:`Walker.validate` to report)."""
    by_name = {el.name: el for el in elements}
    segs = tuple(segments)
    return Leg(label=label, foot=foot, segments=segs,
               axis_segments=tuple(s for s in segs if s in by_name and is_axis_body(by_name[s])),
               contacts=tuple(contacts), muscles=tuple((muscles or {}).items()))


def default_hip_node(elements: list[Element], trunk: str | None = None) -> str:
    """The hip node when a walker section names none: the first node of the trunk part
    ``trunk``, else of the first element."""
    hat = next((el for el in elements if el.name == trunk), elements[0])
    return hat.nodes[0]


def _positive(v: Any) -> bool:
    return is_number(v) and v > 0


def _carries_inertia(el: Element) -> bool:
    """Whether ``el`` has a mass or an inertia (m > 0 or J > 0)."""
    return float(getattr(el, "m", 0.0)) > 0 or float(getattr(el, "J", 0.0)) > 0


def leg_carries_inertia(leg: "Leg", model: "Model", hip_node: str) -> bool:
    """Whether a leg has inertia of its own while it swings: one of its segments has a
    mass or an inertia, or an element with one node (a point mass) sits on a node of
    its segments other than the hip. A leg with none has no inertia in its swing angle,
    and the equations of motion are singular while its foot is off the ground."""
    elements = {el.name: el for el in model.elements}
    segs = [elements[s] for s in leg.segments if s in elements]
    if any(_carries_inertia(el) for el in segs):
        return True
    on_leg = {n for el in segs for n in el.nodes} - {hip_node}
    return any(len(el.nodes) == 1 and el.nodes[0] in on_leg and _carries_inertia(el) for el in model.elements)


@dataclass(frozen=True)
class Walker:
    """A validated walker description (a model file's ``walker:`` section).

    ``legs`` in the file's order; ``hip_node``, the node whose height the fall checks
    watch and whose x is the walker's progress; ``leg_length_m`` [m], the unit of the
    fall heights; ``symmetric``, whether the legs mirror each other (one step is then
    the gait's period); ``torque_actuators``, the hip torque actuators' names (the
    first is the hip a controller drives); ``body_mass_kg`` [kg] and ``height_m`` [m]
    of the person the model was built for, where the file gives them; ``parts`` and
    ``joint_actuators``, the body map, (role, element name) pairs (:data:`PART_ROLES`,
    :data:`JOINT_ACTUATOR_ROLES`), read with :meth:`part` and :meth:`joint_actuator`;
    ``source``, the model file, for error messages."""

    legs: tuple[Leg, ...]
    hip_node: str
    leg_length_m: float
    symmetric: bool = False
    torque_actuators: tuple[str, ...] = ()
    body_mass_kg: float | None = None
    height_m: float | None = None
    parts: tuple[tuple[str, str], ...] = ()
    joint_actuators: tuple[tuple[str, str], ...] = ()
    source: str = field(default="<memory>", compare=False)

    def has_part(self, role: str) -> bool:
        """Whether the body map names an element for part ``role``."""
        return any(r == role for r, _ in self.parts)

    def part(self, role: str) -> str:
        """The element name of part ``role`` (:data:`PART_ROLES`); a ValueError names
        the model file and the role when the body map has none."""
        return self._look_up("parts", self.parts, PART_ROLES, role)

    def has_joint_actuator(self, role: str) -> bool:
        """Whether the body map names an actuator for joint role ``role``."""
        return any(r == role for r, _ in self.joint_actuators)

    def joint_actuator(self, role: str) -> str:
        """The P element name of joint role ``role`` (:data:`JOINT_ACTUATOR_ROLES`); a
        ValueError names the model file and the role when the body map has none."""
        return self._look_up("joint_actuators", self.joint_actuators, JOINT_ACTUATOR_ROLES, role)

    def _look_up(self, field_name: str, pairs: tuple[tuple[str, str], ...], roles: dict, role: str) -> str:
        if role not in roles:
            raise ValueError(f"walker.{field_name}: {role!r} is not a role; roles are {sorted(roles)}")
        for r, name in pairs:
            if r == role:
                return name
        what = roles[role][2] if field_name == "parts" else roles[role]
        raise ValueError(f"{self.source}: walker.{field_name} names no {role!r} ({what}); this use needs it: add "
                         f"'{role}: <element name>' to the model file's walker.{field_name} (it names "
                         f"{sorted(r for r, _ in pairs) or 'none'})")

    def leg(self, name: str) -> Leg:
        """The leg whose foot pin or label is ``name``."""
        for lg in self.legs:
            if lg.foot == name:
                return lg
        for lg in self.legs:
            if lg.label == name:
                return lg
        raise ModelError(f"no leg {name!r}; legs by foot: {[lg.foot for lg in self.legs]}, "
                         f"by label: {[lg.label for lg in self.legs]}")

    @property
    def feet(self) -> tuple[str, ...]:
        """The legs' foot pin names, in the legs' order."""
        return tuple(lg.foot for lg in self.legs)

    def validate(self, model: Model) -> None:
        """Check the description against ``model``; a :class:`ModelError` names the
        file, the field and what would be valid."""
        src = model.source
        elements = {el.name: el for el in model.elements}
        feet = {p.name: p for p in model.feet}
        if not isinstance(self.legs, tuple) or not self.legs or not all(isinstance(lg, Leg) for lg in self.legs):
            raise ModelError(f"{src}: walker.legs must list at least one leg; feet are {names_repr(sorted(feet))}")
        seen_feet: dict[str, str] = {}
        seen_labels: dict[str, str] = {}
        seen_segments: dict[str, str] = {}
        for lg in self.legs:
            where = f"walker.legs.{lg.foot}"
            for c in lg.contacts:
                if c not in elements or not elements[c].STICK_SLIP:
                    contacts = sorted(e.name for e in model.elements if e.STICK_SLIP)
                    raise ModelError(f"{src}: {where}.contacts: {short_repr(c)} is not a ground contact element "
                                     f"(type G); contact elements are {names_repr(contacts)}")
                if c in seen_segments:
                    raise ModelError(f"{src}: {where}.contacts: {c!r} is listed in the leg of foot "
                                     f"{seen_segments[c]!r} too; each contact belongs to one foot")
                seen_segments[c] = lg.foot
            for role, name in lg.muscles:
                if role not in MUSCLE_ROLES:
                    raise ModelError(f"{src}: {where}.muscles: {short_repr(role)} is not a muscle role; roles are "
                                     f"{sorted(MUSCLE_ROLES)}")
                if name not in elements or not getattr(elements[name], "MUSCLE", False):
                    muscles = sorted(e.name for e in model.elements if getattr(e, "MUSCLE", False))
                    raise ModelError(f"{src}: {where}.muscles.{role}: {short_repr(name)} is not a muscle element "
                                     f"(type M or MD); muscle elements are {names_repr(muscles)}")
                if name in seen_segments:
                    raise ModelError(f"{src}: {where}.muscles.{role}: {name!r} is listed in the leg of foot "
                                     f"{seen_segments[name]!r} too; each muscle belongs to one leg, once")
                seen_segments[name] = lg.foot
            if not lg.contacts and lg.foot not in feet:
                kind = "a fixin block, not a foot" if lg.foot in {p.name for p in model.pins} else "not a pin"
                raise ModelError(f"{src}: {where}: {lg.foot!r} is {kind}; a leg is keyed by its foot's name, "
                                 f"feet are {names_repr(sorted(feet))}")
            if lg.foot in seen_feet:
                raise ModelError(f"{src}: {where}: the leg of foot {lg.foot!r} is listed twice; list each foot once")
            seen_feet[lg.foot] = lg.foot
            if not isinstance(lg.label, str) or not lg.label:
                raise ModelError(f"{src}: {where}: the leg's label {lg.label!r} must be a non-empty name")
            if lg.label in seen_labels:
                raise ModelError(f"{src}: {where}: the label {lg.label!r} is used by the legs of feet "
                                 f"{seen_labels[lg.label]!r} and {lg.foot!r}; each leg needs its own label")
            seen_labels[lg.label] = lg.foot
            if not lg.segments:
                raise ModelError(f"{src}: {where}: a leg needs at least one segment (element names from thigh to foot)")
            for s in lg.segments:
                if s not in elements:
                    raise ModelError(f"{src}: {where}: unknown element {short_repr(s)}; elements are "
                                     f"{names_repr(sorted(elements))}")
                if s in seen_segments:
                    owner = seen_segments[s]
                    raise ModelError(f"{src}: {where}: element {s!r} is listed "
                                     f"{'twice in this leg' if owner == lg.foot else f'in the leg of foot {owner!r} too'}; "
                                     "each element belongs to one leg, once")
                seen_segments[s] = lg.foot
            axis = tuple(s for s in lg.segments if is_axis_body(elements[s]))
            if lg.axis_segments != axis:
                raise ModelError(f"{src}: {where}: axis_segments {list(lg.axis_segments)} are not the leg's bodies "
                                 f"with an axis {list(axis)}")
            if not is_axis_body(elements[lg.thigh]):
                raise ModelError(f"{src}: {where}: the first segment {lg.thigh!r} ({elements[lg.thigh].TYPE} with "
                                 f"{len(elements[lg.thigh].nodes)} node(s)) is not a body with an axis; a leg starts "
                                 f"at its thigh (R or F with three nodes, S, D or O); its bodies with an axis are "
                                 f"{list(axis)}")
            foot_node = feet[lg.foot].node if not lg.contacts else None
            if foot_node is not None and not any(foot_node in elements[s].nodes for s in lg.segments):
                raise ModelError(f"{src}: {where}: the node {foot_node!r} of foot {lg.foot!r} is a node of none of "
                                 f"the leg's segments {list(lg.segments)}; list the leg's elements down to its foot")
        if not isinstance(self.hip_node, str) or self.hip_node not in model.nodes:
            raise ModelError(f"{src}: walker.hip_node: unknown node {short_repr(self.hip_node)}; nodes are "
                             f"{names_repr(model.nodes)}")
        for lg in self.legs:
            if not leg_carries_inertia(lg, model, self.hip_node):
                raise ModelError(f"{src}: walker.legs.{lg.foot}: the leg's elements {list(lg.segments)} carry no mass "
                                 "or inertia (m = J = 0, and no point mass on their nodes): its equations are "
                                 "singular while it swings; give one of them m > 0 or J > 0")
        if not _positive(self.leg_length_m):
            raise ModelError(f"{src}: walker.leg_length_m = {short_repr(self.leg_length_m)} must be a positive finite "
                             "number (the leg length [m], hip to foot)")
        if self.leg_length_m > MAX_PARAMETER:
            raise ModelError(f"{src}: walker.leg_length_m = {self.leg_length_m!r} is out of range; model parameters "
                             f"lie within ±{MAX_PARAMETER:g} (SI units)")
        if not isinstance(self.symmetric, bool):
            raise ModelError(f"{src}: walker.symmetric = {short_repr(self.symmetric)} must be true or false")
        if self.symmetric and (len(self.legs) != 2 or len(self.legs[0].segments) != len(self.legs[1].segments)):
            raise ModelError(f"{src}: walker.symmetric: true needs two legs of as many segments each; legs are "
                             f"{ {lg.foot: list(lg.segments) for lg in self.legs} }")
        torques = [a.name for a in model.actuators if a.kind == "torque"]
        if not isinstance(self.torque_actuators, tuple):
            raise ModelError(f"{src}: walker.torque_actuators must be a list of actuator names; torque actuators "
                             f"are {torques}")
        for name in self.torque_actuators:
            if name not in torques:
                what = "a force actuator" if name in {a.name for a in model.actuators} else "not an actuator"
                raise ModelError(f"{src}: walker.torque_actuators: {short_repr(name)} is {what}; torque actuators are "
                                 f"{names_repr(torques)}")
        if len(set(self.torque_actuators)) != len(self.torque_actuators):
            raise ModelError(f"{src}: walker.torque_actuators {list(self.torque_actuators)} lists an actuator twice")
        self._validate_body_map(model, elements)
        for key in ("body_mass_kg", "height_m"):
            v = getattr(self, key)
            if v is not None and not (_positive(v) and v <= MAX_PARAMETER):
                raise ModelError(f"{src}: walker.{key} = {short_repr(v)} must be a positive finite number of at most "
                                 f"{MAX_PARAMETER:g}, or left out")

    def _validate_body_map(self, model: Model, elements: dict[str, Element]) -> None:
        """Each ``parts`` and ``joint_actuators`` entry names a known role and an element
        of a type that role may be."""
        src = model.source
        segments = {s for lg in self.legs for s in lg.segments}
        filled: dict[str, str] = {}
        for field_name, pairs, roles in (("parts", self.parts, PART_ROLES),
                                         ("joint_actuators", self.joint_actuators, JOINT_ACTUATOR_ROLES)):
            seen: set[str] = set()
            for role, name in pairs:
                where = f"{src}: walker.{field_name}.{short_repr(role)}"
                if role not in roles:
                    raise ModelError(f"{where}: not a role; roles are {sorted(roles)}")
                if role in seen:
                    raise ModelError(f"{where}: given twice; name each role once")
                seen.add(role)
                if name not in elements:
                    raise ModelError(f"{where}: unknown element {short_repr(name)}; elements are "
                                     f"{names_repr(sorted(elements))}")
                el = elements[name]
                types, n_nodes, what = roles[role] if field_name == "parts" else (("P",), None, roles[role])
                if el.TYPE not in types or (n_nodes is not None and len(el.nodes) != n_nodes):
                    shape = f"{'/'.join(types)}" + (f" with {n_nodes} node(s)" if n_nodes is not None else "")
                    raise ModelError(f"{where}: {name!r} is {el.TYPE} with {len(el.nodes)} node(s); {role} is "
                                     f"{what}, an element of type {shape}")
                if role == "pylon" and name not in segments:
                    raise ModelError(f"{where}: {name!r} is not a segment of a leg; the pylon is one of the "
                                     f"prosthetic leg's walker.legs segments")
                if role == "trunk" and name in segments:
                    raise ModelError(f"{where}: {name!r} is a segment of a leg; the trunk is the body above the "
                                     "hips, in no walker.legs entry")
                if name in filled:
                    raise ModelError(f"{where}: {name!r} fills the role {filled[name]!r} too; each element fills "
                                     "one role")
                filled[name] = role
