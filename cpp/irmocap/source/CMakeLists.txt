set(source_sources
  frame_source.cc source_registry.cc session_folder.cc replay_source.cc synthetic.cc session_writer.cc
  v4l2_device.cc v4l2_source.cc nominal_rig.cc png_writer.cc png_reader.cc recorder.cc image_checksum.cc
  frame_set_synchronizer.cc mono_pixels.cc)
set(source_private_deps "")
if(IRMOCAP_WITH_ARAVIS)  # optional at configure time (top-level CMakeLists.txt)
  list(APPEND source_sources aravis_camera.cc aravis_source.cc gobject_release.cc)
  list(APPEND source_private_deps PkgConfig::ARAVIS)
endif()
irmocap_add_library(source
  SOURCES ${source_sources}
  PUBLIC_DEPS irmocap_camera
  PRIVATE_DEPS tomlplusplus::tomlplusplus opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio ${LIBDEFLATE_LIBRARY}
               PNG::PNG ${source_private_deps}
  PRIVATE_INCLUDE_DIRS ${LIBDEFLATE_INCLUDE_DIR})
