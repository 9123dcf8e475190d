irmocap_add_library(camera
  SOURCES camera_model.cc image_mask.cc rig.cc thesis_rig.cc ring_rig.cc
  PUBLIC_DEPS irmocap_geometry
  PRIVATE_DEPS tomlplusplus::tomlplusplus)
