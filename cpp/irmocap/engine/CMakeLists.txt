# The engine's own scheme ("synthetic": it needs the skeleton layer's actor), then the generated
# list of every layer's schemes (IrmocapHelpers.cmake, irmocap_add_source_schemes).
irmocap_add_source_schemes(engine HEADER irmocap/engine/source_schemes.h FUNCTION RegisterSyntheticSourceScheme)
irmocap_generate_source_schemes(${CMAKE_CURRENT_BINARY_DIR}/linked_source_schemes.cc scheme_layers)
irmocap_add_library(engine
  SOURCES pipeline.cc builtin_modules.cc session.cc raw_capture.cc stream_module.cc trajectory_export.cc c3d_export.cc
          record_module.cc drift_module.cc synthetic_scheme.cc dds_results_module.cc ${CMAKE_CURRENT_BINARY_DIR}/linked_source_schemes.cc
  PUBLIC_DEPS irmocap_detect irmocap_reconstruct irmocap_source irmocap_track irmocap_skeleton irmocap_io irmocap_net
              ${scheme_layers})
