"""UI only: the Urushi tab in the 3D viewport's sidebar and the Material tab section.

Sub-panels set ``bl_parent_id = "URUSHI_PT_main"`` and appear in ``classes`` in workflow
order (measure R → merge HDR → fit m → calibrate → material → scene/fit curved).
"""

from __future__ import annotations

from . import hdr, library, main
from . import roughness
from . import fit_flat
from . import material
from . import capture
from . import campaign

classes: tuple[type, ...] = (
    main.URUSHI_PT_main,
    roughness.URUSHI_PT_roughness,
    hdr.URUSHI_MT_hdr_estimator,
    hdr.URUSHI_PT_hdr,
    fit_flat.URUSHI_PT_fit_flat,
    library.URUSHI_UL_samples,
    library.URUSHI_PT_library,
    material.URUSHI_PT_material,
    material.URUSHI_PT_material_properties,
    capture.URUSHI_PT_capture,
    campaign.URUSHI_UL_campaign_steps,
    campaign.URUSHI_PT_campaign,
)
