"""Blender's Cycles bake of a sculpt, for tests/test_bake.py (run with the bpy wheel):

    python blender_bake.py OUT SIZE EXTRUSION DISTANCE

Makes a UV-unwrapped Suzanne (quads; the low poly) and a subdivided, displaced copy (the high
poly), exports both as OBJ, and bakes the high poly's normals into the low poly's UVs (tangent
space, selected to active, cage-less extrusion, 1 sample, no margin). Writes low.obj, high.obj
and blender_normal.npy (float32 (SIZE, SIZE, 4), rows top-down) into OUT; prints a JSON line.
"""
import json
import sys
import time

import bpy
import numpy as np

out, size = sys.argv[1], int(sys.argv[2])
extrusion, distance = float(sys.argv[3]), float(sys.argv[4])
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.mesh.primitive_monkey_add(size=2)
low = bpy.context.active_object
low.name = "low"
bpy.ops.object.mode_set(mode="EDIT")
bpy.ops.mesh.select_all(action="SELECT")
bpy.ops.uv.smart_project(island_margin=0.03)
bpy.ops.object.mode_set(mode="OBJECT")
bpy.ops.object.shade_smooth()
bpy.ops.object.duplicate()
high = bpy.context.active_object
high.name = "high"
sub = high.modifiers.new("sub", "SUBSURF")
sub.levels = sub.render_levels = 3
tex = bpy.data.textures.new("noise", "CLOUDS")
tex.noise_scale = 0.15
disp = high.modifiers.new("disp", "DISPLACE")
disp.texture = tex
disp.strength = 0.04
disp.mid_level = 0.5
bpy.ops.object.modifier_apply(modifier="sub")
bpy.ops.object.modifier_apply(modifier="disp")
bpy.ops.object.shade_smooth()
for obj, name in ((low, "low"), (high, "high")):
    bpy.ops.object.select_all(action="DESELECT")
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.wm.obj_export(filepath=f"{out}/{name}.obj", export_selected_objects=True,
                          export_uv=True, export_normals=True, export_materials=False,
                          forward_axis="Y", up_axis="Z")
scene = bpy.context.scene
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = 1
image = bpy.data.images.new("bake", size, size, float_buffer=True, alpha=True)
image.colorspace_settings.name = "Non-Color"
image.generated_color = (0, 0, 0, 0)
mat = bpy.data.materials.new("m")
mat.use_nodes = True
node = mat.node_tree.nodes.new("ShaderNodeTexImage")
node.image = image
mat.node_tree.nodes.active = node
low.data.materials.clear()
low.data.materials.append(mat)
bpy.ops.object.select_all(action="DESELECT")
high.select_set(True)
low.select_set(True)
bpy.context.view_layer.objects.active = low
t = time.perf_counter()
bpy.ops.object.bake(type="NORMAL", normal_space="TANGENT", use_selected_to_active=True,
                    cage_extrusion=extrusion, max_ray_distance=distance, margin=0,
                    use_clear=True)
bake_s = time.perf_counter() - t
px = np.empty(size * size * 4, np.float32)
image.pixels.foreach_get(px)
# Blender's image rows run bottom-up
np.save(f"{out}/blender_normal.npy", px.reshape(size, size, 4)[::-1])
print(json.dumps({"bake_s": bake_s, "version": bpy.app.version_string,
                  "high_triangles": sum(len(p.vertices) - 2 for p in high.data.polygons),
                  "low_quads": sum(len(p.vertices) == 4 for p in low.data.polygons)}))
