# Warnings for every target of ours. Options structs are aggregates with a default for every
# member, built by naming only what differs (SessionOptions{.source = ...}); -Wextra's
# missing-field-initializers would flag each of those.
set(IRMOCAP_WARNING_FLAGS -Wall -Wextra -Wno-missing-field-initializers)

# The layers irmocap_add_library made, in order: the Python extension links their objects.
set_property(GLOBAL PROPERTY IRMOCAP_LAYERS "")

# irmocap_add_library(<layer> SOURCES ... PUBLIC_DEPS ... PRIVATE_DEPS ... [PRIVATE_INCLUDE_DIRS ...])
# One library per layer (cpp/irmocap/<layer>/), exported as irmocap::<layer>.
#
# The layer's sources are compiled once, into an object library (irmocap_<layer>_objects): the
# layer library (shared for C++ users, static when BUILD_SHARED_LIBS is off) and the Python
# extension are both made of these objects, so one build tree serves ctest, the installed C++
# package and the wheel (scripts/test.sh builds it once). Layer dependencies (irmocap_<other>)
# become dependencies on the other layer's objects, for their include paths and link
# dependencies only; the objects of a layer are linked where they are named directly.
function(irmocap_add_library layer)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS;PRIVATE_INCLUDE_DIRS" ${ARGN})
  set(target irmocap_${layer})
  set(objects ${target}_objects)
  set_property(GLOBAL APPEND PROPERTY IRMOCAP_LAYERS ${layer})

  set(object_public_deps "")
  foreach(dep IN LISTS ARG_PUBLIC_DEPS)
    if(dep MATCHES "^irmocap_[a-z]+$")
      list(APPEND object_public_deps ${dep}_objects)
    else()
      list(APPEND object_public_deps ${dep})
    endif()
  endforeach()
  add_library(${objects} OBJECT ${ARG_SOURCES})
  target_include_directories(${objects} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/cpp>
                                        PRIVATE ${ARG_PRIVATE_INCLUDE_DIRS})
  target_compile_features(${objects} PUBLIC cxx_std_20)
  target_compile_options(${objects} PRIVATE ${IRMOCAP_WARNING_FLAGS} -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
  target_link_libraries(${objects} PUBLIC ${object_public_deps} PRIVATE ${ARG_PRIVATE_DEPS})

  add_library(${target} $<TARGET_OBJECTS:${objects}>)
  add_library(irmocap::${layer} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${layer} OUTPUT_NAME irmocap_${layer}
                                             VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
                                             INSTALL_RPATH "$ORIGIN")  # installed layers find each other
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/cpp>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(${target} PUBLIC cxx_std_20)
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  # The C++ package (component "cpp"); the wheel installs only component "python" (pyproject.toml).
  install(TARGETS ${target} EXPORT irmocapTargets
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT cpp
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT cpp
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT cpp)
  install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/irmocap/${layer}
    COMPONENT cpp FILES_MATCHING PATTERN "*.h" PATTERN "internal" EXCLUDE)
endfunction()

# irmocap_link_layer_objects(<target>): links every layer's objects themselves (not the layer
# libraries) into <target>, the Python extension: it holds the whole engine, and a tree that also
# builds the shared layer libraries compiles each source once.
function(irmocap_link_layer_objects target)
  get_property(layers GLOBAL PROPERTY IRMOCAP_LAYERS)
  foreach(layer IN LISTS layers)
    target_link_libraries(${target} PRIVATE irmocap_${layer}_objects)
  endforeach()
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
