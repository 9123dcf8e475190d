irmocap_add_library(util
  SOURCES check.cc atomic_file.cc regular_file.cc text.cc build_features.cc cpu_features.cc realtime.cc
  PUBLIC_DEPS Threads::Threads
  PRIVATE_INCLUDE_DIRS ${LIBDEFLATE_INCLUDE_DIR})
