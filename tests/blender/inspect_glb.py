"""Run inside Blender: blender -b --factory-startup --python inspect_glb.py -- FILE.glb OUT.json

Imports FILE.glb with Blender's glTF importer and writes what the material's node tree holds:
for each image texture node its image's colour space and the sockets it feeds.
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

path, out = sys.argv[sys.argv.index("--") + 1:][:2]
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
