"""The scenario environment as a real :class:`gymnasium.Env` (needs the ``gym`` extra).

:class:`~dms.simulation.env.MiniDmsEnv` follows Gymnasium's API without depending on it; this subclass is
also a ``gymnasium.Env``, so Gymnasium's wrappers, vector environments and ``check_env`` accept it,
and it is registered as ``"MiniDms-v0"``::

    import gymnasium, dms.simulation.gym_env
    env = gymnasium.make("MiniDms-v0", episode_s=3600.0)
"""

from __future__ import annotations

from typing import Any

import gymnasium

from dms.simulation.env import MiniDmsEnv

ENV_ID = "MiniDms-v0"


class GymMiniDmsEnv(MiniDmsEnv, gymnasium.Env):
    """:class:`MiniDmsEnv` with Gymnasium's seeding (``self.np_random``)."""

    metadata: dict[str, Any] = {"render_modes": []}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[int, dict[str, Any]]:
        gymnasium.Env.reset(self, seed=seed)
        if seed is None:
            # Unseeded resets draw from the seeded generator, so a seeded env stays reproducible.
            seed = int(self.np_random.integers(2**31))
        return MiniDmsEnv.reset(self, seed=seed, options=options)


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="dms.simulation.gym_env:GymMiniDmsEnv")
