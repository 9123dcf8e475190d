# io: file formats other tools read and write: C3D, TRC, CSM, BVH and the thesis RAW.
irmocap_add_library(io
  SOURCES marker_trajectories.cc point_kinds.cc c3d.cc trc.cc csm.cc raw.cc bvh.cc streaming_writer.cc
  PUBLIC_DEPS irmocap_geometry irmocap_util irmocap_skeleton)
