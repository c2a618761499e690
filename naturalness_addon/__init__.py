"""Naturalness: does this motion look like a real human moved it, and which bones and frames give it away?

Pure modules (``core``, ``features``, ``models``, ``stats``, ``evaluation``) import no ``bpy``; the Blender
layer lives in ``blender`` and is imported only when Blender registers the add-on.
"""
__version__ = "0.1.0"


def register():
    from .blender import registration

    registration.register()


def unregister():
    from .blender import registration

    registration.unregister()
