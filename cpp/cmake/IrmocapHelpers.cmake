# Warnings for every target of ours. Options structs are aggregates with a default for every
# member, built by naming only what differs (SessionOptions{.source = ...}); -Wextra's
# missing-field-initializers would flag each of those.
set(IRMOCAP_WARNING_FLAGS -Wall -Wextra -Wno-missing-field-initializers)

# irmocap_optional_feature(<NAME> <description> <found condition...>): the cache variable
# IRMOCAP_WITH_<NAME> is AUTO (default: ON when the condition holds), ON (required: the configure
# fails without it) or OFF; afterwards IRMOCAP_WITH_<NAME> is ON or OFF and
# IRMOCAP_WITH_<NAME>_01 is 1 or 0 (for build_config.h.in).
function(irmocap_optional_feature name description)
  set(IRMOCAP_WITH_${name} AUTO CACHE STRING "${description}: AUTO (when found), ON or OFF")
  set_property(CACHE IRMOCAP_WITH_${name} PROPERTY STRINGS AUTO ON OFF)
  set(value ${IRMOCAP_WITH_${name}})
  if(${ARGN})
    set(found ON)
  else()
    set(found OFF)
  endif()
  if(value STREQUAL "OFF" OR value STREQUAL "0" OR value STREQUAL "FALSE" OR value STREQUAL "NO")
    set(enabled OFF)
  elseif(found)
    set(enabled ON)
  elseif(value STREQUAL "AUTO")
    message(STATUS "irmocap: ${description}: not found, building without it (install it and reconfigure)")
    set(enabled OFF)
  else()
    message(FATAL_ERROR "IRMOCAP_WITH_${name}=${value} but ${description} was not found: install it "
                        "(scripts/install_deps.sh) or configure with -DIRMOCAP_WITH_${name}=OFF")
  endif()
  message(STATUS "irmocap: ${description}: ${enabled}")
  # A normal variable shadows the cache entry from here on: ON or OFF, never AUTO.
  set(IRMOCAP_WITH_${name} ${enabled} PARENT_SCOPE)
  if(enabled)
    set(IRMOCAP_WITH_${name}_01 1 PARENT_SCOPE)
  else()
    set(IRMOCAP_WITH_${name}_01 0 PARENT_SCOPE)
  endif()
endfunction()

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
                                               $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated>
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
    $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated>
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

# irmocap_add_source_schemes(<layer> HEADER <header> FUNCTION <function>): the layer registers
# source schemes (source/source_registry.h) by calling `void <function>()` from <header>
# ("irmocap/<layer>/....h"). The engine, configured last, calls every such function before it
# opens a source (engine/linked_source_schemes.cc is generated from this list) and links the
# layer: a new backend plugs in here, not in engine/session.cc.
set_property(GLOBAL PROPERTY IRMOCAP_SOURCE_SCHEMES "")
function(irmocap_add_source_schemes layer)
  cmake_parse_arguments(ARG "" "HEADER;FUNCTION" "" ${ARGN})
  if(NOT ARG_HEADER OR NOT ARG_FUNCTION)
    message(FATAL_ERROR "irmocap_add_source_schemes(${layer}) needs HEADER and FUNCTION")
  endif()
  set_property(GLOBAL APPEND PROPERTY IRMOCAP_SOURCE_SCHEMES "${layer}|${ARG_HEADER}|${ARG_FUNCTION}")
endfunction()

# irmocap_generate_source_schemes(<out.cc> <layers variable>): writes the engine's
# RegisterLinkedSourceSchemes() calling every function irmocap_add_source_schemes named, and
# sets <layers variable> to the irmocap_<layer> libraries that provide them.
function(irmocap_generate_source_schemes out layers_var)
  get_property(entries GLOBAL PROPERTY IRMOCAP_SOURCE_SCHEMES)
  set(includes "")
  set(calls "")
  set(layers "")
  foreach(entry IN LISTS entries)
    string(REPLACE "|" ";" parts "${entry}")
    list(GET parts 0 layer)
    list(GET parts 1 header)
    list(GET parts 2 function)
    string(APPEND includes "#include \"${header}\"\n")
    string(APPEND calls "    ${function}();\n")
    list(APPEND layers irmocap_${layer})
  endforeach()
  list(REMOVE_DUPLICATES layers)
  list(REMOVE_ITEM layers irmocap_engine)
  file(CONFIGURE OUTPUT ${out} @ONLY CONTENT
"// Generated by CMake (irmocap_generate_source_schemes): the source schemes of the layers this
// build links, from their irmocap_add_source_schemes() calls.
#include <mutex>

#include \"irmocap/engine/source_schemes.h\"
@includes@
namespace irmocap {

void RegisterLinkedSourceSchemes() {
  static std::once_flag once;
  std::call_once(once, [] {
@calls@  });
}

}  // namespace irmocap
")
  set(${layers_var} ${layers} PARENT_SCOPE)
endfunction()
