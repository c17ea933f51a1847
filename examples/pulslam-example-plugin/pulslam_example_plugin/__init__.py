"""Example pulslam plugin: a SLAM backend, an explorer and a world family, by entry points.

Nothing here registers itself on import: pulslam finds the three names through the entry
points declared in ``pyproject.toml``, in every process that can import this package.
"""
