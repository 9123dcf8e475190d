# One gtest binary per test file; ctest names them <layer>/<name> (ctest -R detect/).
irmocap_add_test(util bounded_queue)
irmocap_add_test(util object_pool)
irmocap_add_test(util atomic_file)
irmocap_add_test(util text)
irmocap_add_test(geometry rigid3)
irmocap_add_test(geometry rigid_fit)
irmocap_add_test(geometry sphere_shell)
irmocap_add_test(geometry two_bone_ik)
irmocap_add_test(camera camera_model DEPS opencv_core opencv_calib3d)
irmocap_add_test(camera rig)
irmocap_add_test(source synthetic)
irmocap_add_test(source replay_source DEPS opencv_core opencv_imgcodecs opencv_videoio)
irmocap_add_test(source v4l2_source DEPS opencv_core opencv_imgcodecs opencv_imgproc)
irmocap_add_test(source recorder DEPS opencv_core opencv_imgcodecs)
irmocap_add_test(source frame_set_synchronizer)
irmocap_add_test(source mono_pixels)
if(IRMOCAP_WITH_ARAVIS)  # optional at configure time
  irmocap_add_test(source aravis_source DEPS GTest::gmock)
  # Two fake GigE Vision cameras need a private network namespace with a second loopback address.
  # (so ctest runs it through run_in_netns.sh; it skips, saying why, where no namespace can be made).
  add_executable(test_source_aravis_gige ${CMAKE_CURRENT_SOURCE_DIR}/source/aravis_gige_test.cc)
  target_link_libraries(test_source_aravis_gige PRIVATE irmocap::source GTest::gmock GTest::gtest GTest::gtest_main)
  target_compile_options(test_source_aravis_gige PRIVATE ${IRMOCAP_WARNING_FLAGS})
  add_test(NAME source/aravis_gige
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/source/run_in_netns.sh $<TARGET_FILE:test_source_aravis_gige>)
  set_tests_properties(source/aravis_gige PROPERTIES SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]" TIMEOUT 120)
endif()
irmocap_add_test(detect blob_detector DEPS irmocap_source irmocap_reconstruct)
irmocap_add_test(detect image_filter DEPS irmocap_source)
irmocap_add_test(detect blob_splitter DEPS irmocap_source)
irmocap_add_test(detect static_mask DEPS irmocap_source)
irmocap_add_test(reconstruct reconstructor DEPS irmocap_source irmocap_detect)
irmocap_add_test(reconstruct marker_predictor)
irmocap_add_test(reconstruct marker_continuation DEPS irmocap_source)
irmocap_add_test(reconstruct camera_drift DEPS irmocap_source)
target_include_directories(test_reconstruct_camera_drift PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
irmocap_add_test(calibrate intrinsics DEPS opencv_core opencv_imgproc)
irmocap_add_test(engine session)
irmocap_add_test(engine mocap_module)
irmocap_add_test(engine raw_capture)
irmocap_add_test(engine record_module)
irmocap_add_test(engine source_registry)
irmocap_add_test(skeleton skeleton)
irmocap_add_test(skeleton mocap_config)
irmocap_add_test(skeleton skeleton_queue)
irmocap_add_test(track model_recognizer)
irmocap_add_test(track model_teaching)
irmocap_add_test(io c3d)
irmocap_add_test(io trc)
irmocap_add_test(io raw)
irmocap_add_test(io bvh)
irmocap_add_test(io csm)
irmocap_add_test(io streaming_writer)
irmocap_add_test(net stream_server)
irmocap_add_test(net natnet_server)
irmocap_add_test(net vrpn_server)
irmocap_add_test(skeleton fitting_steps)
irmocap_add_test(skeleton skeleton_fitter)
irmocap_add_test(skeleton joint_rotations)
irmocap_add_test(skeleton initial_pose)
irmocap_add_test(skeleton marker_set)
irmocap_add_test(calibrate wand_calibration DEPS irmocap_source)
irmocap_add_test(calibrate wand_intrinsics DEPS irmocap_source)
irmocap_add_test(calibrate wand_ring DEPS irmocap_source)
irmocap_add_test(calibrate calibration_report DEPS opencv_core opencv_imgcodecs)
irmocap_add_test(calibrate reference_frame DEPS irmocap_source)
irmocap_add_test(calibrate upright_world DEPS irmocap_source)
foreach(t test_skeleton_skeleton_fitter test_source_synthetic test_source_v4l2_source test_source_recorder test_engine_record_module test_source_replay_source test_detect_blob_detector test_detect_blob_splitter test_detect_static_mask test_detect_image_filter
          test_reconstruct_reconstructor test_reconstruct_marker_continuation test_engine_session test_engine_mocap_module
          test_engine_source_registry)
  target_include_directories(${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
endforeach()

# The optional engines off (IRMOCAP_WITH_ARAVIS/DDS/LIBDEFLATE=OFF): configures, leaves them out, says so.
add_test(NAME build/optional_engines_off
         COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DWORK_DIR=${PROJECT_BINARY_DIR}/optional_off_test
                 -P ${PROJECT_SOURCE_DIR}/tests/cmake_optional/run_optional_test.cmake)
set_tests_properties(build/optional_engines_off PROPERTIES TIMEOUT 300)

# The installed package, used from outside the tree (find_package(irmocap)): the shared layer
# libraries (static ones would need every private dependency found by the consumer).
if(BUILD_SHARED_LIBS)
  add_test(NAME install/find_package
           COMMAND ${CMAKE_COMMAND} -DIRMOCAP_BUILD_DIR=${PROJECT_BINARY_DIR}
                   -DCONSUMER_SOURCE_DIR=${PROJECT_SOURCE_DIR}/tests/cmake_consumer
                   -DWORK_DIR=${PROJECT_BINARY_DIR}/consumer_test
                   -P ${PROJECT_SOURCE_DIR}/tests/cmake_consumer/run_consumer_test.cmake)
  set_tests_properties(install/find_package PROPERTIES TIMEOUT 600)
endif()
