"""The scripted person that walks the trunk walker in its ``damping`` and
``body_residual`` modes.

The env layer holds the registry and the controllers' layer fills it
(:mod:`amputee_gym.control` registers the SIMBICON person when the package is
imported), so that no env module imports a layer above it. A person has
``reset(env)``, ``act(env)`` (the ``body_pd`` action for the next control step, read
from the env's public state), and ``get_phase()`` / ``set_phase(phase)`` (its phase
machine's state, a tuple, for :class:`~amputee_gym.env.core.EpisodeState`).
:class:`PersonDrive` is a person at work in an env: its actions drive the muscles' PD
laws (the ``body_pd`` part of :mod:`.muscles`).
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

#: person name -> a function that makes one
PERSONS: dict[str, Callable[[], Any]] = {}
#: the person the env's modes walk with
DEFAULT_PERSON = "simbicon"


def register_person(name: str, factory: Callable[[], Any]) -> None:
    """Enter a person under ``name`` (a second registration of a name replaces the first)."""
    if not isinstance(name, str) or not name or not callable(factory):
        raise ValueError(f"register_person({name!r}, ...) needs a non-empty name and a callable that makes a person")
    PERSONS[name] = factory


#: person name -> (a function ``(model, cs, gains) -> controller`` that makes a person
#: who runs inside the solver's step, as the simulator's ``neural`` controller; a function
#: that checks a mapping of its gains, raising ValueError)
NEURAL_PERSONS: dict[str, tuple[Callable[..., Any], Callable[[Any], None]]] = {}


def register_neural_person(name: str, factory: Callable[..., Any], check_gains: Callable[[Any], None]) -> None:
    """Enter a person that runs inside the step (the muscle walker's reflex person) under ``name``."""
    if not isinstance(name, str) or not name or not callable(factory) or not callable(check_gains):
        raise ValueError(f"register_neural_person({name!r}, ...) needs a non-empty name and two callables")
    NEURAL_PERSONS[name] = (factory, check_gains)


def neural_person(name: str) -> tuple[Callable[..., Any], Callable[[Any], None]]:
    """The factory and gains check of the in-step person ``name``; a ValueError names the registered ones."""
    if name not in NEURAL_PERSONS:
        raise ValueError(f"no in-step person {name!r}; registered: {sorted(NEURAL_PERSONS)}")
    return NEURAL_PERSONS[name]


def make_person(name: str = DEFAULT_PERSON) -> Any:
    """A new person ``name``; a ValueError names the registered ones."""
    if name not in PERSONS:
        raise ValueError(f"no scripted person {name!r}; registered: {sorted(PERSONS)}")
    return PERSONS[name]()


class PersonDrive:
    """A scripted person driving an env's muscles: the person (:func:`make_person`) and
    the ``body_pd`` part (:class:`~.muscles.MusclePD`, with the muscles' ``standing``
    angles [rad] and the ``damping_bounds`` [N·s/m]) its actions set."""

    def __init__(self, model, cs, standing: dict[str, float], damping_bounds: tuple[float, float],
                 name: str = DEFAULT_PERSON) -> None:
        from .muscles import MusclePD

        self.person = make_person(name)
        self.part = MusclePD.build(model, cs, {"standing": standing, "damping_bounds": damping_bounds})

    def apply(self, env: Any, p: np.ndarray) -> None:
        """Set in ``p`` the PD laws of the person's next action (read from ``env``),
        each entry clipped to [-1, 1]."""
        self.part.apply(np.clip(np.asarray(self.person.act(env), dtype=np.float64), -1.0, 1.0).tolist(), p)

    def reset(self, env: Any) -> None:
        self.person.reset(env)

    def get_phase(self) -> tuple:
        return self.person.get_phase()

    def set_phase(self, phase: tuple) -> None:
        self.person.set_phase(phase)
