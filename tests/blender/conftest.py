# inspect_glb.py runs inside Blender (it imports bpy): not a module for pytest to import.
collect_ignore = ["inspect_glb.py"]
