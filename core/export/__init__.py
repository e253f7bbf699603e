"""Measured materials outside Blender: MaterialX documents (docs/materials.md, "Export")."""
