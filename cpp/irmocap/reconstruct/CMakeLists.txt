irmocap_add_library(reconstruct
  SOURCES triangulate.cc reconstructor.cc marker_predictor.cc marker_continuation.cc camera_drift.cc
  PUBLIC_DEPS irmocap_camera)
