"""Scripted controllers of the trunk walker: the SIMBICON person (:mod:`.simbicon`), and the
muscle walker's reflex person (:mod:`.reflex`)."""

from .simbicon import PersonState, SimbiconController


def register_shipped_person() -> None:
    """Enter the SIMBICON person, with its committed gains and speed schedule, as the
    env's ``simbicon`` person, and the reflex person as its in-step ``reflex`` person
    (:mod:`amputee_gym.env.person`)."""
    from ..env.person import register_neural_person, register_person
    from .reflex import ReflexController, ReflexGains

    register_person("simbicon", SimbiconController.tuned)
    register_neural_person("reflex", ReflexController.for_env, ReflexGains.check_mapping)


__all__ = ["PersonState", "SimbiconController", "register_shipped_person"]
