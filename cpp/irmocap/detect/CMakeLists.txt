irmocap_add_library(detect
  SOURCES blob_detector.cc image_filter.cc
  PUBLIC_DEPS irmocap_source)
