irmocap_add_library(util
  SOURCES check.cc atomic_file.cc regular_file.cc text.cc
  PUBLIC_DEPS Threads::Threads)
