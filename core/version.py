"""Urushi's version: one place, read by the extension entry point, the CLI and every result.

``blender_manifest.toml``, ``pyproject.toml`` and CHANGELOG.md must carry the same string
(``tests/bpy/test_extension_package.py`` checks the manifest).
"""

__version__ = "0.1.0"
