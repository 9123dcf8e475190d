# ctest driver (cmake -P): install the built package into a fresh prefix, build the consumer
# against it with find_package(irmocap), run it.
#   -DIRMOCAP_BUILD_DIR=... -DCONSUMER_SOURCE_DIR=... -DWORK_DIR=...
file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE result OUTPUT_VARIABLE out ERROR_VARIABLE err)
  message("${out}")
  if(NOT result EQUAL 0)
    message(FATAL_ERROR "failed (${result}): ${ARGN}\n${err}")
  endif()
endfunction()
run(${CMAKE_COMMAND} --install "${IRMOCAP_BUILD_DIR}" --prefix "${WORK_DIR}/prefix")
# Only the installed package is visible: no source tree include paths, no build tree.
run(${CMAKE_COMMAND} -S "${CONSUMER_SOURCE_DIR}" -B "${WORK_DIR}/build" -G Ninja
    -DCMAKE_BUILD_TYPE=Release "-DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix")
run(${CMAKE_COMMAND} --build "${WORK_DIR}/build")
run("${WORK_DIR}/build/replay_markers" "${WORK_DIR}/session")
file(REMOVE_RECURSE "${WORK_DIR}")
