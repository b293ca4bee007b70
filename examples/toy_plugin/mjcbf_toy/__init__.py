"""A toy mjcbf plug-in package (see ``pyproject.toml``'s entry points)."""
