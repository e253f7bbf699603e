"""The capture: its description (camera, light, object), the geometry convention of
docs/design.md, the simulation plan (which light-transport effects a scene needs), and meshes."""
