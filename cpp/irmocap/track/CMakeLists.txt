# track: rigid models and their recognition in a frame's 3D points (SYSTEM.md §2.5).
irmocap_add_library(track
  SOURCES rigid_model.cc model_recognizer.cc
  PUBLIC_DEPS irmocap_reconstruct)
