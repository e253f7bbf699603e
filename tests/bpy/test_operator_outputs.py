"""Operators that write files write all of them or none (issue 15), through the command line's
staging (core/util/atomic.Staging): a job operator's files move into place only after its work
succeeded; a failed or cancelled job, and a failed publish, leave the folder as it was."""

from __future__ import annotations

import hashlib
from pathlib import Path

import bpy
import pytest

from urushi.addon import assets, library
from urushi.core.calibration import library as core_library
from urushi.core.export import asset_catalog
from urushi.core.synthetic import raw_bracket as rb
from urushi.core.util.progress import Cancelled
from urushi.operators._job import JobOperator


def _state(folder: Path) -> dict[str, str]:
    """Every entry under ``folder`` (folders too, so a leftover private folder shows) and its bytes."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
            for p in sorted(folder.rglob("*"))}


@pytest.fixture(scope="module")
def bracket(tmp_path_factory) -> list[Path]:
    folder = tmp_path_factory.mktemp("staged_hdr")
    scene = rb.highlight_radiance((32, 32), peak=1.0e4, width_px=3.0)
    return rb.write_bracket(scene, folder, (4e-4, 3.2e-3, 2.56e-2), gain_dn_per_unit=1000.0, seed=3)


def test_merge_writes_the_exr_and_its_variance_together_or_neither(registered, bracket, tmp_path) -> None:
    bpy.ops.urushi.hdr_add_files(role='BRACKET', directory=str(bracket[0].parent),
                                 files=[{"name": p.name} for p in bracket])
    props = bpy.context.scene.urushi.hdr
    props.output_path = str(tmp_path / "sample.exr")
    (tmp_path / "sample.variance.exr").mkdir()  # the side file's destination is blocked
    before = _state(tmp_path)
    with pytest.raises(RuntimeError, match=r"sample\.variance\.exr is a folder where an output file goes"):
        bpy.ops.urushi.merge_hdr()
    assert _state(tmp_path) == before and not props.has_result  # no EXR, no private folder, no result
    (tmp_path / "sample.variance.exr").rmdir()
    assert bpy.ops.urushi.merge_hdr() == {'FINISHED'}
    assert sorted(_state(tmp_path)) == ["sample.exr", "sample.variance.exr"] and props.has_result


class URUSHI_OT_test_staged_job(JobOperator, bpy.types.Operator):
    """A job that writes two staged files, then succeeds or is cancelled (the test's switch)."""

    bl_idname = "urushi.test_staged_job"
    bl_label = "Staged Job"
    folder: bpy.props.StringProperty()
    cancel_after_writing: bpy.props.BoolProperty()

    def prepare(self, context):
        paths = [self.staging.file(Path(self.folder) / name) for name in ("a.txt", "b.txt")]
        cancel = self.cancel_after_writing

        def work(progress, on_main):
            for path in paths:
                path.write_text("written by the job")
            if cancel:
                raise Cancelled("the user pressed Esc")
            return None

        return work

    def apply(self, context, result):
        assert (Path(self.folder) / "a.txt").is_file()  # committed before apply, which may load them


@pytest.fixture()
def staged_job(registered):
    bpy.utils.register_class(URUSHI_OT_test_staged_job)
    yield bpy.ops.urushi.test_staged_job
    bpy.utils.unregister_class(URUSHI_OT_test_staged_job)


def test_a_cancelled_job_leaves_no_file_and_a_finished_one_all(staged_job, tmp_path) -> None:
    assert staged_job(folder=str(tmp_path), cancel_after_writing=True) == {'CANCELLED'}
    assert _state(tmp_path) == {}
    assert staged_job(folder=str(tmp_path), cancel_after_writing=False) == {'FINISHED'}
    assert sorted(_state(tmp_path)) == ["a.txt", "b.txt"]


def test_publish_writes_the_blend_and_its_catalog_together_or_neither(empty_scene, tmp_path) -> None:
    lib = core_library.presets()
    (tmp_path / asset_catalog.CATALOG_FILE).mkdir()  # the catalog's destination is blocked
    before = _state(tmp_path)
    with pytest.raises(Exception, match=r"blender_assets\.cats\.txt is a folder where an output file goes"):
        assets.publish(lib, tmp_path / "Measured.blend", previews=False)
    assert _state(tmp_path) == before  # the .blend did not go in without its catalog


def test_publish_operator_failing_leaves_the_folder_as_it_was(registered, tmp_path) -> None:
    library.add_or_update_sample(bpy.context.scene, "plate", kind="plastic", R=0.05, m=0.003)
    (tmp_path / asset_catalog.CATALOG_FILE).mkdir()
    before = _state(tmp_path)
    with pytest.raises(RuntimeError, match=r"is a folder where an output file goes"):
        bpy.ops.urushi.library_publish(filepath=str(tmp_path / "Scene Assets.blend"), register_library=False)
    assert _state(tmp_path) == before
