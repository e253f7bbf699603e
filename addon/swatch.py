"""Rendered swatches of measured materials: the material on a sake cup, for previews and assets."""

from __future__ import annotations

import math

import bpy
import numpy as np

SIZE = 96          # pixels: a swatch, rendered in about a second
SAMPLES = 16
LIGHT_INTENSITY = 2.0    # W/sr of the point light (Cycles: power P = 4π·I)
LIGHT_DISTANCE = 0.3     # m
TILT = math.radians(35.0)
#: Radiance of a white Lambertian cup bottom, I·cos(tilt)/(π d²) (W sr⁻¹ m⁻²): divide by it
#: to show the swatch with a white diffuser at 1.
WHITE_RADIANCE = LIGHT_INTENSITY * math.cos(TILT) / (math.pi * LIGHT_DISTANCE ** 2)


def swatch_pixels(material: bpy.types.Material, size: int = SIZE) -> np.ndarray:
    """Render ``material`` on a synthetic sake cup in a temporary scene; float32 (size, size, 4), row 0 = top.

    Camera 0.2 m away tilted 35°, a 5 mm sphere light 0.3 m away tilted 35° the other way
    (so the flat inner bottom shows the specular highlight), a dim grey world as fill.
    The temporary scene and its objects are removed afterwards.
    """
    from . import render, scenes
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
        light_data.energy = 4.0 * math.pi * LIGHT_INTENSITY
        light_data.shadow_soft_size = 0.005
        made += [(world, bpy.data.worlds), (mesh, bpy.data.meshes), (cam_data, bpy.data.cameras),
                 (light_data, bpy.data.lights)]
        tilt = TILT
        objects = [cup, bpy.data.objects.new("Urushi Preview Camera", cam_data),
                   bpy.data.objects.new("Urushi Preview Light", light_data)]
        objects[1].matrix_world = scenes.look_at_matrix((0.2 * math.sin(tilt), 0.0, 0.2 * math.cos(tilt)))
        objects[2].location = (-LIGHT_DISTANCE * math.sin(tilt), 0.0, LIGHT_DISTANCE * math.cos(tilt))
        for obj in objects:
            scene.collection.objects.link(obj)
        scene.camera = objects[1]
        made += [(obj, bpy.data.objects) for obj in objects]
        return render.render_to_array(scene)
    finally:
        for block, data in reversed(made):
            data.remove(block)
        bpy.data.scenes.remove(scene)


def render_swatch(material: bpy.types.Material, size: int = SIZE) -> bpy.types.Image:
    """:func:`swatch_pixels` as a float image ``"Urushi Preview <material>"`` (replaced if it exists)."""
    from . import images

    return images.array_to_image(swatch_pixels(material, size), f"Urushi Preview {material.name}")
