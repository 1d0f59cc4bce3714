"""A validated multibody model: nodes, elements, blocks, constraints, actuators, placing.

The model is data (MuJoCo's mjModel idea): it is built once from a model file and
never changed by a simulation. Slope and gravity are runtime parameters of the
compiled equations, so they are not part of the equation cache key.
"""

from __future__ import annotations

import hashlib
import json
import math
import reprlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..finite import is_number
from .elements import (
    COORDS,
    MAX_PARAMETER,
    Actuator,
    Element,
    ElementError,
    Fix,
    LinearConstraint,
    Pin,
    UnilateralConstraint,
)

if TYPE_CHECKING:
    from .walker import Walker


class ModelError(ValueError):
    """A model file or model definition is invalid. The message names the file, the
    element or field at fault, and what would be valid."""


#: the longest model, element or node name [characters]
MAX_NAME_LENGTH = 100
#: the most elements a model may have: the amputee walker has 32; the symbolic
#: derivation's time grows with about the 2.5th power of the size (a chain of 20 links,
#: 39 elements, takes 30 s; one of 200 links would take hours)
MAX_ELEMENTS = 64
#: the most nodes a model may have (the amputee walker has 35)
MAX_NODES = 128
#: the most entries of each other list of a model (fix, fixin, feet, constraints,
#: unilateral, actuators, placing.chain)
MAX_ENTRIES = 64
#: the most terms of one constraint or unilateral constraint (every coordinate once)
MAX_TERMS = 3 * MAX_NODES

__all__ = ["MAX_ELEMENTS", "MAX_ENTRIES", "MAX_NAME_LENGTH", "MAX_NODES", "MAX_PARAMETER", "MAX_TERMS", "Model",
           "ModelError", "PlaceStep", "Placing", "check_name", "check_size"]


def check_name(src: str, where: str, name: object) -> None:
    """A name that is safe in a file name and a message: 1 to :data:`MAX_NAME_LENGTH`
    printable characters, with no path separator, no NUL, not ``.``-led."""
    if not isinstance(name, str) or not name:
        raise ModelError(f"{src}: {where} must be a non-empty string, got {_short(name)}")
    if len(name) > MAX_NAME_LENGTH:
        raise ModelError(f"{src}: {where} is {len(name)} characters long; at most {MAX_NAME_LENGTH}")
    if "/" in name or "\\" in name or name.startswith(".") or not name.isprintable():
        raise ModelError(f"{src}: {where} {_short(name)} must not contain '/', '\\', NUL or control characters, "
                         "nor start with '.'")


_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = 60
_REPR.maxlist = _REPR.maxdict = _REPR.maxtuple = _REPR.maxset = _REPR.maxfrozenset = 6
_REPR.maxlevel = 3
_NAMES = reprlib.Repr()
_NAMES.maxstring = _NAMES.maxother = 40
_NAMES.maxlist = _NAMES.maxtuple = 20


def short_repr(v: object) -> str:
    """A bounded ``repr(v)`` for messages: a huge or deeply nested value is cut, never
    expanded in full."""
    return _REPR.repr(v)


_short = short_repr


def names_repr(names: object) -> str:
    """A bounded ``repr`` of a list of valid names for a message: the first 20 of them."""
    return _NAMES.repr(list(names) if not isinstance(names, (list, tuple)) else names)


def check_size(src: str, what: str, items: object, limit: int, unit: str = "entries", name: str = "MAX_ENTRIES",
               whose: str = "") -> None:
    """Refuse a list ``what`` of more than ``limit`` items, naming the limit's constant."""
    n = len(items) if isinstance(items, (list, tuple, dict)) else 0
    if n > limit:
        raise ModelError(f"{src}: {what} has {n} {unit}; {whose}at most {limit} ({name})")


@dataclass
class PlaceStep:
    """One entry of the placing chain: place ``element`` from the already placed node
    ``from_node`` with its axis at ``angle`` [rad] from the Y axis (source §4.4).
    ``to_node`` is the second node for S, D and O when it is already placed."""

    element: str
    from_node: str
    angle: float
    to_node: str | None = None


@dataclass
class Placing:
    """Initial placing: the reference node and the placing chain (source ``ref`` and
    ``position``), plus optional initial angular rates [rad/s] per element."""

    ref_node: str
    ref_xy: tuple[float, float] = (0.0, 0.0)
    ref_theta: float = 0.0
    chain: list[PlaceStep] = field(default_factory=list)
    rates: dict[str, float] = field(default_factory=dict)
    velocities: dict[str, tuple[float, float]] = field(default_factory=dict)  # node -> (vx, vy) m/s


@dataclass
class Model:
    """A validated model. Build one with :func:`amputee_gym.model.load_model`."""

    name: str
    nodes: list[str]
    elements: list[Element]
    placing: Placing
    fixes: list[Fix] = field(default_factory=list)
    pins: list[Pin] = field(default_factory=list)
    linear_constraints: list[LinearConstraint] = field(default_factory=list)
    unilateral: list[UnilateralConstraint] = field(default_factory=list)
    actuators: list[Actuator] = field(default_factory=list)
    slope: float = 0.0  # rad
    gravity: float = 9.81  # m/s²
    description: str = ""
    initial_pins: list[str] = field(default_factory=list)
    #: a swing foot strikes only this far [m] ahead of the stance foot (mid-stance
    #: scuffing of a straight swing leg is ignored, as in the passive-walking literature)
    min_step_length: float = 0.05
    #: a released foot can strike again only after rising this high [m]
    arm_height: float = 1e-4
    source: str = "<memory>"
    #: the walker's legs, hip node and leg length (the file's ``walker:`` section);
    #: None for a model that is not a walker
    walker: Walker | None = None

    def __post_init__(self) -> None:
        self.validate()

    # ------------------------------------------------------------------------------
    def element(self, name: str) -> Element:
        for el in self.elements:
            if el.name == name:
                return el
        raise ModelError(f"{self.source}: no element named {name!r}; elements are {[e.name for e in self.elements]}")

    def pin(self, name: str) -> Pin:
        for p in self.pins:
            if p.name == name:
                return p
        raise ModelError(f"{self.source}: no fixin block named {name!r}; blocks are {[p.name for p in self.pins]}")

    @property
    def feet(self) -> list[Pin]:
        return [p for p in self.pins if p.is_foot]

    @property
    def total_mass(self) -> float:
        """The model's mass [kg]: the sum of its elements' masses, gathered at their
        centre nodes and summed in node order, so that it is the same float as the sum
        of the compiled system's absolute masses (``cs.masses``)."""
        at_node = dict.fromkeys(self.nodes, 0.0)
        for el in self.elements:
            m = float(getattr(el, "m", 0.0))
            if m:
                at_node[el.centre] += m
        return float(np.sum(np.fromiter(at_node.values(), dtype=float, count=len(at_node))))

    @property
    def hip_actuator(self) -> Actuator | None:
        """The walker's hip torque actuator (its first ``walker.torque_actuators``), or
        None for a model with no walker or no torque actuator."""
        w = self.walker
        if w is None or not w.torque_actuators:
            return None
        return next(a for a in self.actuators if a.name == w.torque_actuators[0])

    def gravity_vector(self, slope: float | None = None) -> tuple[float, float]:
        """g⃗ = g (sin γ, −cos γ) [m/s²] (physics.md §1), γ the slope [rad]."""
        s = self.slope if slope is None else slope
        return (self.gravity * math.sin(s), -self.gravity * math.cos(s))

    # ------------------------------------------------------------------------------
    def validate(self) -> None:
        """Check the whole model; raise :class:`ModelError` naming the file, the thing at
        fault and what would be valid."""
        src = self.source
        check_name(src, "name", self.name)
        self._check_sizes()
        for n in self.nodes:
            check_name(src, "node name", n)
        if len(set(self.nodes)) != len(self.nodes):
            dup = sorted({n for n in self.nodes if self.nodes.count(n) > 1})
            raise ModelError(f"{src}: nodes listed twice: {names_repr(dup)}")
        known = set(self.nodes)
        names: set[str] = set()

        def check_node(where: str, node: Any) -> None:
            if not isinstance(node, str) or node not in known:
                raise ModelError(f"{src}: {where}: unknown node {_short(node)}; nodes are {names_repr(self.nodes)}")

        def check_coord(where: str, coord: Any) -> None:
            if not isinstance(coord, str) or coord not in COORDS:
                raise ModelError(f"{src}: {where}: coordinate {_short(coord)} is not one of {list(COORDS)}")

        def check_unique(where: str, name: str, seen: set[str], group: str) -> None:
            if name in seen:
                raise ModelError(f"{src}: {where}: the name is used twice; {group} names must be unique")
            seen.add(name)

        for el in self.elements:
            check_name(src, "element name", el.name)
            where = f"element {el.name!r} ({el.TYPE})"
            check_unique(where, el.name, names, "element")
            if len(el.nodes) not in el.N_NODES:
                raise ModelError(f"{src}: {where}: has {len(el.nodes)} nodes; valid: {el.N_NODES}")
            if len(set(el.nodes)) != len(el.nodes):
                raise ModelError(f"{src}: {where}: nodes {list(el.nodes)} repeat a node; each must be distinct")
            for n in el.nodes:
                check_node(where, n)
            try:
                el.validate(where)  # the element's own parameter checks
            except ElementError as exc:
                raise ModelError(f"{src}: {exc}") from None
        used = {n for el in self.elements for n in el.nodes}
        unused = [n for n in self.nodes if n not in used]
        if unused:
            raise ModelError(f"{src}: nodes {names_repr(unused)} are used by no element; remove them or attach them "
                             "to an element")
        for i, fx in enumerate(self.fixes):
            check_node(f"fix[{i}]", fx.node)
            check_coord(f"fix[{i}]", fx.coord)
        pin_names: set[str] = set()
        for p in self.pins:
            check_name(src, "foot name" if p.is_foot else "fixin name", p.name)
            where = f"{'foot' if p.is_foot else 'fixin'} {p.name!r}"
            check_unique(where, p.name, pin_names, "foot and fixin block")
            check_node(where, p.node)
            for c in p.coords:
                check_coord(where, c)
            coords = list(p.coords)
            if len(set(coords)) != len(coords):
                raise ModelError(f"{src}: {where}: coords {coords} repeat a coordinate; list each of x, y, theta once")
            if p.is_foot and not {"x", "y"} <= set(coords):
                raise ModelError(f"{src}: {where}: coords {coords} do not pin x and y; a foot on the ground pins both "
                                 "(coords: [x, y], or [x, y, theta])")
            if not coords:
                raise ModelError(f"{src}: {where}: coords [] must list at least one of x, y, theta")
        uni_names: set[str] = set()
        for u in self.unilateral:
            check_name(src, "unilateral name", u.name)
            check_unique(f"unilateral {u.name!r}", u.name, uni_names, "unilateral constraint")
            if u.name in pin_names:
                raise ModelError(f"{src}: unilateral {u.name!r}: {u.name!r} names a foot (or fixin block) and a "
                                 "unilateral constraint; the names an active set holds must be unique")
        lin_names: set[str] = set()
        for c in self.linear_constraints:
            check_name(src, "constraint name", c.name)
            check_unique(f"constraint {c.name!r}", c.name, lin_names, "constraint")
        for n in self.initial_pins:
            if n not in pin_names | uni_names:
                raise ModelError(f"{src}: initial_active {_short(n)} is neither a fixin block nor a unilateral "
                                 f"constraint; valid: {names_repr(sorted(pin_names | uni_names))}")
        for group, items in (("constraint", self.linear_constraints), ("unilateral", self.unilateral)):
            for u in items:
                where = f"{group} {u.name!r}"
                if not u.terms:
                    raise ModelError(f"{src}: {where}: needs at least one term")
                check_size(src, where, u.terms, MAX_TERMS, "terms", "MAX_TERMS")
                for node, coord, coef in u.terms:
                    check_node(where, node)
                    check_coord(where, coord)
                    if not is_number(coef):
                        raise ModelError(f"{src}: {where}: coefficient {_short(coef)} must be a finite number")
        for u in self.unilateral:
            where = f"unilateral {u.name!r}"
            if u.violated_when not in ("negative", "positive"):
                raise ModelError(f"{src}: {where}: violated_when={_short(u.violated_when)}; valid: 'negative', "
                                 "'positive'")
            if u.method not in ("penalty", "multiplier"):
                raise ModelError(f"{src}: {where}: method={_short(u.method)}; valid: 'penalty', 'multiplier'")
            if u.release_with is not None and u.release_with not in pin_names:
                raise ModelError(f"{src}: {where}: release_with={_short(u.release_with)} is not a foot; feet are "
                                 f"{names_repr(sorted(pin_names))}")
            if u.method == "penalty" and (u.K <= 0 or u.C < 0):
                raise ModelError(f"{src}: {where}: penalty needs K > 0 and C >= 0 (got K={u.K}, C={u.C})")
            if u.push_only and u.method != "penalty":
                raise ModelError(f"{src}: {where}: push_only applies to method 'penalty' only (a multiplier "
                                 "constraint's force is its multiplier)")
        act_names: set[str] = set()
        for a in self.actuators:
            check_name(src, "actuator name", a.name)
            where = f"actuator {a.name!r}"
            check_unique(where, a.name, act_names, "actuator")
            if a.kind not in ("torque", "force"):
                raise ModelError(f"{src}: {where}: kind={_short(a.kind)}; valid: 'torque', 'force'")
            check_node(where, a.node)
            if a.reaction is not None:
                check_node(where, a.reaction)
            if a.kind == "force" and a.coord not in ("x", "y"):
                raise ModelError(f"{src}: {where}: a force acts along 'x' or 'y', not {_short(a.coord)}")
            if a.kind == "torque" and a.coord != "theta":
                raise ModelError(f"{src}: {where}: a torque acts on 'theta', not {_short(a.coord)}; leave coord out")
            if a.kind == "torque" and a.reaction == a.node:
                raise ModelError(f"{src}: {where}: reaction {a.reaction!r} is the actuator's own node; a torque acts "
                                 "between two different nodes (or give no reaction)")
            if a.limit < 0:
                raise ModelError(f"{src}: {where}: limit={a.limit} must be >= 0")
        pl = self.placing
        check_node("placing.ref", pl.ref_node)
        for i, st in enumerate(pl.chain):
            if not isinstance(st.element, str) or st.element not in names:
                raise ModelError(f"{src}: placing.chain[{i}]: unknown element {_short(st.element)}; elements are "
                                 f"{names_repr(sorted(names))}")
            el = self.element(st.element)
            if not isinstance(st.from_node, str) or st.from_node not in el.nodes:
                raise ModelError(f"{src}: placing.chain[{i}]: node {_short(st.from_node)} is not a node of element "
                                 f"{el.name!r} {list(el.nodes)}")
            if st.to_node is not None:
                if not isinstance(st.to_node, str) or st.to_node not in el.nodes:
                    raise ModelError(f"{src}: placing.chain[{i}]: to = {_short(st.to_node)} is not a node of element "
                                     f"{el.name!r} {list(el.nodes)}")
                if st.to_node == st.from_node:
                    others = [n for n in el.nodes if n != st.from_node]
                    raise ModelError(f"{src}: placing.chain[{i}]: to = {st.to_node!r} is the node it is placed from; "
                                     f"give the element's other end, one of {others}")
        for el_name in pl.rates:
            if el_name not in names:
                raise ModelError(f"{src}: placing.rates: unknown element {_short(el_name)}; elements are "
                                 f"{names_repr(sorted(names))}")
        for node in pl.velocities:
            if not isinstance(node, str) or node not in known:
                raise ModelError(f"{src}: placing.velocities: unknown node {_short(node)}; nodes are "
                                 f"{names_repr(self.nodes)}")
        if not (self.min_step_length >= 0 and self.arm_height >= 0):
            raise ModelError(f"{src}: contact.min_step_length_m and contact.arm_height_m must be >= 0")
        if not math.isfinite(self.slope) or abs(self.slope) > math.pi / 4:
            raise ModelError(f"{src}: slope {math.degrees(self.slope):.3g} deg must be finite and within ±45 deg")
        if not (0 < self.gravity <= MAX_PARAMETER and math.isfinite(self.gravity)):
            raise ModelError(f"{src}: gravity {self.gravity} must be a positive number (m/s^2) of at most "
                             f"{MAX_PARAMETER:g}")
        if self.walker is not None:
            self.walker.validate(self)

    def _check_sizes(self) -> None:
        """The model within :data:`MAX_ELEMENTS`, :data:`MAX_NODES` and :data:`MAX_ENTRIES`."""
        src = self.source
        check_size(src, "the model", self.elements, MAX_ELEMENTS, "elements", "MAX_ELEMENTS", "a model has ")
        check_size(src, "the model", self.nodes, MAX_NODES, "nodes", "MAX_NODES", "a model has ")
        for what, items in (("fix", self.fixes), ("fixin and feet", self.pins),
                            ("constraints", self.linear_constraints), ("unilateral", self.unilateral),
                            ("actuators", self.actuators), ("placing.chain", self.placing.chain)):
            check_size(src, what, items, MAX_ENTRIES)

    # ------------------------------------------------------------------------------
    def equation_spec(self) -> dict[str, Any]:
        """Everything that shapes the equations (not slope, gravity or placing)."""
        return {
            "nodes": self.nodes,
            "elements": [e.spec() for e in self.elements],
            "fixes": [f.spec() for f in self.fixes],
            "pins": [p.spec() for p in self.pins],
            "linear_constraints": [c.spec() for c in self.linear_constraints],
            "unilateral": [u.spec() for u in self.unilateral],
            "actuators": [a.spec() for a in self.actuators],
        }

    def equation_hash(self) -> str:
        blob = json.dumps(self.equation_spec(), sort_keys=True, default=repr)
        return hashlib.sha256(blob.encode()).hexdigest()
