"""The simulated world around the fake robot: where the user is, and what the sensors see of it."""

from hal_fakes.world.scene import SceneProvider, SceneState, StaticScene

__all__ = ["SceneProvider", "SceneState", "StaticScene"]
