# Blender loads the extension from here (the manifest sits beside this file); the add-on lives in naturalness_addon.
from .naturalness_addon import register, unregister  # noqa: F401
