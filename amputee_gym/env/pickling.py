"""What the two walker envs share as Python objects: pickling by constructor arguments, and
the check before drawing a frame."""

from __future__ import annotations

from typing import Any

import gymnasium as gym


class PicklesByArguments:
    """A mixin for an env that keeps its constructor's arguments in ``self._kwargs`` and has
    ``get_state`` / ``set_state``: it pickles (and deep-copies) as those arguments, its
    generator and its simulation state, and unpickles by building itself again from the
    arguments, so a copy carries no compiled handle or open viewer."""

    def __getstate__(self) -> dict[str, Any]:
        st = {"kwargs": self._kwargs, "np_random": self.np_random}
        if self.sim.state is not None:
            st["env_state"] = self.get_state()
        return st

    def __setstate__(self, st: dict[str, Any]) -> None:
        self.__init__(**st["kwargs"])
        if st.get("np_random") is not None:
            self.np_random = st["np_random"]
        if "env_state" in st:
            self.set_state(st["env_state"])

    def _ready_to_render(self) -> bool:
        """Whether ``render()`` has a frame to draw: False, with Gymnasium's warning, when
        the env was made without a render mode; an error before the first reset."""
        if self.render_mode is None:
            modes = " or ".join(repr(m) for m in self.metadata["render_modes"])
            gym.logger.warn(f"render() called without a render_mode; pass render_mode={modes}")
            return False
        if self.sim.state is None:
            raise RuntimeError("call reset() before render()")
        return True
