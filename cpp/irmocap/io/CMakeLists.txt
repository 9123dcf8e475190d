# io: file formats other tools read and write (C3D so far; RAW, CSM, TRC, BVH come with issue 5).
irmocap_add_library(io
  SOURCES c3d.cc trc.cc raw.cc bvh.cc
  PUBLIC_DEPS irmocap_geometry irmocap_util irmocap_skeleton)
