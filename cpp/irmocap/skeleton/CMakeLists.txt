# skeleton: the 20-joint H-Anim skeleton and the actor configuration (.mocap). The fitter
# (SYSTEM.md §5) comes with the rigid models (track layer).
irmocap_add_library(skeleton
  SOURCES skeleton.cc mocap_config.cc skeleton_queue.cc
  PUBLIC_DEPS irmocap_geometry
  PRIVATE_DEPS tomlplusplus::tomlplusplus)
