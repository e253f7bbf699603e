"""Operators: one workflow per file, thin wrappers that call core/addon and report errors.

``classes`` is registered in order and unregistered in reverse (node_wrangler style). The shared
shapes are ``_base.UrushiOperator`` (poll reasons, errors → reports) and ``_job.JobOperator``
(long work: modal with progress and Esc). Menus and drop handlers are UI: panels/menus.py.
"""

from __future__ import annotations

from . import choose_file, doctor
from . import create_material, material_from_maps, material_preview
from . import measure_roughness
from . import merge_hdr
from . import fit_flat
from . import build_capture_scene, fit_curved
from . import campaign_open, campaign_run
from . import calibrate, library_add, library_apply, library_duplicate, library_export, library_import, library_load_presets, library_remove
from . import library_publish
from . import open_image

classes: tuple[type, ...] = (
    doctor.URUSHI_OT_doctor,
    choose_file.URUSHI_OT_choose_file,
    measure_roughness.URUSHI_OT_measure_roughness,
    merge_hdr.URUSHI_OT_hdr_add_files,
    merge_hdr.URUSHI_OT_hdr_clear_files,
    merge_hdr.URUSHI_OT_merge_hdr,
    fit_flat.URUSHI_OT_fit_flat,
    library_add.URUSHI_OT_library_add,
    library_remove.URUSHI_OT_library_remove,
    library_duplicate.URUSHI_OT_library_duplicate,
    library_import.URUSHI_OT_library_import,
    library_export.URUSHI_OT_library_export,
    library_load_presets.URUSHI_OT_library_load_presets,
    library_apply.URUSHI_OT_library_apply,
    library_publish.URUSHI_OT_library_publish,
    library_publish.URUSHI_OT_register_asset_library,
    calibrate.URUSHI_OT_calibrate,
    create_material.URUSHI_OT_create_material,
    create_material.URUSHI_OT_rebuild_material,
    material_from_maps.URUSHI_OT_material_from_maps,
    material_preview.URUSHI_OT_material_preview,
    build_capture_scene.URUSHI_OT_build_capture_scene,
    fit_curved.URUSHI_OT_fit_curved,
    campaign_open.URUSHI_OT_campaign_open,
    campaign_run.URUSHI_OT_campaign_run,
    open_image.URUSHI_OT_open_image,
)
