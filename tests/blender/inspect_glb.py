"""Import a .glb with Blender's glTF importer and report the material's node tree as JSON.

    blender -b --factory-startup --python inspect_glb.py -- FILE.glb OUT.json [RENDER_DIR]
    python inspect_glb.py FILE.glb OUT.json [RENDER_DIR]      (with the bpy wheel installed)

For each image texture node: its image's colour space and the sockets it feeds. With RENDER_DIR,
also renders the quad with Cycles under a grazing light twice, with the normal map linked and
unlinked, and reports the RMS difference of the two renders (relief shows up as a difference).
"""
import json
import sys

import bpy
import numpy

# Debian's Blender 3.4 glTF importer still uses numpy's alias np.bool, which numpy 1.24 (Debian's)
# removed; give it back so the importer runs.
if not hasattr(numpy, "bool") or numpy.bool is not bool:
    try:
        numpy.bool = bool
    except Exception:
        pass

ARGS = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
path, out = ARGS[:2]
try:
    bpy.ops.preferences.addon_enable(module="io_scene_gltf2")
except Exception:  # already enabled (the blender executable) or built in
    pass
for obj in list(bpy.data.objects):
    bpy.data.objects.remove(obj)
bpy.ops.import_scene.gltf(filepath=path)
report = {"objects": [o.name for o in bpy.data.objects], "materials": {}}
for mat in bpy.data.materials:
    if not mat.use_nodes:
        continue
    nodes = []
    for node in mat.node_tree.nodes:
        entry = {"type": node.bl_idname, "name": node.name}
        if node.bl_idname == "ShaderNodeTexImage" and node.image is not None:
            entry["colorspace"] = node.image.colorspace_settings.name
            entry["image"] = node.image.name
        entry["links_out"] = [
            [link.to_node.bl_idname, link.to_socket.name]
            for output in node.outputs for link in output.links]
        nodes.append(entry)
    report["materials"][mat.name] = nodes
mesh_objects = [o for o in bpy.data.objects if o.type == "MESH"]
if mesh_objects:
    me = mesh_objects[0].data
    report["uv_layers"] = [uv.name for uv in me.uv_layers]
    report["vertices"] = len(me.vertices)
with open(out, "w") as f:
    json.dump(report, f, indent=1)

# Optional: render the quad with Cycles (lit from a grazing angle) with the normal map linked,
# then with the Normal Map node unlinked, and report how much the two renders differ.
if len(ARGS) > 2:
    import math

    folder = ARGS[2]
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 16
    scene.cycles.use_denoising = False
    scene.render.resolution_x = scene.render.resolution_y = 48
    scene.render.image_settings.file_format = "PNG"
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    camera.data.type = "ORTHO"
    camera.data.ortho_scale = 1.0
    # The importer turns glTF's +Y up into Blender's +Z: the quad faces -Y.
    camera.location = (0.0, -2.0, 0.0)
    camera.rotation_euler = (math.radians(90.0), 0.0, 0.0)  # looking along +Y
    scene.collection.objects.link(camera)
    scene.camera = camera
    sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
    sun.data.energy = 4.0
    # Shining along (0.94, 0.34, 0): onto the quad at 20 degrees from its plane, from -x.
    sun.rotation_euler = (math.radians(90.0), 0.0, math.radians(-70.0))
    scene.collection.objects.link(sun)
    renders = {}
    mat = bpy.data.materials["heightnorm"]
    normal_node = next(n for n in mat.node_tree.nodes if n.bl_idname == "ShaderNodeNormalMap")
    for label in ("mapped", "flat"):
        if label == "flat":
            for link in list(normal_node.outputs[0].links):
                mat.node_tree.links.remove(link)
        scene.render.filepath = f"{folder}/{label}.png"
        bpy.ops.render.render(write_still=True)
        image = bpy.data.images.load(scene.render.filepath)
        pixels = list(image.pixels)
        renders[label] = [sum(pixels[i:i + 3]) / 3 for i in range(0, len(pixels), 4)]
    diff = [a - b for a, b in zip(renders["mapped"], renders["flat"], strict=True)]
    mean = sum(diff) / len(diff)
    report["render_difference_rms"] = math.sqrt(sum((d - mean) ** 2 for d in diff) / len(diff))
    flat = renders["flat"]
    flat_mean = sum(flat) / len(flat)
    report["flat_render_std"] = math.sqrt(sum((v - flat_mean) ** 2 for v in flat) / len(flat))
    report["flat_render_mean"] = flat_mean
    with open(out, "w") as f:
        json.dump(report, f, indent=1)
