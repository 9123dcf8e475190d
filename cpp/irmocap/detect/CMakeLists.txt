irmocap_add_library(detect
  SOURCES blob_detector.cc blob_splitter.cc image_filter.cc static_mask.cc
  PUBLIC_DEPS irmocap_source)
