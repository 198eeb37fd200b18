"""The two spaces of a map, as every module codes them: the workspace (poses)
and the joint space.

The one definition of the codes; :mod:`certify.boxes` (box bounds),
:mod:`certify.labels` (label layouts) and :mod:`octree.spaces` (regions)
read them from here.
"""

WORKSPACE, JOINT = 0, 1
