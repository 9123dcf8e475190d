irmocap_add_library(util
  SOURCES check.cc atomic_file.cc
  PUBLIC_DEPS Threads::Threads)
