# Warnings for every target of ours. Options structs are aggregates with a default for every
# member, built by naming only what differs (SessionOptions{.source = ...}); -Wextra's
# missing-field-initializers would flag each of those.
set(IRMOCAP_WARNING_FLAGS -Wall -Wextra -Wno-missing-field-initializers)

# irmocap_add_library(<layer> SOURCES ... PUBLIC_DEPS ... PRIVATE_DEPS ...)
# One library per layer (cpp/irmocap/<layer>/), exported as irmocap::<layer>.
function(irmocap_add_library layer)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  set(target irmocap_${layer})
  add_library(${target} ${ARG_SOURCES})
  add_library(irmocap::${layer} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${layer} OUTPUT_NAME irmocap_${layer}
                                             VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
                                             INSTALL_RPATH "$ORIGIN")  # installed layers find each other
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/cpp>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(${target} PUBLIC cxx_std_20)
  target_compile_options(${target} PRIVATE ${IRMOCAP_WARNING_FLAGS} -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  if(NOT IRMOCAP_BUILD_PYTHON)
    install(TARGETS ${target} EXPORT irmocapTargets
      LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
      ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
      RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
    install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/irmocap/${layer}
      FILES_MATCHING PATTERN "*.h" PATTERN "internal" EXCLUDE)
  endif()
endfunction()

# irmocap_add_test(<layer> <name> [DEPS ...]): tests/cpp/<layer>/<name>_test.cc, ctest name <layer>/<name>.
function(irmocap_add_test layer name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  set(target test_${layer}_${name})
  add_executable(${target} ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/${name}_test.cc)
  target_link_libraries(${target} PRIVATE irmocap::${layer} ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_options(${target} PRIVATE ${IRMOCAP_WARNING_FLAGS})
  add_test(NAME ${layer}/${name} COMMAND ${target})
  set_tests_properties(${layer}/${name} PROPERTIES ENVIRONMENT "IRMOCAP_TEST_DATA=${PROJECT_SOURCE_DIR}/tests/data")
endfunction()
