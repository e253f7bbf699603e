"""Operator "Measured Material From Maps": a measured material textured with the maps of ``urushi maps``."""

from __future__ import annotations

from pathlib import Path

import bpy

from ._base import UrushiOperator


class URUSHI_OT_material_from_maps(UrushiOperator, bpy.types.Operator):
    """Create a measured material from a maps folder (urushi maps -o DIR): normal and m maps at the scan's real
    size on the selected objects' UV maps; builder, IOR and colour from the Measured Material section"""

    bl_idname = "urushi.material_from_maps"
    bl_label = "Measured Material From Maps"
    handled = UrushiOperator.handled + (ValueError,)

    directory: bpy.props.StringProperty(name="Maps Folder", subtype='DIR_PATH',
                                        description="Folder written by urushi maps (maps.json and the EXRs)")
    scale: bpy.props.FloatProperty(name="Scale", default=1.0, min=1e-3, soft_min=0.1, soft_max=100.0,
                                   description="Size of one tile relative to the scan's real size (1: as measured)")
    pack: bpy.props.BoolProperty(name="Pack Images", default=False,
                                 description="Keep the maps inside the .blend, so that the material (or an asset made "
                                             "from it) works without the maps folder")
    anisotropic: bpy.props.BoolProperty(name="Anisotropic", default=False,
                                        description="Per-pixel anisotropic roughness from the folder's anisotropy.exr "
                                                    "(R_u, R_v and angle; eq. 13 per axis) on a tangent along the "
                                                    "UV map's u, the scan's +x")

    def invoke(self, context: bpy.types.Context, event: bpy.types.Event) -> set[str]:
        context.window_manager.fileselect_add(self)
        return {'RUNNING_MODAL'}

    def run(self, context: bpy.types.Context) -> None:
        from ..addon import material_maps, materials
        from ..core.maps import files

        folder = Path(bpy.path.abspath(self.directory))
        desc = files.read_description(folder)
        meshes = [o for o in context.selected_objects if o.type == 'MESH']
        uv_unit = material_maps.uv_unit_length_m(meshes[0], context.scene) if meshes else 1.0
        props = context.scene.urushi.material
        cal = desc["settings"].get("calibration") or {}
        floored = desc["statistics"]["m_floored_points"]
        mat = materials.build_material(
            f"{Path(str(desc.get('scan') or folder.name)).stem} maps", desc["statistics"]["m"]["mean"],
            builder=props.builder, ior=props.ior, base_color=tuple(props.base_color),
            provenance={"R": desc["separation"]["R_micro"], "calibration": cal.get("source", desc["settings"]["m_from"]),
                        "source_files": [str(desc.get("scan") or folder)],
                        "warnings": [f"{floored} points of the m map are at its floor (eq. 13 below zero)"]
                        if floored else []},
            maps=str(folder), maps_uv_unit_m=uv_unit / self.scale, anisotropic=self.anisotropic)
        if self.pack:
            material_maps.pack_images(mat)
        assigned = materials.assign(mat, meshes)
        if not assigned:
            mat.use_fake_user = True
        self.warn(materials.material_provenance(mat)["warnings"])
        size = " × ".join(f"{v * 1e3 * self.scale:.3g}" for v in desc["size_m"])
        self.report({'INFO'}, f"{mat.name}: tile {size} mm, mean m = {desc['statistics']['m']['mean']:.4g}"
                              f"{' on ' + ', '.join(assigned) if assigned else ' (no mesh selected: kept)'}")
