"""Run by Blender (blender -b --python this.py -- in.bvh out.json [SCALE UPDATE_FPS]): imports a BVH
with Blender's own importer and writes every bone's world head (and tail) position per frame, in
Blender units, and the scene's frame rate. SCALE (the importer's global_scale, default 1) and
UPDATE_FPS ("1": update_scene_fps, default off) are the import settings; without them, Blender's
defaults."""

import builtins
import json
import sys

import bpy

args = sys.argv[sys.argv.index("--") + 1 :]
bvh_path, out_path = args[:2]
settings = {}
if len(args) > 2:
    settings = {"global_scale": float(args[2]), "update_scene_fps": args[3] == "1"}

# Blender 3.4's importer opens files with mode 'rU', which Python 3.11 rejects.
_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    return _open(file, mode.replace("U", ""), *args, **kwargs)


builtins.open = _open_without_u
bpy.ops.import_anim.bvh(filepath=bvh_path, **settings)  # defaults: forward -Z, up Y, scale 1, frames from 1
builtins.open = _open

armature = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
scene = bpy.context.scene
action = armature.animation_data.action
first, last = (int(round(v)) for v in action.frame_range)
frames, tails = [], []
for n in range(first, last + 1):
    scene.frame_set(n)
    frames.append({b.name: list(armature.matrix_world @ b.head) for b in armature.pose.bones})
    tails.append({b.name: list(armature.matrix_world @ b.tail) for b in armature.pose.bones})
with open(out_path, "w") as f:
    json.dump({"first_frame": first, "frames": frames, "tails": tails,
               "fps": scene.render.fps / scene.render.fps_base}, f)
