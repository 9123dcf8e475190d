# ctest build/optional_engines_off: the project configures without Aravis, Cyclone DDS and
# libdeflate (-DIRMOCAP_WITH_<NAME>=OFF), leaves their sources out, and its build-features header
# (what `irmocap --version` reports) says so; the util layer that reports them builds.
# Usage: cmake -DSOURCE_DIR=... -DWORK_DIR=... -P run_optional_test.cmake
file(REMOVE_RECURSE ${WORK_DIR})
execute_process(
  COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${WORK_DIR} -G Ninja -DCMAKE_BUILD_TYPE=Release
          -DIRMOCAP_WITH_ARAVIS=OFF -DIRMOCAP_WITH_DDS=OFF -DIRMOCAP_WITH_LIBDEFLATE=OFF
          -DIRMOCAP_BUILD_TESTS=OFF -DIRMOCAP_BUILD_BENCH=OFF -DIRMOCAP_BUILD_PYTHON=OFF -DBUILD_SHARED_LIBS=OFF
  RESULT_VARIABLE configured OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT configured EQUAL 0)
  message(FATAL_ERROR "configure without the optional engines failed:\n${out}\n${err}")
endif()
foreach(line "Aravis: GigE Vision / USB3 Vision cameras: OFF" "Cyclone DDS: camera nodes and the dds: source: OFF"
             "libdeflate: fast PNG compression in the recorder: OFF")
  string(FIND "${out}" "${line}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "the configure output does not say '${line}':\n${out}")
  endif()
endforeach()
file(READ ${WORK_DIR}/generated/irmocap/util/build_config.h config)
foreach(define "IRMOCAP_WITH_ARAVIS 0" "IRMOCAP_WITH_DDS 0" "IRMOCAP_WITH_LIBDEFLATE 0")
  string(FIND "${config}" "#define ${define}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "build_config.h lacks '#define ${define}':\n${config}")
  endif()
endforeach()
file(READ ${WORK_DIR}/build.ninja ninja)
foreach(left_out aravis_camera.cc aravis_source.cc dds_source.cc camera_node.cc "-ldeflate" "-laravis")
  string(FIND "${ninja}" "${left_out}" at)
  if(NOT at EQUAL -1)
    message(FATAL_ERROR "the build without the optional engines still has ${left_out}")
  endif()
endforeach()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK_DIR} --target irmocap_util
                RESULT_VARIABLE built OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT built EQUAL 0)
  message(FATAL_ERROR "the util layer (build features) does not build without the optional engines:\n${out}\n${err}")
endif()
file(REMOVE_RECURSE ${WORK_DIR})
