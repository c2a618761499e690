"""Pure core: ASF/AMC parsing and writing, rotations, kinematics.

Nothing in this package imports ``bpy``; it is tested with plain pytest.
"""
