"""Operator "Preview measured material": a rendered swatch of the material on a sake cup."""

from __future__ import annotations

import math

import bpy

from ._base import UrushiOperator

SIZE = 96          # pixels: a swatch, rendered in about a second
SAMPLES = 16


def render_swatch(material: bpy.types.Material, size: int = SIZE) -> bpy.types.Image:
    """Render ``material`` on a synthetic sake cup in a temporary scene; return a float image.

    Camera 0.2 m away tilted 35°, a 5 mm sphere light 0.3 m away tilted 35° the other way
    (so the flat inner bottom shows the specular highlight), a dim grey world as fill.
    The temporary scene and its objects are removed afterwards.
    """
    from ..addon import images, render, scenes
    from ..core.synthetic.shapes import sake_cup

    scene = bpy.data.scenes.new("Urushi Preview")
    made: list = []   # (ID block, the bpy.data collection it lives in), removed in reverse
    try:
        scenes.configure_direct_light_cycles(scene, samples=SAMPLES)
        scene.render.resolution_x = scene.render.resolution_y = size
        world = bpy.data.worlds.new("Urushi Preview World")
        world.color = (0.05, 0.05, 0.05)
        scene.world = world
        cup = scenes.mesh_object("Urushi Preview Cup", sake_cup(n_profile=32, n_around=64))
        mesh = cup.data
        mesh.materials.append(material)
        cam_data = bpy.data.cameras.new("Urushi Preview Camera")
        cam_data.lens_unit = 'FOV'
        cam_data.angle = math.radians(28.0)
        light_data = bpy.data.lights.new("Urushi Preview Light", 'POINT')
        light_data.energy = 4.0 * math.pi * 2.0
        light_data.shadow_soft_size = 0.005
        made += [(world, bpy.data.worlds), (mesh, bpy.data.meshes), (cam_data, bpy.data.cameras),
                 (light_data, bpy.data.lights)]
        tilt = math.radians(35.0)
        objects = [cup, bpy.data.objects.new("Urushi Preview Camera", cam_data),
                   bpy.data.objects.new("Urushi Preview Light", light_data)]
        objects[1].matrix_world = scenes.look_at_matrix((0.2 * math.sin(tilt), 0.0, 0.2 * math.cos(tilt)))
        objects[2].location = (-0.3 * math.sin(tilt), 0.0, 0.3 * math.cos(tilt))
        for obj in objects:
            scene.collection.objects.link(obj)
        scene.camera = objects[1]
        made += [(obj, bpy.data.objects) for obj in objects]
        pixels = render.render_to_array(scene)
    finally:
        for block, data in reversed(made):
            data.remove(block)
        bpy.data.scenes.remove(scene)
    return images.array_to_image(pixels, f"Urushi Preview {material.name}")


class URUSHI_OT_material_preview(UrushiOperator, bpy.types.Operator):
    """Render a small swatch of the active Urushi material on a sake cup, shown in the panel"""

    bl_idname = "urushi.material_preview"
    bl_label = "Preview Measured Material"

    @classmethod
    def unavailable(cls, context: bpy.types.Context) -> str | None:
        from ..addon import scenes

        obj = context.active_object
        if obj is None or obj.active_material is None:
            return "The active object has no material to preview"
        return scenes.preview_rendering()

    def run(self, context: bpy.types.Context) -> None:
        from ..core.util.errors import UrushiInputError

        material = context.active_object.active_material
        try:
            image = render_swatch(material)
        except (RuntimeError, ValueError) as exc:  # Cycles refused the render
            raise UrushiInputError(f"preview of {material.name} failed: {exc}") from exc
        context.scene.urushi.material.preview_image = image
        self.report({'INFO'}, f"{image.name}: {image.size[0]} × {image.size[1]} px")
