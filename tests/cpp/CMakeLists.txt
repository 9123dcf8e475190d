# One gtest binary per test file; ctest names them <layer>/<name> (ctest -R detect/).
irmocap_add_test(util bounded_queue)
irmocap_add_test(util object_pool)
irmocap_add_test(util atomic_file)
irmocap_add_test(geometry rigid3)
irmocap_add_test(geometry rigid_fit)
irmocap_add_test(geometry sphere_shell)
irmocap_add_test(geometry two_bone_ik)
irmocap_add_test(camera camera_model DEPS opencv_core opencv_calib3d)
irmocap_add_test(camera rig)
irmocap_add_test(source synthetic)
irmocap_add_test(source replay_source DEPS opencv_core opencv_imgcodecs opencv_videoio)
irmocap_add_test(detect blob_detector DEPS irmocap_source)
irmocap_add_test(detect image_filter DEPS irmocap_source)
irmocap_add_test(reconstruct reconstructor DEPS irmocap_source irmocap_detect)
irmocap_add_test(calibrate intrinsics DEPS opencv_core opencv_imgproc)
irmocap_add_test(engine session)
irmocap_add_test(engine mocap_module)
irmocap_add_test(skeleton skeleton)
irmocap_add_test(skeleton mocap_config)
irmocap_add_test(skeleton skeleton_queue)
irmocap_add_test(track model_recognizer)
irmocap_add_test(track model_teaching)
irmocap_add_test(io c3d)
irmocap_add_test(io trc)
irmocap_add_test(io raw)
irmocap_add_test(skeleton fitting_steps)
irmocap_add_test(skeleton skeleton_fitter)
irmocap_add_test(skeleton joint_rotations)
irmocap_add_test(skeleton initial_pose)
foreach(t test_skeleton_skeleton_fitter test_source_synthetic test_source_replay_source test_detect_blob_detector test_detect_image_filter
          test_reconstruct_reconstructor test_engine_session test_engine_mocap_module)
  target_include_directories(${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
endforeach()

# The installed package, used from outside the tree (find_package(irmocap)).
if(NOT IRMOCAP_BUILD_PYTHON)
  add_test(NAME install/find_package
           COMMAND ${CMAKE_COMMAND} -DIRMOCAP_BUILD_DIR=${PROJECT_BINARY_DIR}
                   -DCONSUMER_SOURCE_DIR=${PROJECT_SOURCE_DIR}/tests/cmake_consumer
                   -DWORK_DIR=${PROJECT_BINARY_DIR}/consumer_test
                   -P ${PROJECT_SOURCE_DIR}/tests/cmake_consumer/run_consumer_test.cmake)
  set_tests_properties(install/find_package PROPERTIES TIMEOUT 600)
endif()
