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

from .elements import (
    COORDS,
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
_REPR.maxlist = _REPR.maxdict = _REPR.maxtuple = 6
_REPR.maxlevel = 3


def _short(v: object) -> str:
    """A bounded ``repr(v)`` for messages: a huge or deeply nested value is cut, never
    expanded in full."""
    return _REPR.repr(v)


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
        if len(set(self.nodes)) != len(self.nodes):
            dup = sorted({n for n in self.nodes if self.nodes.count(n) > 1})
            raise ModelError(f"{src}: nodes listed twice: {dup}")
        known = set(self.nodes)
        names: set[str] = set()

        def check_node(where: str, node: Any) -> None:
            if not isinstance(node, str) or node not in known:
                raise ModelError(f"{src}: {where}: unknown node {node!r}; nodes are {self.nodes}")

        def check_coord(where: str, coord: Any) -> None:
            if not isinstance(coord, str) or coord not in COORDS:
                raise ModelError(f"{src}: {where}: coordinate {coord!r} is not one of {list(COORDS)}")

        for el in self.elements:
            where = f"element {el.name!r} ({el.TYPE})"
            if el.name in names:
                raise ModelError(f"{src}: {where}: the name is used twice; element names must be unique")
            names.add(el.name)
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
            raise ModelError(f"{src}: nodes {unused} are used by no element; remove them or attach them to an element")
        for i, fx in enumerate(self.fixes):
            check_node(f"fix[{i}]", fx.node)
            check_coord(f"fix[{i}]", fx.coord)
        pin_names: set[str] = set()
        for p in self.pins:
            where = f"fixin {p.name!r}"
            if p.name in pin_names:
                raise ModelError(f"{src}: {where}: the name is used twice")
            pin_names.add(p.name)
            check_node(where, p.node)
            for c in p.coords:
                check_coord(where, c)
        uni_names = {u.name for u in self.unilateral}
        for n in self.initial_pins:
            if n not in pin_names | uni_names:
                raise ModelError(f"{src}: initial_active {n!r} is neither a fixin block nor a unilateral constraint; "
                                 f"valid: {sorted(pin_names | uni_names)}")
        for group, items in (("constraint", self.linear_constraints), ("unilateral", self.unilateral)):
            for u in items:
                where = f"{group} {u.name!r}"
                if not u.terms:
                    raise ModelError(f"{src}: {where}: needs at least one term")
                for node, coord, coef in u.terms:
                    check_node(where, node)
                    check_coord(where, coord)
                    if not isinstance(coef, (int, float)) or not math.isfinite(coef):
                        raise ModelError(f"{src}: {where}: coefficient {coef!r} must be a finite number")
        for u in self.unilateral:
            where = f"unilateral {u.name!r}"
            if u.violated_when not in ("negative", "positive"):
                raise ModelError(f"{src}: {where}: violated_when={u.violated_when!r}; valid: 'negative', 'positive'")
            if u.method not in ("penalty", "multiplier"):
                raise ModelError(f"{src}: {where}: method={u.method!r}; valid: 'penalty', 'multiplier'")
            if u.release_with is not None and u.release_with not in pin_names:
                raise ModelError(f"{src}: {where}: release_with={u.release_with!r} is not a foot; feet are {sorted(pin_names)}")
            if u.method == "penalty" and (u.K <= 0 or u.C < 0):
                raise ModelError(f"{src}: {where}: penalty needs K > 0 and C >= 0 (got K={u.K}, C={u.C})")
        for a in self.actuators:
            where = f"actuator {a.name!r}"
            if a.kind not in ("torque", "force"):
                raise ModelError(f"{src}: {where}: kind={a.kind!r}; valid: 'torque', 'force'")
            check_node(where, a.node)
            if a.reaction is not None:
                check_node(where, a.reaction)
            if a.kind == "force" and a.coord not in ("x", "y"):
                raise ModelError(f"{src}: {where}: a force acts along 'x' or 'y', not {a.coord!r}")
            if a.limit < 0:
                raise ModelError(f"{src}: {where}: limit={a.limit} must be >= 0")
        pl = self.placing
        check_node("placing.ref", pl.ref_node)
        for i, st in enumerate(pl.chain):
            if not isinstance(st.element, str) or st.element not in names:
                raise ModelError(f"{src}: placing.chain[{i}]: unknown element {st.element!r}; elements are {sorted(names)}")
            el = self.element(st.element)
            if not isinstance(st.from_node, str) or st.from_node not in el.nodes:
                raise ModelError(
                    f"{src}: placing.chain[{i}]: node {st.from_node!r} is not a node of element {el.name!r} {list(el.nodes)}"
                )
        for el_name in pl.rates:
            if el_name not in names:
                raise ModelError(f"{src}: placing.rates: unknown element {el_name!r}; elements are {sorted(names)}")
        if not (self.min_step_length >= 0 and self.arm_height >= 0):
            raise ModelError(f"{src}: contact.min_step_length_m and contact.arm_height_m must be >= 0")
        if not math.isfinite(self.slope) or abs(self.slope) > math.pi / 4:
            raise ModelError(f"{src}: slope {math.degrees(self.slope):.3g} deg must be finite and within ±45 deg")
        if not (self.gravity > 0 and math.isfinite(self.gravity)):
            raise ModelError(f"{src}: gravity {self.gravity} must be a positive number (m/s^2)")
        if self.walker is not None:
            self.walker.validate(self)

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
