# track: rigid models (teaching, models.toml) and their recognition and tracking in a frame's 3D
# points (SYSTEM.md §2.5, §3).
irmocap_add_library(track
  SOURCES rigid_model.cc model_recognizer.cc model_teaching.cc model_file.cc
  PUBLIC_DEPS irmocap_reconstruct
  PRIVATE_DEPS tomlplusplus::tomlplusplus)
