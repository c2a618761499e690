"""The thin Blender layer: operators, panels, properties (importing ``bpy``). Everything it computes comes
from the pure packages; ``registration`` registers what Blender needs to know about."""
