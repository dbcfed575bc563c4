"""The ground floor: vocabulary every domain shares (mpcat40 categories, the material database, ``SceneMesh``).

``anavi.scenes`` (which makes meshes) and ``anavi.acoustics`` (which simulates them) both import this package
and never each other; it imports nothing of anavi but ``anavi.io``.
"""
