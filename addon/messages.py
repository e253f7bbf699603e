"""Core messages in Blender's words: CLI flags named in an error become the panel fields.

Core errors name the command-line flag of each option (``--height-unit``), the one name every
front end shares. Inside Blender a user has no flags, only fields in the sidebar, so before an
operator reports an error each ``--flag`` that is also a field of ``scene.urushi`` is replaced
by that field's label, read from the registered properties (renaming a field renames it here
too). Flags whose field is spelled differently are in :data:`FIELD_OF_FLAG`; a flag with no
field (an option that exists only on the command line) is left as it is.
"""

from __future__ import annotations

import re
import bpy

#: CLI flag → property identifier where the two differ (a flag of two numbers, a shortened name).
FIELD_OF_FLAG = {"pitch-um": "pitch_x_um", "crop": "use_crop", "region": "use_region",
                 # lengths and angles are scene-unit fields without the unit in their name
                 "distance-mm": "distance", "light-radius-mm": "light_radius",
                 "camera-distance-mm": "camera_distance", "camera-tilt-deg": "camera_tilt",
                 "light-distance-mm": "light_distance", "light-tilt-deg": "light_tilt",
                 "anisotropy-angle-deg": "anisotropy_angle",
                 # file fields are named for what the file holds
                 "white": "white_frames", "library": "library_path", "calibration": "calibration_path",
                 "mesh": "mesh_path", "hdr": "hdr_path"}

_FLAG = re.compile(r"--([a-z][a-z0-9]*(?:-[a-z0-9]+)*)")


def field_labels() -> dict[str, str]:
    """Property identifier → label for every field under ``scene.urushi`` (first group wins).

    Read on each call (a few hundred properties): labels follow a re-registered add-on.
    """
    labels: dict[str, str] = {}
    root = bpy.types.Scene.bl_rna.properties.get("urushi")
    if root is None:
        return labels
    for group in root.fixed_type.properties:
        if group.type not in {'POINTER', 'COLLECTION'} or group.identifier == "rna_type":
            continue
        for prop in group.fixed_type.properties:
            if prop.identifier != "rna_type" and prop.name:
                labels.setdefault(prop.identifier, prop.name)
    return labels


def in_blender_words(message: str) -> str:
    """``message`` with each ``--flag`` that is a panel field replaced by the field's label.

    Examples
    --------
    >>> in_blender_words("scan.csv carries no units; give the height unit (--height-unit nm|um|mm|m)")
    'scan.csv carries no units; give the height unit (Height Unit nm|um|mm|m)'
    """
    labels = field_labels()

    def label(match: re.Match) -> str:
        flag = match.group(1)
        field = FIELD_OF_FLAG.get(flag, flag.replace("-", "_"))
        return labels.get(field, match.group(0))

    return _FLAG.sub(label, message)
