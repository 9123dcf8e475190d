irmocap_add_library(engine
  SOURCES pipeline.cc builtin_modules.cc session.cc raw_capture.cc stream_module.cc trajectory_export.cc c3d_export.cc
          record_module.cc drift_module.cc
  PUBLIC_DEPS irmocap_detect irmocap_reconstruct irmocap_source irmocap_track irmocap_skeleton irmocap_io irmocap_net)
