"""The "Urushi Measured" asset library: library samples published as material assets.

:func:`publish` builds one measured material per sample of a
:class:`urushi.core.calibration.library.Library` (m as measured, else R through the
calibration, eq. 13), marks it as an asset in the catalog ``Urushi Measured/<Kind>`` with
tags (kind, source, gloss, m range; :mod:`urushi.core.export.asset_catalog`), the provenance
(with its warnings) as the description and as the asset's ``urushi`` metadata, and a preview
rendered on the sake cup (:func:`urushi.addon.swatch.swatch_pixels`). It writes them into one
.blend and adds the catalogs to ``blender_assets.cats.txt`` beside it, so that folder is an
asset library; :func:`register_library` adds it to the preferences. The materials are removed
from the current file afterwards: publishing never changes the user's scene.

    from urushi.addon import assets
    from urushi.core.calibration import library
    result = assets.publish(library.presets(), "Measured.blend")
    assets.register_library(result.out.parent)
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
from pathlib import Path

import bpy
import numpy as np

from ..core.calibration import regression
from ..core.calibration.library import Library, Sample
from ..core.calibration.resolve import resolve_m
from ..core.export import asset_catalog, provenance
from ..core.util.atomic import Staging
from ..core.util.errors import UrushiInputError
from . import material_maps, materials

#: Preview size in pixels (Blender's large previews are 256², the Asset Browser shows them scaled).
PREVIEW_SIZE = 128
#: Blender's icon size of ID previews, pixels.
ICON_SIZE = 32


@dataclass(frozen=True)
class PublishResult:
    """What :func:`publish` wrote."""

    out: Path                                   #: the .blend with the assets
    catalog_file: Path                          #: ``blender_assets.cats.txt`` beside it
    assets: tuple[str, ...]                     #: material names, in library order
    skipped: tuple[tuple[str, str], ...] = ()   #: (sample, reason) of samples without m or R
    warnings: dict[str, list[str]] = field(default_factory=dict)   #: material → its warnings


def _srgb(linear: np.ndarray) -> np.ndarray:
    """Display encoding for the preview (IEC 61966-2-1 sRGB curve, clipped to 0…1)."""
    x = np.clip(linear, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


def _set_preview(material: bpy.types.Material, size: int) -> None:
    from .swatch import WHITE_RADIANCE, swatch_pixels

    pixels = swatch_pixels(material, size).astype(np.float64)
    pixels[..., :3] = _srgb(pixels[..., :3] / WHITE_RADIANCE)   # exposed so a white diffuser is 1
    pixels[..., 3] = 1.0
    rows = np.ascontiguousarray(pixels[::-1], dtype=np.float32)   # Blender's rows run bottom-up
    pick = np.linspace(0, size - 1, ICON_SIZE).round().astype(int)
    preview = material.preview_ensure()
    preview.image_size = (size, size)
    preview.image_pixels_float.foreach_set(rows.ravel())
    # The small icon too: lists and the material slot show it, and left empty it is drawn from nothing.
    preview.icon_size = (ICON_SIZE, ICON_SIZE)
    preview.icon_pixels_float.foreach_set(np.ascontiguousarray(rows[pick][:, pick]).ravel())


def _mark(material: bpy.types.Material, sample: Sample, catalog_id: str) -> None:
    prov = materials.material_provenance(material)
    material.asset_mark()
    data = material.asset_data
    data.catalog_id = catalog_id
    data.author = "Urushi"
    data.description = "\n".join(filter(None, [provenance.summary(prov, "\n"), sample.notes]))
    for tag in asset_catalog.tags_for(kind=sample.kind, source=sample.source, m=prov["m"]):
        data.tags.new(tag, skip_if_exists=True)
    # Not the material's own group: it stores unknown numbers as NaN, which crash the indexer.
    data["urushi"] = provenance.asset_metadata(prov)


def _take_name(material: bpy.types.Material, name: str, lent: list) -> None:
    """Give ``material`` the ``name`` that a material of the open file already has (Blender made it
    ``name.001``), so the asset is not published as "Urushi PVC.001": the file's material gets a
    temporary name, kept in ``lent`` as (material, name) to be given back."""
    if material.name == name or name not in bpy.data.materials:
        return
    other = bpy.data.materials[name]
    other.name = f"{name} (Urushi publishing)"
    lent.append((other, name))
    material.name = name


def publish(library: Library, out: str | Path, *, builder: str = "cook-torrance",
            calibration: regression.Calibration | None = None, calibration_label: str = "paper",
            previews: bool = True,
            preview_size: int = PREVIEW_SIZE, progress=None, staging: Staging | None = None) -> PublishResult:
    """Publish every sample of ``library`` as a material asset into the .blend ``out``.

    Parameters
    ----------
    library
        The samples; those with neither m nor R are skipped (listed in the result).
    out
        The .blend to write; ``blender_assets.cats.txt`` is merged beside it. Both are written
        through ``staging`` (the command line's, moved in when the command succeeds) or, without
        one, committed together at the end: never one without the other (issue 15).
    builder
        Material builder (:data:`urushi.addon.materials.BUILDERS`).
    calibration, calibration_label
        For samples with R only (default: the paper's, :data:`regression.PAPER`), and how the
        provenance names it.
    previews
        Render a ``preview_size``² swatch per sample (about a second each).
    progress
        Optional ``progress(fraction, message)`` callback.
    """
    out = Path(out)
    if out.suffix.lower() != ".blend":
        raise UrushiInputError(f"{out}: the asset library must be a .blend file; use -o NAME.blend")
    calibration = calibration or regression.PAPER
    catalog_file = out.parent / asset_catalog.CATALOG_FILE
    existing = catalog_file.read_text(encoding="utf-8") if catalog_file.is_file() else ""
    made: list[bpy.types.Material] = []
    lent: list[tuple[bpy.types.Material, str]] = []
    skipped: list[tuple[str, str]] = []
    try:
        planned = []
        for sample in library.samples:
            try:
                planned.append((sample, resolve_m(sample=sample.name, library=library, calibration=calibration,
                                                  calibration_label=calibration_label)))
            except UrushiInputError as exc:
                skipped.append((sample.name, str(exc)))
        if not planned:
            raise UrushiInputError("no sample has m or R: nothing to publish")
        text, ids = asset_catalog.merged_catalogs(
            existing, [asset_catalog.catalog_path(s.kind) for s, _ in planned])
        for i, (sample, inputs) in enumerate(planned):
            if progress:
                progress(i / len(planned), f"publishing {sample.name}")
            maps = material_maps.sample_maps(sample)  # packed: an asset travels without its maps folder
            material = materials.build_material(inputs.name, inputs.m, builder=builder, ior=inputs.ior,
                                                base_color=inputs.base_color, provenance=inputs.provenance(), maps=maps)
            if maps:
                material_maps.pack_images(material)
            made.append(material)
            _take_name(material, inputs.name, lent)
            _mark(material, sample, ids[asset_catalog.catalog_path(sample.kind)])
            if previews:
                _set_preview(material, preview_size)
        with contextlib.ExitStack() as own:
            stage = staging if staging is not None else own.enter_context(Staging())
            bpy.data.libraries.write(str(stage.file(out)), set(made), fake_user=True)
            stage.file(catalog_file).write_text(text, encoding="utf-8")
        return PublishResult(out, catalog_file, tuple(m.name for m in made), tuple(skipped),
                             {m.name: materials.material_provenance(m)["warnings"] for m in made})
    finally:
        for material in made:
            bpy.data.materials.remove(material)
        for material, name in lent:
            material.name = name


def register_library(directory: str | Path, name: str = asset_catalog.CATALOG_ROOT) -> str:
    """Add ``directory`` to Preferences ▸ File Paths ▸ Asset Libraries (once); return the library's name.

    A library with that directory already registered is kept as it is.
    """
    directory = str(Path(directory).resolve())
    libraries = bpy.context.preferences.filepaths.asset_libraries
    for lib in libraries:
        if Path(bpy.path.abspath(lib.path)).resolve() == Path(directory):
            return lib.name
    return libraries.new(name=name, directory=directory).name
