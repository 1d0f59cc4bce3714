"""A state carried from one model's simulator to another's of the same skeleton: the
torque walker's walking state onto the muscle walker (the reflex person's walking start)."""

from __future__ import annotations

from ..equations.compiled import CompiledSystem
from .simulator import active_rows
from .start import consistent_accelerations


def contact_state_params(cs: CompiledSystem) -> list[str]:
    """The runtime parameters that hold the contacts' stick-slip state (``<contact>.stick``,
    ``.dir``, ``.anchor_x``, ``.anchor_y``): a state's, not the model's."""
    contacts = [el.name for el in cs.model.elements if el.STICK_SLIP]
    return [f"{c}.{k}" for c in contacts for k in ("stick", "dir", "anchor_x", "anchor_y")]


def carry_state(sim, start, start_cs: CompiledSystem) -> None:
    """Set ``sim``'s state (a simulator of another model of the same skeleton: the muscle
    walker's, from the torque walker's) to the positions, rates, active constraints and
    contacts of ``start`` (a state of ``start_cs``), with the contacts' stick-slip
    parameters carried over; its other parameters stay ``sim``'s, its muscles' fibres are
    set to their balance with the tendons, its neural state starts afresh and its
    accelerations are made consistent. Refused where the two skeletons differ."""
    cs = sim.cs
    if list(cs.z_names) != list(start_cs.z_names):
        raise ValueError(f"carry_state: model {cs.model.name!r}'s coordinates are not those of "
                         f"{start_cs.model.name!r}; a state carries only between models of one skeleton")
    s = sim.get_state()
    s.z, s.zd, s.active, s.contact = start.z.copy(), start.zd.copy(), start.active, start.contact
    s.p = s.p.copy()
    for name in contact_state_params(cs):  # each contact's stick-slip state: its mode and anchor
        s.p[cs.param(name)] = start.p[start_cs.param(name)]
    s.neural = None
    s.clear_cache()
    if sim.muscles:
        sim.muscles.equilibrate(s.p, cs.aux(s.z, s.zd, s.p))
    s.zdd, s.lam = consistent_accelerations(cs, s.z, s.zd, s.p, active_rows(cs, s.active))
    sim.set_state(s)
