"""The shipped TOML profiles, field geometries (fields/) and scenarios (scenarios/).

Installed as the data package ``susano_ai.profiles`` (see pyproject.toml), so the code finds them
with importlib.resources wherever susano-ai is installed; ``susano_ai.config.CONFIG_DIR`` is
this folder.
"""
