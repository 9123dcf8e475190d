irmocap_add_library(geometry
  SOURCES cloud_grid.cc rigid3.cc rigid_fit.cc sphere_shell.cc two_bone_ik.cc
  PUBLIC_DEPS irmocap_util glm::glm
  PRIVATE_DEPS Eigen3::Eigen)
