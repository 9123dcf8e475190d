irmocap_add_library(source
  SOURCES frame_source.cc session_folder.cc replay_source.cc synthetic.cc session_writer.cc thesis_rig.cc ring_rig.cc
          v4l2_device.cc v4l2_source.cc nominal_rig.cc png_writer.cc png_reader.cc recorder.cc image_checksum.cc
          frame_set_synchronizer.cc mono_pixels.cc aravis_camera.cc aravis_source.cc
  PUBLIC_DEPS irmocap_camera
  PRIVATE_DEPS tomlplusplus::tomlplusplus opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio ${LIBDEFLATE_LIBRARY}
               PNG::PNG
               PkgConfig::ARAVIS
  PRIVATE_INCLUDE_DIRS ${LIBDEFLATE_INCLUDE_DIR})
