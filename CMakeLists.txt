cmake_minimum_required(VERSION 3.20)
project(irmocap VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the detector and reconstruction are the hot path.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(IRMOCAP_BUILD_TESTS "Build the C++ unit tests (GoogleTest, ctest)" ON)
option(IRMOCAP_BUILD_BENCH "Build the C++ benchmarks in bench/" ON)
option(IRMOCAP_BUILD_PYTHON "Build the irmocap._core Python extension" OFF)
option(IRMOCAP_FUZZ "Build the fuzz targets in tests/fuzz with libFuzzer (clang; scripts/fuzz.sh)" OFF)
# Shared layer libraries for C++ users (private dependencies stay private);
# the Python wheel links them statically into _core.
option(BUILD_SHARED_LIBS "Build the layer libraries as shared libraries" ON)
# Each layer's sources compiled in batches (CMake's unity build): the headers (OpenCV, Eigen, toml++,
# glm) are parsed once per batch instead of once per file, which halves a fresh build.
option(IRMOCAP_UNITY_BUILD "Compile each layer's sources in batches (faster fresh builds)" ON)

include(GNUInstallDirs)
include(cpp/cmake/IrmocapHelpers.cmake)

find_package(Threads REQUIRED)
find_package(glm REQUIRED)  # public: glm types appear in our headers
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d)  # private
find_package(tomlplusplus REQUIRED)  # private: rig/session/config files
find_package(Eigen3 3.3 REQUIRED NO_MODULE)  # private, header-only: small dense solvers (rigid fit)
find_package(Ceres 2 REQUIRED)  # private: bundle adjustment in calibrate
# oscpack (Debian liboscpack-dev, no CMake package): OSC for the VMC stream, private to net.
find_path(OSCPACK_INCLUDE_DIR oscpack/osc/OscOutboundPacketStream.h REQUIRED)
find_library(OSCPACK_LIBRARY oscpack REQUIRED)
# Optional engines (irmocap_optional_feature in IrmocapHelpers.cmake): AUTO (the default) builds
# with the engine when it is found, ON requires it, OFF builds without. `irmocap --version` and
# irmocap::BuildFeatures() report what a build has (cpp/irmocap/util/build_features.h).
# libdeflate (Debian libdeflate-dev): the recorder's fast PNG compression, private to source;
# without it the PNG writer deflates with zlib (which libpng brings), several times slower.
find_path(LIBDEFLATE_INCLUDE_DIR libdeflate.h)
find_library(LIBDEFLATE_LIBRARY deflate)
irmocap_optional_feature(LIBDEFLATE "libdeflate: fast PNG compression in the recorder" LIBDEFLATE_INCLUDE_DIR AND LIBDEFLATE_LIBRARY)
if(NOT IRMOCAP_WITH_LIBDEFLATE)
  set(LIBDEFLATE_INCLUDE_DIR "")
  set(LIBDEFLATE_LIBRARY "")
endif()
# libpng (Debian libpng-dev): the replay source decodes recorded PNGs with it, private to source.
find_package(PNG REQUIRED)
# Aravis 0.8 (Debian libaravis-dev): GigE Vision / USB3 Vision cameras, private to source.
find_package(PkgConfig REQUIRED)
if(NOT IRMOCAP_WITH_ARAVIS STREQUAL "OFF")
  pkg_check_modules(ARAVIS IMPORTED_TARGET aravis-0.8)
endif()
irmocap_optional_feature(ARAVIS "Aravis: GigE Vision / USB3 Vision cameras" ARAVIS_FOUND)
# Cyclone DDS (Debian cyclonedds-dev, cyclonedds-tools for idlc): camera nodes and the solver's
# "dds:" source across hosts (cpp/irmocap/dds/); idlc compiles the IDL types to C at build time.
if(NOT IRMOCAP_WITH_DDS STREQUAL "OFF")
  find_package(CycloneDDS QUIET CONFIG)
  find_program(IRMOCAP_IDLC idlc)  # idlc_generate finds it again; the package alone does not bring it
endif()
irmocap_optional_feature(DDS "Cyclone DDS: camera nodes and the dds: source" CycloneDDS_FOUND AND IRMOCAP_IDLC)
if(IRMOCAP_WITH_DDS)
  enable_language(C)  # idlc writes C
endif()
configure_file(cpp/irmocap/util/build_config.h.in ${PROJECT_BINARY_DIR}/generated/irmocap/util/build_config.h @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/generated/irmocap/util/build_config.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/irmocap/util COMPONENT cpp)

if(IRMOCAP_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
endif()

# The bindings first: their unity batches are a fresh build's longest jobs, and ninja starts jobs
# in the order the targets are defined, so they run beside the layers instead of after them.
if(IRMOCAP_BUILD_PYTHON)
  add_subdirectory(bindings)
endif()
set(CMAKE_UNITY_BUILD ${IRMOCAP_UNITY_BUILD})
add_subdirectory(cpp)
set(CMAKE_UNITY_BUILD OFF)  # tests, benchmarks and fuzz targets: one source each
if(IRMOCAP_BUILD_PYTHON)
  irmocap_link_layer_objects(_core)
endif()

if(IRMOCAP_BUILD_TESTS)
  add_subdirectory(tests/cpp)
endif()
# Fuzz targets: replayed on their corpus by ctest; built for libFuzzer with IRMOCAP_FUZZ (scripts/fuzz.sh).
if(IRMOCAP_BUILD_TESTS OR IRMOCAP_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

if(IRMOCAP_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# ---- CMake package: find_package(irmocap) + irmocap::irmocap (component "cpp") ----
include(CMakePackageConfigHelpers)
set(IRMOCAP_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/irmocap)
install(EXPORT irmocapTargets NAMESPACE irmocap:: DESTINATION ${IRMOCAP_CMAKE_DIR} COMPONENT cpp)
configure_package_config_file(cpp/cmake/irmocapConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/irmocapConfig.cmake INSTALL_DESTINATION ${IRMOCAP_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/irmocapConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/irmocapConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/irmocapConfigVersion.cmake
        DESTINATION ${IRMOCAP_CMAKE_DIR} COMPONENT cpp)
