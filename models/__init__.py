"""The MJCF models, shipped as the package ``gavagai.models`` (see pyproject.toml).

Read them with :func:`gavagai.body.physics.model_xml`, which finds this folder in
a source checkout and the installed package data elsewhere.
"""
