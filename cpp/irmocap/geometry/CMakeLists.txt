irmocap_add_library(geometry
  SOURCES rigid3.cc
  PUBLIC_DEPS irmocap_util glm::glm)
