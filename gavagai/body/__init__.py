"""The learner's body: the MuJoCo arm, its controller, replay and rendering.

``models/planar_arm.xml`` is the MJCF; :mod:`gavagai.body.physics` wraps it in a
dm_control ``Physics`` with small accessors in paper units, and
:mod:`gavagai.body.env` exposes it as a dm_env environment whose action is the
hand velocity.
"""
