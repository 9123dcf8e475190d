irmocap_add_library(reconstruct
  SOURCES triangulate.cc reconstructor.cc
  PUBLIC_DEPS irmocap_camera)
